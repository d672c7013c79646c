//! The commit journal: a record, taken at commit time, of every road segment
//! and every building the agents commit, with the figures the paper's
//! constraints speak of, so tests can check each constraint on its own.
//!
//! Off by default (nothing is recorded and nothing is measured); tests and
//! tools switch it on with [`CommitJournal::enabled`]. The figures are
//! measured here from the grid as it stands just before the commit, by code
//! of their own, not read back from the checks that let the commit through.

use bevy::math::IVec2;
use bevy::prelude::Resource;

use crate::sim::agents::AgentKind;
use crate::sim::grid::{LandUse, PatchGrid, UNSTAMPED};
use crate::sim::value::ValueTerms;

/// How far (patches) the journal looks for the nearest other intersection.
pub const JUNCTION_LOOKOUT: i32 = 12;

/// One committed road segment.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentRecord {
    /// Tick it was laid.
    pub tick: u32,
    /// [`AgentKind::Extender`] or [`AgentKind::Connector`].
    pub builder: AgentKind,
    /// Where the agent stood when it proposed the segment.
    pub agent_at: IVec2,
    /// Road-distance stamp of that patch (extenders start on unserviced land).
    pub start_road_distance: u16,
    /// Euclidean distance (patches) from that patch to the nearest street
    /// (tertiary road) patch, found by scanning the road layer within [`JUNCTION_LOOKOUT`] + 4;
    /// `None` if there is none that close.
    pub start_nearest_road: Option<f32>,
    /// Distance to a primary where the agent stood (tenths of a patch;
    /// [`crate::sim::grid::UNSTAMPED`] beyond the layer's reach).
    pub start_primary_distance: u16,
    /// Developed-distance stamp of that patch (extenders stay near development).
    pub start_developed_distance: u16,
    /// The new road patches, in order.
    pub patches: Vec<IVec2>,
    /// The existing road patches the segment joins (a connector's own patch first).
    pub joins: Vec<IVec2>,
    /// Fraction of road patches in the road-density window around the
    /// segment's middle patch, counted from the road layer.
    pub road_density: f32,
    /// Steps of the road (from a connector's own patch or an extender's first
    /// new patch, to the joined patch) over the Manhattan distance between
    /// those ends.
    pub detour: f32,
    /// Steepest elevation change (metres, water at its surface) between two
    /// consecutive patches of the road: join, new patches, join.
    pub steepest_step: f32,
    /// Steepest grade (percent) of the road, each patch against the one
    /// [`GRADE_RUN`](crate::sim::units::GRADE_RUN) steps back (see
    /// [`steepest_grade`](crate::sim::units::steepest_grade)): join, new patches, join.
    pub steepest_grade: f32,
    /// Per join: Chebyshev distance to the nearest other intersection within
    /// [`JUNCTION_LOOKOUT`], if any, before the segment was laid.
    pub nearest_junction: Vec<Option<i32>>,
    /// The road patches near the segment and whether each was a junction
    /// before it was laid (read by [`finish_segment`]).
    pub before: Vec<(IVec2, bool)>,
    /// Every junction the segment created, found on the grid after it was
    /// laid, with the Chebyshev distance to the nearest other junction
    /// within [`JUNCTION_LOOKOUT`] (new ones included), if any.
    pub new_junctions: Vec<(IVec2, Option<i32>)>,
}

/// One committed building or densification.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildingRecord {
    /// Tick it was committed.
    pub tick: u32,
    /// Plot id.
    pub plot: u32,
    /// Land use.
    pub land_use: LandUse,
    /// Density after the commit (1 for a new building).
    pub density: u16,
    /// Patches of the plot.
    pub area: u32,
    /// Largest road-distance stamp among the plot's patches.
    pub farthest_road: u16,
    /// Smallest road-distance stamp among the plot's patches (where its lot
    /// meets the street).
    pub nearest_road: u16,
    /// Patch edges of the plot facing a road at the commit (its lot's frontage).
    pub frontage: u32,
    /// Summed value of the plot's patches before (bare land or the old density).
    pub value_before: f32,
    /// Summed value after.
    pub value_after: f32,
    /// Value terms of the plot's first patch after the commit.
    pub terms: ValueTerms,
}

/// The journal resource.
#[derive(Resource, Clone, Debug, Default)]
pub struct CommitJournal {
    /// Whether commits are recorded (off by default).
    pub enabled: bool,
    /// Every committed road segment, in commit order.
    pub segments: Vec<SegmentRecord>,
    /// Every committed building or densification, in commit order.
    pub buildings: Vec<BuildingRecord>,
}

