//! City statistics: running totals kept up to date by the agents as they
//! build (never recounted from the whole map), and a history sampled every
//! few ticks for the CSV file and the plots.

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sim::agents::{AgentCounts, AgentRegistry};
use crate::sim::grid::{LAND_USES, LandUse, PatchGrid};
use crate::sim::params::SimParams;
use crate::sim::schedule::SimClock;
use crate::sim::setup::CityLayout;
use crate::sim::value::ValueContext;

/// Why a proposed road segment was turned down by the constraint tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Rejection {
    /// No path could be found (water, slope, grid, buildings in the way).
    NoPath,
    /// The path search was cut off at `max_segment_length` patches before it
    /// reached a road it may join.
    TooLong,
    /// Wanders too far from the straight line between its ends (`max_detour`).
    Detour,
    /// Too many roads around it already (`max_road_density`).
    RoadDensity,
    /// Its junction is too close to an existing intersection.
    NearIntersection,
}

impl Rejection {
    /// Every reason, in a stable order.
    pub const ALL: [Rejection; 5] = [
        Rejection::NoPath,
        Rejection::TooLong,
        Rejection::Detour,
        Rejection::RoadDensity,
        Rejection::NearIntersection,
    ];
}

/// Running totals of the city.
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CityStats {
    /// Patches carrying a road.
    pub road_patches: u32,
    /// Road segments laid by extenders.
    pub extender_segments: u32,
    /// Road segments laid by connectors.
    pub connector_segments: u32,
    /// Plots standing, per land use (index = `LandUse as usize`).
    #[serde(deserialize_with = "per_use")]
    pub buildings: [u32; LAND_USES],
    /// Patches built on, per land use.
    #[serde(deserialize_with = "per_use")]
    pub built_patches: [u32; LAND_USES],
    /// Sum of density over patches, per land use: the population.
    #[serde(deserialize_with = "per_use")]
    pub population: [u64; LAND_USES],
    /// Sum of the elevation of every built patch, for the city's mean elevation.
    pub built_elevation_sum: f64,
    /// Extender segments turned down, per [`Rejection`] reason.
    pub rejections: [u32; 5],
    /// Connector segments turned down, per [`Rejection`] reason.
    pub connector_rejections: [u32; 5],
    /// Plots demolished because a road was cut through them.
    pub demolished: u32,
    /// Buildings replaced by one of another form as they were raised past
    /// a step of form (see [`crate::sim::lots::form_of`]).
    #[serde(default)]
    pub rebuilt: u32,
}

/// A per-use array from a file, which may list fewer uses (files written
/// before industry, parks, civic land and cemeteries list three): the
/// missing ones are 0.
fn per_use<'de, D, T>(d: D) -> Result<[T; LAND_USES], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de> + Default + Copy,
{
    struct PerUse<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de> + Default + Copy> serde::de::Visitor<'de> for PerUse<T> {
        type Value = [T; LAND_USES];
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "at most {LAND_USES} values, one per land use")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(
            self,
            mut seq: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = [T::default(); LAND_USES];
            for slot in out.iter_mut() {
                match seq.next_element()? {
                    Some(v) => *slot = v,
                    None => break,
                }
            }
            Ok(out)
        }
    }
    d.deserialize_tuple(LAND_USES, PerUse(std::marker::PhantomData))
}

impl CityStats {
    /// Total built patches of every use.
    pub fn total_built_patches(&self) -> u32 {
        self.built_patches.iter().sum()
    }

    /// Patches the developers built (housing, commerce, industry; not
    /// the public land the planners laid out).
    pub fn developed_patches(&self) -> u32 {
        LandUse::BUILT
            .iter()
            .map(|k| self.built_patches[*k as usize])
            .sum()
    }

    /// Total population of every use.
    pub fn total_population(&self) -> u64 {
        self.population.iter().sum()
    }

    /// Counts a rejected segment.
    pub fn reject(&mut self, why: Rejection) {
        self.rejections[why as usize] = self.rejections[why as usize].saturating_add(1);
    }
}

