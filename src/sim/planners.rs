//! Planners of the land uses where one place serves many people (the
//! paper's future work: "government buildings, cemeteries"; its authors'
//! CORE added parks): agents that watch the homes the developers build and
//! lay out, where a district needs one,
//!
//! * a **park**: when `park_trigger_homes` home patches near one another lie
//!   beyond `park_walk_m` of every park along the streets, a park of
//!   `park_min_patches` to `park_max_patches` contiguous patches, grown
//!   from a street beside the homes over the land poorest for building
//!   (steep, beside water), the homes valuing being near it
//!   ([`crate::sim::value`]);
//! * **civic buildings**: the town hall on the first tick, on a 3 x 3 plot
//!   as close to the first city seed as one fits; a school (a 4 x 3 plot, a
//!   building and its yard) where `school_trigger_residents` residents near
//!   one another lie beyond `school_walk_m` of every school;
//! * a **cemetery**: one for every `residents_per_cemetery` residents, of
//!   `cemetery_patches` patches beyond the town's edge (1.4 to 2.6 times
//!   the radius of a disc of its built area and vacant lots, beside a street or a primary
//!   out of town), on quiet, hilly land.
//!
//! Every planner looks every `planner_interval` ticks, in agent-id order,
//! after the developers; what it lays out is public land that no road
//! demolishes and no developer builds on.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use bevy::math::IVec2;
use bevy::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::sim::agents::{AgentId, AgentRng, Position};
use crate::sim::developers::{continues_dead_end, reserved_for_grid};
use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, Plot, RoadClass, UNSTAMPED};
use crate::sim::params::SimParams;
use crate::sim::schedule::SimClock;
use crate::sim::services::{self, Service};
use crate::sim::setup::CityLayout;
use crate::sim::stats::{CityStats, residents_and_jobs};

/// What a planner lays out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PlannerKind {
    /// Parks.
    Park,
    /// The town hall and schools.
    Civic,
    /// Cemeteries.
    Cemetery,
}

/// A planner agent and what it remembers.
#[derive(Component, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Planner {
    /// What it lays out.
    pub kind: PlannerKind,
    /// Homes (plot ids) built since it last found them served, oldest first.
    #[serde(default)]
    pub pending: Vec<u32>,
    /// Parks, schools (with the town hall) or cemeteries laid out.
    #[serde(default)]
    pub placed: u32,
    /// Times it found no room for what a district called for.
    #[serde(default)]
    pub given_up: u32,
}

impl Planner {
    /// A new planner of `kind`.
    pub fn new(kind: PlannerKind) -> Self {
        Self {
            kind,
            pending: Vec::new(),
            placed: 0,
            given_up: 0,
        }
    }
}

/// Most homes a planner keeps waiting (the oldest are dropped beyond it).
const MAX_PENDING: usize = 20_000;
/// Districts (clusters of waiting homes) large enough to call for a
/// service that a planner weighs per look.
const DISTRICTS_PER_LOOK: usize = 4;
/// Most districts a planner forms per look, large enough or not (a bound
/// on a look's work when many small districts wait).
const DISTRICTS_FORMED_PER_LOOK: usize = 64;
/// Road patches a cemetery planner draws when it looks for a site.
const CEMETERY_DRAWS: u32 = 96;
/// How far out a cemetery's site lies, in radii of a disc of the town's
/// built area (from its seeds' centre): beyond the edge, where the town
/// has yet to grow.
const CEMETERY_OUT: (f32, f32) = (1.4, 2.6);
/// Storeys of a school.
const SCHOOL_STOREYS: u16 = 2;
/// Storeys of the town hall.
const TOWN_HALL_STOREYS: u16 = 4;
/// A school's plot (a building and its yard), patches.
const SCHOOL_PLOT: IVec2 = IVec2::new(4, 3);
/// The town hall's plot, patches.
const TOWN_HALL_PLOT: IVec2 = IVec2::new(3, 3);