/// What the journal needs to know about a segment about to be laid.
pub struct SegmentDraft<'a> {
    /// Tick.
    pub tick: u32,
    /// Builder kind.
    pub builder: AgentKind,
    /// Where the agent stands.
    pub agent_at: IVec2,
    /// New road patches.
    pub patches: &'a [IVec2],
    /// Joined road patches.
    pub joins: &'a [IVec2],
    /// Half-size of the road-density window.
    pub density_radius: i32,
    /// The sea's surface, metres (lakes keep their own in the grid).
    pub water_level: f32,
}

/// Measures a segment on the grid as it stands before the segment is laid.
pub fn measure_segment(grid: &PatchGrid, d: &SegmentDraft) -> SegmentRecord {
    let at = grid.index(d.agent_at);
    let mid = d.patches[d.patches.len() / 2];
    let roads = grid
        .window(mid, d.density_radius)
        .filter(|q| grid.is_road_at(*q))
        .count() as u32;
    // The density window is a full square: cells off the map count as not road.
    let side = (2 * d.density_radius + 1) as u32;
    let road_density = roads as f32 / (side * side) as f32;
    let last = *d.joins.last().expect("a segment joins the network");
    let surface = |p: IVec2| grid.surface(grid.index(p), d.water_level);
    let mut chain: Vec<IVec2> = Vec::with_capacity(d.patches.len() + 2);
    if d.builder == AgentKind::Connector {
        chain.push(d.joins[0]);
    }
    chain.extend_from_slice(d.patches);
    chain.push(last);
    let span = (chain[chain.len() - 1] - chain[0]).abs();
    let detour = (chain.len() - 1) as f32 / (span.x + span.y).max(1) as f32;
    let mut before: Vec<(IVec2, bool)> = Vec::new();
    for &p in d.patches {
        for q in std::iter::once(p).chain(crate::sim::grid::ORTHOGONAL.iter().map(|o| p + *o)) {
            if grid.contains(q) && !before.iter().any(|(b, _)| *b == q) {
                before.push((q, grid.is_intersection(q)));
            }
        }
    }
    let lookout = JUNCTION_LOOKOUT + 4;
    let start_nearest_road = grid
        .window(d.agent_at, lookout)
        .filter(|q| grid.road[grid.index(*q)] == crate::sim::grid::RoadClass::Tertiary)
        .map(|q| (q - d.agent_at).as_vec2().length())
        .min_by(f32::total_cmp);
    let heights: Vec<f32> = chain.iter().map(|p| surface(*p)).collect();
    let steepest_step = heights
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f32::max);
    let steepest_grade = crate::sim::units::steepest_grade(&heights);
    let nearest_junction = d
        .joins
        .iter()
        .map(|&j| {
            grid.window(j, JUNCTION_LOOKOUT)
                .filter(|&q| q != j && grid.is_intersection(q))
                .map(|q| (q - j).abs().max_element())
                .min()
        })
        .collect();
    SegmentRecord {
        tick: d.tick,
        builder: d.builder,
        agent_at: d.agent_at,
        start_road_distance: grid.road_distance[at],
        start_nearest_road,
        start_primary_distance: grid.primary_distance[at],
        start_developed_distance: grid.developed_distance[at],
        patches: d.patches.to_vec(),
        joins: d.joins.to_vec(),
        road_density,
        detour,
        steepest_step,
        steepest_grade,
        nearest_junction,
        before,
        new_junctions: Vec::new(),
    }
}

/// Completes a record once its segment is laid: finds the junctions it
/// created and how far each is from the nearest other junction.
pub fn finish_segment(grid: &PatchGrid, record: &mut SegmentRecord) {
    record.new_junctions = record
        .before
        .iter()
        .filter(|(q, was)| !was && grid.is_intersection(*q))
        .map(|(q, _)| {
            let nearest = grid
                .window(*q, JUNCTION_LOOKOUT)
                .filter(|o| o != q && grid.is_intersection(*o))
                .map(|o| (o - *q).abs().max_element())
                .min();
            (*q, nearest)
        })
        .collect();
}

/// The largest road-distance stamp among `patches` ([`UNSTAMPED`] if any is unstamped).
pub fn farthest_road(grid: &PatchGrid, patches: impl Iterator<Item = IVec2>) -> u16 {
    patches
        .map(|q| grid.road_distance[grid.index(q)])
        .max()
        .unwrap_or(UNSTAMPED)
}