/// One sampled row of the statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatsRow {
    /// Tick the row was taken at.
    pub tick: u32,
    /// Road patches.
    pub road_patches: u32,
    /// Residential plots.
    pub residential_buildings: u32,
    /// Commercial plots.
    pub commercial_buildings: u32,
    /// Residential population.
    pub residential_population: u64,
    /// Commercial population.
    pub commercial_population: u64,
    /// Residents: residential population times `residents_per_density`.
    #[serde(default)]
    pub residents: u64,
    /// Jobs: commercial population times `jobs_per_density`.
    #[serde(default)]
    pub jobs: u64,
    /// Mean current value of built land, over a seeded sample of plots
    /// ([`sampled_mean_value`]).
    pub mean_value: f32,
    /// Agents per kind: extenders, connectors, residential, commercial developers.
    pub agents: [u32; 4],
    /// Industrial plots.
    #[serde(default)]
    pub industrial_buildings: u32,
    /// Industrial population (density units).
    #[serde(default)]
    pub industrial_population: u64,
    /// Industrial developers.
    #[serde(default)]
    pub industrial_developers: u32,
    /// Park patches.
    #[serde(default)]
    pub park_patches: u32,
    /// Civic buildings (the town hall and schools).
    #[serde(default)]
    pub civic_buildings: u32,
    /// Cemetery patches.
    #[serde(default)]
    pub cemetery_patches: u32,
}

impl StatsRow {
    /// Column names matching [`StatsRow::csv`].
    pub const CSV_HEADER: &'static str = "tick,road_patches,residential_buildings,commercial_buildings,residential_population,commercial_population,residents,jobs,mean_value,extenders,connectors,residential_developers,commercial_developers,industrial_buildings,industrial_population,industrial_developers,park_patches,civic_buildings,cemetery_patches";

    /// The row as one CSV line (no newline).
    pub fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{:.4},{},{},{},{},{},{},{},{},{},{}",
            self.tick,
            self.road_patches,
            self.residential_buildings,
            self.commercial_buildings,
            self.residential_population,
            self.commercial_population,
            self.residents,
            self.jobs,
            self.mean_value,
            self.agents[0],
            self.agents[1],
            self.agents[2],
            self.agents[3],
            self.industrial_buildings,
            self.industrial_population,
            self.industrial_developers,
            self.park_patches,
            self.civic_buildings,
            self.cemetery_patches
        )
    }
}

/// Most rows [`StatsHistory`] keeps: past this, every second row is
/// dropped and rows are kept half as often, so a run of any length holds at
/// most this many (the CLI streams every row to `stats.csv` as it is made).
pub const HISTORY_CAP: usize = 2048;

/// Sampled statistics over time, thinned to at most [`HISTORY_CAP`] rows.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatsHistory {
    /// A row is sampled every this many ticks (and at tick 1).
    pub every: u32,
    /// Of the sampled rows, every `stride`-th is kept (1, 2, 4, ...: it
    /// doubles each time the history is thinned).
    #[serde(default = "one")]
    pub stride: u32,
    /// Rows sampled so far, kept or not.
    #[serde(default)]
    pub samples: u64,
    /// Kept rows, oldest first.
    pub rows: Vec<StatsRow>,
    /// The row sampled most recently (kept or not), for streaming to a file.
    #[serde(skip)]
    pub latest: Option<StatsRow>,
}

fn one() -> u32 {
    1
}

impl Default for StatsHistory {
    fn default() -> Self {
        Self {
            every: 10,
            stride: 1,
            samples: 0,
            rows: Vec::new(),
            latest: None,
        }
    }
}

impl StatsHistory {
    /// A fresh history sampling every `every` ticks.
    pub fn new(every: u32) -> Self {
        Self {
            every,
            ..Default::default()
        }
    }

    /// Records a sampled row, keeping every `stride`-th and thinning when full.
    pub fn push(&mut self, row: StatsRow) {
        if self.samples.is_multiple_of(self.stride.max(1) as u64) {
            self.rows.push(row.clone());
        }
        self.samples = self.samples.saturating_add(1);
        self.latest = Some(row);
        self.thin();
    }

    /// Halves the rows (keeping the first and every second one) until at
    /// most [`HISTORY_CAP`] remain.
    pub fn thin(&mut self) {
        while self.rows.len() > HISTORY_CAP {
            let mut k = 0;
            self.rows.retain(|_| {
                k += 1;
                k % 2 == 1
            });
            self.stride = self.stride.saturating_mul(2);
        }
    }
}

/// Built patches the mean value is estimated from (about; all of them in a smaller city).
pub const VALUE_SAMPLE: u32 = 4096;

/// Random stream of the statistics sample (agent streams are their ids, far below).
const VALUE_SAMPLE_STREAM: u64 = 1 << 62;