/// Runs every planner, in agent-id order (see the module docs).
pub fn run_planners(
    mut grid: ResMut<PatchGrid>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    mut stats: ResMut<CityStats>,
    mut planners: Query<(&AgentId, &mut Position, &mut AgentRng, &mut Planner)>,
) {
    grid.flush_use_counts();
    let homes = std::mem::take(&mut grid.new_homes);
    let mut order: Vec<_> = planners.iter_mut().collect();
    order.sort_unstable_by_key(|(id, ..)| **id);
    let interval = params.planner_interval.max(1);
    for (_, mut pos, mut rng, mut planner) in order {
        if planner.kind != PlannerKind::Cemetery {
            planner.pending.extend_from_slice(&homes);
            let excess = planner.pending.len().saturating_sub(MAX_PENDING);
            planner.pending.drain(..excess);
        }
        // The town hall is sought on the first tick; if no plot fits yet,
        // again at every look, while schools go on being planned.
        let town_hall_due = planner.kind == PlannerKind::Civic
            && grid.town_hall == 0
            && planner.placed == 0
            && planner.given_up == 0;
        if !clock.tick.is_multiple_of(interval) && !town_hall_due {
            continue;
        }
        services::refresh(&mut grid, &params);
        let mut work = Work {
            grid: &mut grid,
            params: &params,
            layout: &layout,
            stats: &mut stats,
            tick: clock.tick,
        };
        let at = match planner.kind {
            PlannerKind::Park => work.plan_parks(&mut planner),
            PlannerKind::Civic => work.plan_civic(&mut planner),
            PlannerKind::Cemetery => work.plan_cemetery(&mut planner, &mut rng.0),
        };
        if let Some(at) = at {
            pos.0 = at;
        }
    }
    grid.flush_use_counts();
}

/// What a planner works on.
struct Work<'a> {
    grid: &'a mut PatchGrid,
    params: &'a SimParams,
    layout: &'a CityLayout,
    stats: &'a mut CityStats,
    tick: u32,
}

/// A district of waiting homes: their plot ids and their centre.
struct District {
    members: Vec<u32>,
    centre: IVec2,
    home_patches: u32,
    residents: f32,
}