/// Mean current value of built land, estimated from a seeded systematic
/// sample of the plot list (every n-th plot from a start drawn once per
/// world seed and n, n chosen so the sample holds about [`VALUE_SAMPLE`]
/// patches), weighted by area: never a whole-map pass. A city of fewer
/// patches is measured whole. The sample depends only on the world seed and
/// the plots, so it is the same in every run.
///
/// `built` is the number of patches the developers built (the running total).
pub fn sampled_mean_value(ctx: &ValueContext, built: u32, seed: u64) -> f32 {
    let plots = &ctx.grid.plots;
    if plots.is_empty() || built == 0 {
        return 0.0;
    }
    let stride = (built / VALUE_SAMPLE).max(1) as usize;
    // One draw per city and stride: the same plots are measured tick after
    // tick while the city keeps its size, so the figure moves only when the
    // city does.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(VALUE_SAMPLE_STREAM + stride as u64);
    let start = rng.random_range(0..stride);
    let (mut sum, mut patches) = (0f64, 0u64);
    for plot in plots.iter().skip(start).step_by(stride) {
        if !plot.land_use.is_developed() {
            continue;
        }
        for q in plot.patches() {
            sum += ctx.current_value(ctx.grid.index(q)) as f64;
            patches += 1;
        }
    }
    if patches == 0 {
        0.0
    } else {
        (sum / patches as f64) as f32
    }
}

/// Residents and jobs of a population (density units per use), at the
/// rates `params` gives, rounded to whole people: residents in housing,
/// jobs in commerce and industry (parks, civic land and cemeteries hold
/// neither in these counts).
pub fn residents_and_jobs(population: &[u64; LAND_USES], params: &SimParams) -> (u64, u64) {
    let r = population[LandUse::Residential as usize] as f64;
    let c = population[LandUse::Commercial as usize] as f64;
    let i = population[LandUse::Industrial as usize] as f64;
    (
        (r * params.residents_per_density as f64).round() as u64,
        (c * params.jobs_per_density as f64 + i * params.industrial_jobs_per_density as f64).round()
            as u64,
    )
}

/// Builds the row for the current state, with its estimated mean value.
pub fn current_row(
    tick: u32,
    stats: &CityStats,
    agents: &AgentCounts,
    params: &SimParams,
    mean_value: f32,
) -> StatsRow {
    let r = LandUse::Residential as usize;
    let c = LandUse::Commercial as usize;
    let (residents, jobs) = residents_and_jobs(&stats.population, params);
    StatsRow {
        tick,
        road_patches: stats.road_patches,
        residential_buildings: stats.buildings[r],
        commercial_buildings: stats.buildings[c],
        residential_population: stats.population[r],
        commercial_population: stats.population[c],
        residents,
        jobs,
        mean_value,
        agents: [agents.0[0], agents.0[1], agents.0[2], agents.0[3]],
        industrial_buildings: stats.buildings[LandUse::Industrial as usize],
        industrial_population: stats.population[LandUse::Industrial as usize],
        industrial_developers: agents.get(crate::sim::agents::AgentKind::Industrial),
        park_patches: stats.built_patches[LandUse::Park as usize],
        civic_buildings: stats.buildings[LandUse::Civic as usize],
        cemetery_patches: stats.built_patches[LandUse::Cemetery as usize],
    }
}

/// The sampled mean value of the city as it stands ([`sampled_mean_value`]).
fn mean_value_now(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    stats: &CityStats,
    seed: u64,
) -> f32 {
    let ctx = ValueContext::new(grid, params, layout);
    sampled_mean_value(&ctx, stats.developed_patches(), seed)
}

/// The row for the world's current state (mean value sampled now).
pub fn row_now(world: &World) -> Option<StatsRow> {
    let clock = world.get_resource::<SimClock>()?;
    let stats = world.get_resource::<CityStats>()?;
    let mean = mean_value_now(
        world.get_resource::<PatchGrid>()?,
        world.get_resource::<SimParams>()?,
        world.get_resource::<CityLayout>()?,
        stats,
        world.get_resource::<AgentRegistry>()?.seed,
    );
    let agents = world.get_resource::<AgentCounts>()?;
    let params = world.get_resource::<SimParams>()?;
    Some(current_row(clock.tick, stats, agents, params, mean))
}

/// Samples a history row every `every` ticks.
pub fn record_history(
    clock: Res<SimClock>,
    stats: Res<CityStats>,
    agents: Res<AgentCounts>,
    grid: Res<PatchGrid>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    registry: Res<AgentRegistry>,
    mut history: ResMut<StatsHistory>,
) {
    let every = history.every.max(1);
    if clock.tick == 1 || clock.tick.is_multiple_of(every) {
        let mean = mean_value_now(&grid, &params, &layout, &stats, registry.seed);
        history.push(current_row(clock.tick, &stats, &agents, &params, mean));
    }
}