impl Work<'_> {
    /// Whether patch `i` is open land a planner may lay `kind` on.
    fn open_for(&self, i: usize, kind: LandUse) -> bool {
        let grid = &*self.grid;
        let p = grid.position(i);
        grid.land_use[i] == LandUse::Empty
            && !grid.is_road(i)
            && grid.is_buildable_land(i)
            && grid.zone[i].allows(kind)
            && !(self.params.dead_ends_kept_free
                && continues_dead_end(
                    grid,
                    p,
                    (self.params.service_distance + self.params.dead_end_corridor) as i32,
                ))
            // Open ground may take in a strict grid's unbuilt lines (a park
            // over several blocks, as in a real grid); buildings may not.
            && (kind.is_open() || !reserved_for_grid(grid, self.layout, self.params, p))
    }

    /// Whether patch `i` lies beside a street (4-adjacent).
    fn on_street(&self, i: usize) -> bool {
        let p = self.grid.position(i);
        ORTHOGONAL.iter().any(|&d| {
            self.grid
                .try_index(p + d)
                .is_some_and(|j| self.grid.road[j] == RoadClass::Tertiary)
        })
    }

    /// Drops the waiting homes that are gone or now served by `service`.
    fn keep_unserved(&self, planner: &mut Planner, service: Service) {
        let grid = &*self.grid;
        planner.pending.retain(|&id| {
            // Ids from a world file are not trusted: 0 or past the plots is dropped.
            let Some(plot) = id.checked_sub(1).and_then(|k| grid.plots.get(k as usize)) else {
                return false;
            };
            plot.land_use == LandUse::Residential
                && grid.plot_id[grid.index(plot.min)] == id
                && !services::served(grid, service, plot.min, self.params)
        });
    }

    /// The districts of waiting homes: each the homes within `radius`
    /// patches of the oldest home not yet in a district; up to
    /// [`DISTRICTS_PER_LOOK`] of those that `large` accepts, out of at most
    /// [`DISTRICTS_FORMED_PER_LOOK`] formed (so a run of small districts
    /// among the oldest homes does not hide a large one behind them).
    fn districts(
        &self,
        planner: &Planner,
        radius: i32,
        large: &dyn Fn(&District) -> bool,
    ) -> Vec<District> {
        let mut taken = vec![false; planner.pending.len()];
        let mut out = Vec::new();
        let mut formed = 0;
        for k in 0..planner.pending.len() {
            if out.len() >= DISTRICTS_PER_LOOK || formed >= DISTRICTS_FORMED_PER_LOOK {
                break;
            }
            if taken[k] {
                continue;
            }
            let anchor = self.grid.plots[planner.pending[k] as usize - 1].min;
            let mut d = District {
                members: Vec::new(),
                centre: IVec2::ZERO,
                home_patches: 0,
                residents: 0.0,
            };
            let mut sum = IVec2::ZERO;
            for (m, &id) in planner.pending.iter().enumerate() {
                let plot = self.grid.plots[id as usize - 1];
                if taken[m] || (plot.min - anchor).abs().max_element() > radius {
                    continue;
                }
                taken[m] = true;
                d.members.push(id);
                sum += plot.min;
                let area = plot.area() as u32;
                d.home_patches += area;
                let density = self.grid.density[self.grid.index(plot.min)] as f32;
                d.residents += area as f32 * density * self.params.residents_per_density;
            }
            d.centre = sum / d.members.len() as i32;
            formed += 1;
            if large(&d) {
                out.push(d);
            }
        }
        out
    }

    /// How poor patch `i` is for building: steep ground and land beside
    /// water, 0 to about 2.
    fn poorness(&self, i: usize) -> f32 {
        let slope = crate::sim::terrain::slope_at(self.grid, i);
        let wd = self.grid.water_distance[i];
        let wet = if wd == UNSTAMPED {
            0.0
        } else {
            libm::powf(0.5, wd as f32 / 4.0)
        };
        (slope / 20.0).min(1.0) + wet
    }

    /// Grows a region of open land for `kind` from `seed`, best first by
    /// `cost(i, steps from the seed)`, up to `max` patches, never more than
    /// `reach` patches beyond the streets.
    fn grow(
        &self,
        seed: usize,
        kind: LandUse,
        max: usize,
        reach: u16,
        cost: &dyn Fn(usize, f32) -> f32,
    ) -> Vec<usize> {
        let mut region = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut heap = BinaryHeap::new();
        let key = |c: f32| Reverse((c * 1000.0).round() as i64);
        heap.push((key(cost(seed, 0.0)), Reverse(seed), 0u32));
        seen.insert(seed);
        while let Some((_, Reverse(i), d)) = heap.pop() {
            region.push(i);
            if region.len() >= max {
                break;
            }
            let p = self.grid.position(i);
            for dir in ORTHOGONAL {
                let Some(j) = self.grid.try_index(p + dir) else {
                    continue;
                };
                if seen.contains(&j)
                    || self.grid.road_distance[j] > reach
                    || !self.open_for(j, kind)
                {
                    continue;
                }
                seen.insert(j);
                heap.push((key(cost(j, (d + 1) as f32)), Reverse(j), d + 1));
            }
        }
        region.sort_unstable();
        region
    }

    /// Lays `kind` out on `patches` (at `storeys`), as plots of row runs;
    /// returns the plot ids. The statistics count plots (as a world file's
    /// check does): a park's rows are several, and parks and cemeteries
    /// are reported by their patches, not their plots.
    fn lay_out(&mut self, patches: &[usize], kind: LandUse, storeys: u16) -> Vec<u32> {
        let mut ids = Vec::new();
        let mut k = 0;
        while k < patches.len() {
            let start = patches[k];
            let mut end = k + 1;
            while end < patches.len()
                && patches[end] == patches[end - 1] + 1
                && self.grid.position(patches[end]).y == self.grid.position(start).y
            {
                end += 1;
            }
            let plot = Plot::rect(
                self.grid.position(start),
                IVec2::new((end - k) as i32, 1),
                kind,
                self.tick,
            );
            ids.push(self.commit(plot, storeys));
            k = end;
        }
        ids
    }

    /// Commits one plot of public land.
    fn commit(&mut self, plot: Plot, storeys: u16) -> u32 {
        let id = self.grid.add_plot(plot);
        let kind = plot.land_use as usize;
        for q in plot.patches() {
            let i = self.grid.index(q);
            // Public land is not cut into lots: a vacant lot it takes is
            // dissolved (its remainder is cut again when next wanted).
            self.grid.release_lot_at(i);
            self.grid.set_use(i, plot.land_use);
            self.grid.density[i] = storeys;
            self.grid.plot_id[i] = id;
            self.grid.tick_built[i] = self.tick;
            self.grid.mark_dirty(q);
            // Public land is part of the town: extenders roam round it and
            // carry the streets on past it.
            let (w, h) = (self.grid.width(), self.grid.height());
            PatchGrid::stamp_distance(
                &mut self.grid.developed_distance,
                w,
                h,
                q,
                self.layout.stamp_radius,
            );
            self.stats.built_elevation_sum += self.grid.elevation[i] as f64;
            self.stats.population[kind] += storeys as u64;
        }
        self.stats.buildings[kind] = self.stats.buildings[kind].saturating_add(1);
        self.stats.built_patches[kind] += plot.area() as u32;
        id
    }

    /// The park planner's look: a park for the largest district of homes
    /// beyond a park's walk, if it is large enough.
    fn plan_parks(&mut self, planner: &mut Planner) -> Option<IVec2> {
        self.keep_unserved(planner, Service::Park);
        let radius = (Service::Park.cap(self.params) as i32).max(1);
        let trigger = self.params.park_trigger_homes;
        let districts = self.districts(planner, radius, &|d| d.home_patches >= trigger);
        let district = districts
            .into_iter()
            .max_by_key(|d| (d.home_patches, Reverse(d.members[0])))?;
        let min = self.params.park_min_patches as usize;
        let max = (self.params.park_max_patches as usize).max(min);
        let seeds = self.sites_near(district.centre, 25, LandUse::Park, 3);
        let reach = (self.params.developer_roam_distance + 6) as u16;
        let mut best: Option<(Vec<usize>, IVec2)> = None;
        for seed in seeds {
            let origin = self.grid.position(seed);
            let region = self.grow(seed, LandUse::Park, max, reach, &|i, d| {
                let far = (self.grid.position(i) - origin).as_vec2().length();
                0.08 * d.max(far) - self.poorness(i)
            });
            if region.len() >= min {
                best = Some((region, origin));
                break;
            }
        }
        planner.pending.retain(|id| !district.members.contains(id));
        let Some((region, origin)) = best else {
            planner.given_up = planner.given_up.saturating_add(1);
            return None;
        };
        self.lay_out(&region, LandUse::Park, 1);
        services::note_service_land(self.grid, Service::Park, &region);
        planner.placed = planner.placed.saturating_add(1);
        Some(origin)
    }

    /// Open patches beside a street within `radius` of `centre`, the best
    /// `n` (distinct) by poorness, a painted zone for `kind`, and nearness.
    fn sites_near(&self, centre: IVec2, radius: i32, kind: LandUse, n: usize) -> Vec<usize> {
        let ctx = crate::sim::value::ValueContext::new(self.grid, self.params, self.layout);
        let mut scored: Vec<(i64, usize)> = Vec::new();
        for q in self.grid.window(centre, radius) {
            let i = self.grid.index(q);
            if !self.open_for(i, kind) || !self.on_street(i) {
                continue;
            }
            let near = (q - centre).as_vec2().length() / radius.max(1) as f32;
            let zoned = self.grid.zone[i].favours(kind) as u8 as f32;
            // The land quickest to reach is the dearest: parks go where
            // building is worth less.
            let dear = ctx.accessibility(q);
            let score = self.poorness(i) + zoned - near - dear;
            scored.push(((-score * 1000.0).round() as i64, i));
        }
        scored.sort_unstable();
        let mut out: Vec<usize> = Vec::new();
        for (_, i) in scored {
            let p = self.grid.position(i);
            if out
                .iter()
                .all(|&o| (self.grid.position(o) - p).abs().max_element() > 6)
            {
                out.push(i);
            }
            if out.len() >= n {
                break;
            }
        }
        out
    }

    /// The civic planner's look: the town hall first, then a school for
    /// the largest district of residents beyond a school's walk.
    fn plan_civic(&mut self, planner: &mut Planner) -> Option<IVec2> {
        if self.grid.town_hall == 0
            && let Some(&seed) = self.layout.spawn_points.first()
        {
            if let Some((min, size)) = self.rect_near(seed, 20, TOWN_HALL_PLOT) {
                let id = self.commit(
                    Plot::rect(min, size, LandUse::Civic, self.tick),
                    TOWN_HALL_STOREYS,
                );
                self.grid.town_hall = id;
                planner.placed = planner.placed.saturating_add(1);
                return Some(min);
            }
            // No plot fits near the first seed yet: schools are not held
            // back, and the town hall is sought again at the next look.
            planner.given_up = planner.given_up.saturating_add(1);
        }
        self.keep_unserved(planner, Service::School);
        let radius = (Service::School.cap(self.params) as i32 * 3 / 4).max(1);
        let trigger = self.params.school_trigger_residents as f32;
        let district = self
            .districts(planner, radius, &|d| d.residents >= trigger)
            .into_iter()
            .max_by(|a, b| {
                a.residents
                    .total_cmp(&b.residents)
                    .then(b.members[0].cmp(&a.members[0]))
            })?;
        planner.pending.retain(|id| !district.members.contains(id));
        let Some((min, size)) = self.rect_near(district.centre, 30, SCHOOL_PLOT) else {
            planner.given_up = planner.given_up.saturating_add(1);
            return None;
        };
        let id = self.commit(
            Plot::rect(min, size, LandUse::Civic, self.tick),
            SCHOOL_STOREYS,
        );
        let patches: Vec<usize> = self.grid.plots[id as usize - 1]
            .patches()
            .map(|q| self.grid.index(q))
            .collect();
        services::note_service_land(self.grid, Service::School, &patches);
        planner.placed = planner.placed.saturating_add(1);
        Some(min)
    }

    /// The lowest corner and the size of the open `size` rectangle (either
    /// way round) beside a street nearest `centre`, within `radius`.
    fn rect_near(&self, centre: IVec2, radius: i32, size: IVec2) -> Option<(IVec2, IVec2)> {
        let mut best: Option<(i32, IVec2, IVec2)> = None;
        for q in self.grid.window(centre, radius) {
            for s in [size, IVec2::new(size.y, size.x)] {
                let mid = q * 2 + s - IVec2::ONE - centre * 2;
                let d = mid.length_squared();
                if best.is_some_and(|(b, _, _)| d >= b) {
                    continue;
                }
                if !self.grid.contains(q + s - IVec2::ONE) {
                    continue;
                }
                let plot = Plot::rect(q, s, LandUse::Civic, self.tick);
                let mut street = false;
                let fits = plot.patches().all(|r| {
                    let i = self.grid.index(r);
                    street |= self.on_street(i);
                    self.open_for(i, LandUse::Civic)
                });
                if fits && street {
                    best = Some((d, q, s));
                }
            }
        }
        best.map(|(_, q, s)| (q, s))
    }

    /// The cemetery planner's look: one more cemetery when the residents
    /// call for it, at the town's edge.
    fn plan_cemetery(&mut self, planner: &mut Planner, rng: &mut impl Rng) -> Option<IVec2> {
        let (residents, _) = residents_and_jobs(&self.stats.population, self.params);
        let wanted = residents / self.params.residents_per_cemetery.max(1) as u64;
        let tried = planner.placed as u64 + planner.given_up as u64;
        if tried >= wanted || self.grid.road_patches.is_empty() {
            return None;
        }
        let seeds = &self.layout.spawn_points;
        let centre = seeds.iter().fold(IVec2::ZERO, |a, s| a + *s) / seeds.len().max(1) as i32;
        // The town's area: what is built and laid out, and its vacant lots
        // (land already cut for building).
        let private: u32 = LandUse::BUILT
            .iter()
            .filter(|k| k.is_developed())
            .map(|k| self.stats.built_patches[*k as usize])
            .sum();
        let vacant = self.grid.lot_patches().saturating_sub(private);
        let built = self.stats.developed_patches() + vacant;
        let edge = (built as f32 / std::f32::consts::PI).sqrt();
        let mut candidates: Vec<(i64, usize)> = Vec::new();
        for _ in 0..CEMETERY_DRAWS {
            let r = self.grid.road_patches[rng.random_range(0..self.grid.road_patches.len())];
            let p = self.grid.position(r as usize);
            let out = (p - centre).as_vec2().length() / edge.max(1.0);
            if !(CEMETERY_OUT.0..=CEMETERY_OUT.1).contains(&out) {
                continue;
            }
            for d in ORTHOGONAL {
                let Some(i) = self.grid.try_index(p + d) else {
                    continue;
                };
                if !self.open_for(i, LandUse::Cemetery) {
                    continue;
                }
                let hilly = (crate::sim::terrain::slope_at(self.grid, i) / 15.0).min(1.0);
                let quiet = 1.0 - (self.grid.housing_count[i] as f32 / 100.0).min(1.0);
                let zoned = self.grid.zone[i].favours(LandUse::Cemetery) as u8 as f32;
                let score = hilly + quiet + zoned + 0.3 * out;
                candidates.push(((-score * 1000.0).round() as i64, i));
                break;
            }
        }
        candidates.sort_unstable();
        candidates.dedup_by_key(|c| c.1);
        let want = self.params.cemetery_patches as usize;
        // Beyond the streets: a cemetery may front a primary out of town.
        let reach = u16::MAX;
        for &(_, seed) in candidates.iter().take(4) {
            let origin = self.grid.position(seed);
            let region = self.grow(seed, LandUse::Cemetery, want, reach, &|i, d| {
                let far = (self.grid.position(i) - origin).as_vec2().length();
                0.08 * d.max(far)
                    - 0.5 * (crate::sim::terrain::slope_at(self.grid, i) / 15.0).min(1.0)
            });
            if region.len() * 5 >= want * 3 {
                self.lay_out(&region, LandUse::Cemetery, 1);
                planner.placed = planner.placed.saturating_add(1);
                return Some(origin);
            }
        }
        planner.given_up = planner.given_up.saturating_add(1);
        None
    }
}
