//! Building developers, section 4 of the paper: residential and commercial
//! agents roam near the roads, propose plots on empty land and commit them
//! only when building raises the land's value; on a plot of their own kind
//! they raise its density when that raises the value. Model version 7 makes
//! value steer: hops are chosen by the value they gain, a plot must be
//! worth the going value of the built land nearby, and the land goes to the
//! use that bids the most for it (see the README's Land value).

use bevy::math::IVec2;
use bevy::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::sim::agents::{AgentId, AgentRng, Developer, Position};
use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, Plot, Zone};
use crate::sim::journal::{BuildingRecord, CommitJournal, farthest_road};
use crate::sim::lots::{self, Limits, LotPlan};
use crate::sim::parallel::{
    Adaptive, DEVELOPERS_IN_PARALLEL, Phase, Planned, SimThreads, TickOptions, TickProfile,
    plan_all, thread_count,
};
use crate::sim::params::SimParams;
use crate::sim::roads::style_at;
use crate::sim::schedule::SimClock;
use crate::sim::setup::CityLayout;
use crate::sim::stats::CityStats;
use crate::sim::value::ValueContext;

/// Every developer hops, then tries to build or densify where it lands.
///
/// The tick runs in two phases so that developers use every core and the
/// world stays the same for any thread count. First every developer plans
/// its step in parallel on the grid as the phase began (moving, choosing a
/// plot, weighing its value), recording the window of patches its plan
/// read. Then the plans commit one by one in agent-id order; a plan whose
/// window holds a patch an earlier commit of this phase wrote is planned
/// again, on the grid as it now stands, from the agent's state before the
/// phase. A plan that read nothing another changed is exactly the plan the
/// agent would have made in turn, so the result equals one agent after
/// another, whatever the number of threads.
pub fn run_developers(
    mut grid: ResMut<PatchGrid>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    mut stats: ResMut<CityStats>,
    mut journal: ResMut<CommitJournal>,
    mut written: Local<WrittenPatches>,
    options: Res<TickOptions>,
    threads: Option<Res<SimThreads>>,
    mut profile: ResMut<TickProfile>,
    mut workspaces: Local<Vec<()>>,
    mut adaptive: Local<Adaptive>,
    mut agents: Query<(&AgentId, &mut Position, &mut AgentRng, &mut Developer)>,
) {
    grid.flush_use_counts();
    let mut order: Vec<_> = agents.iter_mut().collect();
    order.sort_unstable_by_key(|(id, ..)| **id);
    let starts: Vec<DeveloperStart> = order
        .iter()
        .map(|(_, pos, rng, dev)| DeveloperStart {
            pos: pos.0,
            rng: rng.0.clone(),
            dev: **dev,
        })
        .collect();
    let wanted = industry_wanted(&stats, &params);
    let planner = Planner {
        grid: &grid,
        params: &params,
        layout: &layout,
        industry_wanted: wanted,
    };
    let started = std::time::Instant::now();
    let threads = adaptive.threads(thread_count(threads.map(|t| t.0)));
    let plans = plan_all(
        &starts,
        threads,
        DEVELOPERS_IN_PARALLEL,
        &mut workspaces,
        || (),
        |s, _| planner.plan(s.clone()),
    );
    let mut planned = Planned::new(plans, Phase::Developers, started, &mut profile);
    written.reset(grid.len());
    for (k, (_, mut pos, mut rng, mut dev)) in order.into_iter().enumerate() {
        let stale = |p: &Plan| written.any_in(&grid, p.window);
        let plan = match planned.take(k, options.replan_every_agent, stale) {
            Some(plan) => plan,
            None => Planner {
                grid: &grid,
                params: &params,
                layout: &layout,
                industry_wanted: wanted,
            }
            .plan(starts[k].clone()),
        };
        let built = commit(
            &mut grid,
            &params,
            &layout,
            &mut stats,
            &mut journal,
            &mut written,
            clock.tick,
            &plan.action,
        );
        debug_assert_eq!(built, !matches!(plan.action, Action::Nothing));
        pos.0 = plan.pos;
        rng.0 = plan.rng;
        *dev = plan.dev;
    }
    planned.finish(&mut profile, &mut adaptive);
}

/// A developer's state as the phase began.
#[derive(Clone)]
struct DeveloperStart {
    pos: IVec2,
    rng: ChaCha8Rng,
    dev: Developer,
}

/// What a developer decided to do this tick.
#[derive(Clone)]
enum Action {
    /// Nothing: no plot raised the value.
    Nothing,
    /// Cut the lots of the plan and build `plot` on its lot (value of its
    /// patches before and after).
    Build(Box<LotPlan>, Plot, f32, f32),
    /// Raise plot `id` from `density` by one (value before and after).
    Densify(u32, u16, f32, f32),
}

/// A developer's plan, made on the grid as the phase began.
#[derive(Clone)]
struct Plan {
    pos: IVec2,
    rng: ChaCha8Rng,
    dev: Developer,
    action: Action,
    /// Every patch whose use, density or plot the plan read lies in this
    /// window (inclusive corners).
    window: (IVec2, IVec2),
}

/// Patches written by this phase's commits so far.
#[derive(Default)]
pub struct WrittenPatches {
    mark: Vec<bool>,
    list: Vec<u32>,
}

impl WrittenPatches {
    fn reset(&mut self, n: usize) {
        if self.mark.len() != n {
            self.mark = vec![false; n];
        } else {
            for &i in &self.list {
                self.mark[i as usize] = false;
            }
        }
        self.list.clear();
    }

    fn note(&mut self, i: usize) {
        if !self.mark[i] {
            self.mark[i] = true;
            self.list.push(i as u32);
        }
    }

    /// Whether any patch of the window was written.
    fn any_in(&self, grid: &PatchGrid, (lo, hi): (IVec2, IVec2)) -> bool {
        if self.list.is_empty() {
            return false;
        }
        let (lo, hi) = (grid.clamp(lo), grid.clamp(hi));
        (lo.y..=hi.y).any(|y| (lo.x..=hi.x).any(|x| self.mark[grid.index(IVec2::new(x, y))]))
    }
}

/// A street patch somewhere in the city for a restless developer: the
/// sweetest of a few random ones, so honey draws developers from afar.
/// Primaries are passed over (up to a few draws per candidate): land is
/// served by streets, and a long primary out to the map's edge would
/// otherwise strand developers in open country.
fn relocate(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    kind: LandUse,
    rng: &mut impl Rng,
) -> IVec2 {
    let honey = Zone::honey_index(kind).map(|h| &grid.honey[h]);
    let mut best = (0u8, grid.road_patches[0]);
    let draw = |rng: &mut dyn rand::RngCore| {
        let mut i = grid.road_patches[rng.random_range(0..grid.road_patches.len())];
        for _ in 0..RELOCATE_DRAWS {
            if grid.road[i as usize] == crate::sim::grid::RoadClass::Tertiary {
                break;
            }
            i = grid.road_patches[rng.random_range(0..grid.road_patches.len())];
        }
        i
    };
    if kind == LandUse::Industrial {
        // Works look for the best land for works among the candidates
        // (twice as many: the town has little of it).
        let ctx = ValueContext::new(grid, params, layout);
        let mut best: Option<(f32, u32)> = None;
        for _ in 0..params.developer_relocate_candidates * 2 {
            let i = draw(rng);
            let worth = ctx.industrial_land(i as usize);
            if best.is_none_or(|(b, _)| worth > b) {
                best = Some((worth, i));
            }
        }
        return grid.position(best.map_or(grid.road_patches[0], |b| b.1) as usize);
    }
    for n in 0..params.developer_relocate_candidates {
        let i = draw(rng);
        let sweet = grid
            .window(grid.position(i as usize), 3)
            .map(|q| honey.map_or(0, |h| h[grid.index(q)]))
            .max()
            .unwrap_or(0);
        if n == 0 || sweet > best.0 {
            best = (sweet, i);
        }
    }
    grid.position(best.1 as usize)
}

/// Draws past primaries per relocation candidate.
const RELOCATE_DRAWS: u32 = 8;

/// Whether `p` lies within `reach` patches straight ahead of a dead-end road:
/// that corridor is kept free so the road can always be extended.
pub(crate) fn continues_dead_end(grid: &PatchGrid, p: IVec2, reach: i32) -> bool {
    ORTHOGONAL.iter().any(|&d| {
        (1..=reach).any(|k| {
            let tip = p - d * k;
            grid.is_road_at(tip) && grid.is_road_at(tip - d) && grid.road_neighbours(tip) == 1
        })
    })
}

/// Whether `p` lies on a grid line of a strict grid (deviation 0): those
/// lines are the pre-established pattern roads must follow, so nothing is
/// built on them.
pub(crate) fn reserved_for_grid(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    p: IVec2,
) -> bool {
    let style = style_at(grid, layout, params, grid.index(p));
    let rel = p - layout.grid_origin;
    style.grid_deviation == 0.0 && style.grid_offset(rel.x, rel.y) == 0
}

/// The built land around a proposed plot.
#[derive(Clone, Copy)]
struct BuiltNearby {
    /// Mean land terms (water, elevation).
    land_value: f32,
    /// Share that is commercial.
    commercial_share: f32,
}

/// Everything a developer reads to plan its step (never writes).
struct Planner<'a> {
    grid: &'a PatchGrid,
    params: &'a SimParams,
    layout: &'a CityLayout,
    /// Whether the town wants more works (see [`industry_wanted`]), as the
    /// phase began.
    industry_wanted: bool,
}

/// Whether the town wants more works: the floor of industry below
/// `industrial_floor_share` of the floor of commerce and industry
/// together. Works follow the town's demand for them, not the land alone.
fn industry_wanted(stats: &CityStats, params: &SimParams) -> bool {
    let industrial = stats.population[LandUse::Industrial as usize] as f32;
    let commercial = stats.population[LandUse::Commercial as usize] as f32;
    industrial < params.industrial_floor_share * (industrial + commercial)
}

impl Planner<'_> {
    /// The developer's whole step: move, then build or densify where it lands.
    fn plan(&self, start: DeveloperStart) -> Plan {
        let DeveloperStart {
            mut pos,
            mut rng,
            mut dev,
        } = start;
        let (grid, params) = (self.grid, self.params);
        let restless = params.developer_restless_ticks;
        if restless > 0 && dev.idle_ticks >= restless && !grid.road_patches.is_empty() {
            pos = relocate(grid, params, self.layout, dev.kind, &mut rng);
            dev.idle_ticks = 0;
        }
        let (next, hop_window) = self.hop(dev.kind, pos, &mut rng);
        pos = next;
        let (action, window) = if dev.kind == LandUse::Industrial && !self.industry_wanted {
            // The town has the works it needs: wait where it stands.
            (Action::Nothing, (pos, pos))
        } else {
            self.develop(pos, dev.kind, dev.idle_ticks)
        };
        let window = (window.0.min(hop_window.0), window.1.max(hop_window.1));
        if matches!(action, Action::Nothing) {
            dev.idle_ticks = dev.idle_ticks.saturating_add(1);
        } else {
            dev.idle_ticks = 0;
        }
        Plan {
            pos,
            rng,
            dev,
            action,
            window,
        }
    }

    fn context(&self) -> ValueContext<'_> {
        ValueContext::new(self.grid, self.params, self.layout)
    }

    /// A random hop that keeps the developer within its roaming distance of
    /// a road. Of `developer_hop_candidates` sampled hops it takes the one
    /// where building gains its kind the most value: a new building
    /// (density 1) on open land it may build, over the bare land, or one
    /// more storey on a plot of its own kind (honey and zones are terms of
    /// that value). Returns the new
    /// position and the window of patches the choice read.
    fn hop(&self, kind: LandUse, pos: IVec2, rng: &mut impl Rng) -> (IVec2, (IVec2, IVec2)) {
        let (grid, params) = (self.grid, self.params);
        let r = params.developer_hop as i32;
        let ctx = self.context();
        let mut best: Option<(f32, IVec2)> = None;
        let mut window = (pos, pos);
        for _ in 0..params.developer_hop_candidates {
            let next = pos + IVec2::new(rng.random_range(-r..=r), rng.random_range(-r..=r));
            let Some(i) = grid.try_index(next) else {
                continue;
            };
            if grid.water[i] || grid.road_distance[i] as u32 > params.developer_roam_distance {
                continue;
            }
            window = (window.0.min(next), window.1.max(next));
            let worth = if grid.land_use[i] == kind {
                let (d, id) = (grid.density[i], grid.plot_id[i]);
                if d < params.max_density_for(kind) {
                    let (now, one_more) = ctx.terms_and_one_more(next, kind, d, id);
                    one_more.total() - now.total()
                } else {
                    f32::MIN
                }
            } else if self.may_build(next, kind) {
                ctx.terms(next, kind, 1, 0).total() - ctx.land_terms(i).total()
            } else {
                f32::MIN
            };
            if best.is_none_or(|(b, _)| worth > b) {
                best = Some((worth, next));
            }
        }
        let reach = IVec2::splat(params.neighbourhood_radius as i32 + 1);
        let window = (window.0 - reach, window.1 + reach);
        (best.map_or(pos, |(_, p)| p), window)
    }

    /// The window of patches read when looking at `plot` and its neighbours.
    fn window_around(&self, p: IVec2, plot: &Plot) -> (IVec2, IVec2) {
        // (The bounding box: a plot's patches all lie within it.)
        let r = IVec2::splat(self.params.neighbourhood_radius as i32 + 1);
        let lo = p.min(plot.min);
        let hi = p.max(plot.min + plot.size - IVec2::ONE);
        (lo - r, hi + r)
    }

    /// Builds or densifies at `p`, if that raises the value.
    fn develop(&self, p: IVec2, kind: LandUse, idle: u32) -> (Action, (IVec2, IVec2)) {
        let i = self.grid.index(p);
        let here = (p, p);
        if self.grid.land_use[i] == kind {
            let Some(plot) = self.grid.plot_at(i).copied() else {
                return (Action::Nothing, here);
            };
            // A building left beyond the roam distance (the stub that served
            // it was taken up) is no longer worked on.
            let roam = self.params.developer_roam_distance;
            if plot
                .patches()
                .all(|q| self.grid.road_distance[self.grid.index(q)] as u32 > roam)
            {
                return (Action::Nothing, here);
            }
            return (self.densify(i, kind, &plot), self.window_around(p, &plot));
        }
        if !self.may_build(p, kind) {
            return (Action::Nothing, here);
        }
        let coarse = Limits {
            max_area: self.params.block_lot_max,
            max_frontage: lots::COARSE_FRONTAGE,
            irregularity: self.params.lot_irregularity,
        };
        let (plan, read) = lots::plan_lot(self.grid, coarse, p, kind);
        let Some(plan) = plan else {
            return (Action::Nothing, read);
        };
        let shape = plan.shape(self.grid);
        let plot = Plot::on(shape, kind, 0, 0);
        let (lo, hi) = self.window_around(p, &plot);
        let window = (lo.min(plan.window.0), hi.max(plan.window.1));
        if !shape.patches().all(|q| self.may_build_on_lot(q, kind)) {
            return (Action::Nothing, window);
        }
        (self.build(plot, idle, plan), window)
    }

    /// Whether a developer of `kind` may build on patch `p` of a lot it
    /// took: open land it may build (zones, the corridors kept free for
    /// roads), at any distance (the lot's frontage serves it).
    fn may_build_on_lot(&self, p: IVec2, kind: LandUse) -> bool {
        let Some(i) = self.grid.try_index(p) else {
            return false;
        };
        self.grid.land_use[i] == LandUse::Empty
            && !self.grid.is_road(i)
            && self.grid.is_buildable_land(i)
            && self.grid.zone[i].allows(kind)
            && !(self.params.dead_ends_kept_free
                && continues_dead_end(
                    self.grid,
                    p,
                    (self.params.service_distance + self.params.dead_end_corridor) as i32,
                ))
            && !reserved_for_grid(self.grid, self.layout, self.params, p)
    }

    /// Whether a developer of `kind` may put a new building on `p`: land
    /// it may build on a lot, within its roaming distance of a street.
    fn may_build(&self, p: IVec2, kind: LandUse) -> bool {
        self.may_build_on_lot(p, kind)
            && self.grid.road_distance[self.grid.index(p)] as u32
                <= self.params.developer_roam_distance
    }

    /// Building `plot`, if the building raises the value of its land and
    /// is worth at least the going value of comparable land nearby, less
    /// `going_value_slack` for every tick the developer has gone without
    /// building and one more (a developer short of good land lowers its
    /// asking price, so the city never stops at land a little worse than
    /// what it built).
    ///
    /// The going value is what the same building (same use, density and
    /// neighbours) would be worth on the built land around the plot: it
    /// differs from the plot's own value only by the land's own terms
    /// (water, elevation), so a plot is built when its land is about as
    /// good as the land already built nearby. Those terms, which cancel
    /// against the bare patch, steer here.
    fn build(&self, plot: Plot, idle: u32, lots: LotPlan) -> Action {
        let ctx = self.context();
        let (rival, slack) = match plot.land_use {
            LandUse::Commercial => (LandUse::Residential, self.params.value.rival_bid_slack),
            _ => (LandUse::Commercial, self.params.value.housing_yield_slack),
        };
        // Each patch's surroundings read once for both uses (the rival's
        // bid is asked for below only where the land is contested).
        let (mut before, mut after, mut land) = (0.0, 0.0, 0.0);
        let mut rival_terms = Vec::with_capacity(plot.area() as usize);
        let sums = ctx.neighbour_sums(plot.min, plot.min + plot.size - IVec2::ONE);
        for q in plot.patches() {
            let i = ctx.grid.index(q);
            let bare = ctx.land_terms(i).total();
            before += bare;
            land += bare;
            let [own, other] = ctx.terms_for_in(&sums, q, [plot.land_use, rival], 1);
            after += own.total();
            rival_terms.push(other.total());
        }
        if after <= before {
            return Action::Nothing;
        }
        let nearby = self.built_land_near(&plot);
        // (Each test below is pure: their order changes nothing but the
        // work, so the cheap going value comes before the rival's bid.)
        if let Some(nearby) = &nearby {
            let area = plot.area() as f32;
            let going = after - land + nearby.land_value * area;
            let slack = self.params.value.going_value_slack * (1 + idle.min(1000)) as f32;
            if after < going - slack * area {
                return Action::Nothing;
            }
        }
        // The land goes to the use that bids the most for it, give or take
        // a slack: `rival_bid_slack` for commerce against housing, and the
        // wider `housing_yield_slack` for housing, the city's default use,
        // against commerce, and only where commerce has taken root (most of
        // the built land nearby) or honey painted for it calls it, so
        // housing is never shut out of a town.
        let sweet_for_rival = Zone::honey_index(rival).is_some_and(|h| {
            plot.patches()
                .any(|q| ctx.grid.honey[h][ctx.grid.index(q)] > 0)
        });
        // Industry bids for no one's land: its accessibility term keeps it
        // from the land quickest to reach, and the nuisance terms keep it
        // and housing (and commerce) apart.
        let contested = match plot.land_use {
            LandUse::Commercial => true,
            LandUse::Residential => {
                sweet_for_rival
                    || nearby.is_some_and(|n| n.commercial_share > 0.5)
                    || ctx.accessibility(plot.min) > self.params.value.contested_access
            }
            _ => false,
        };
        if contested && ctx.grid.zone[ctx.grid.index(plot.min)].allows(rival) {
            let bid: f32 = rival_terms.iter().copied().sum();
            if after < bid - slack * plot.area() as f32 {
                return Action::Nothing;
            }
        }
        Action::Build(Box::new(lots), plot, before, after)
    }

    /// The built patches within the neighbourhood radius of `plot`, outside
    /// it: their mean land terms (water, elevation) and commercial share;
    /// `None` if none is built.
    fn built_land_near(&self, plot: &Plot) -> Option<BuiltNearby> {
        let ctx = self.context();
        let r = IVec2::splat(self.params.neighbourhood_radius as i32);
        let lo = self.grid.clamp(plot.min - r);
        let hi = self.grid.clamp(plot.min + plot.size - IVec2::ONE + r);
        let (mut n, mut sum, mut commercial) = (0u32, 0.0f32, 0u32);
        for y in lo.y..=hi.y {
            for x in lo.x..=hi.x {
                let q = IVec2::new(x, y);
                let inside = plot.contains(q);
                let j = self.grid.index(q);
                if inside || !self.grid.land_use[j].is_developed() {
                    continue;
                }
                n += 1;
                commercial += (self.grid.land_use[j] == LandUse::Commercial) as u32;
                sum += ctx.land_terms(j).total();
            }
        }
        (n > 0).then(|| BuiltNearby {
            land_value: sum / n as f32,
            commercial_share: commercial as f32 / n as f32,
        })
    }

    /// Raising the plot at `i` by one, if that raises its value.
    fn densify(&self, i: usize, kind: LandUse, plot: &Plot) -> Action {
        let density = self.grid.density[i];
        if density >= self.params.max_density_for(kind) {
            return Action::Nothing;
        }
        let id = self.grid.plot_id[i];
        let ctx = self.context();
        let (mut before, mut after) = (0.0, 0.0);
        for q in plot.patches() {
            let (now, one_more) = ctx.terms_and_one_more(q, kind, density, id);
            before += now.total();
            after += one_more.total();
        }
        if after <= before {
            return Action::Nothing;
        }
        Action::Densify(id, density, before, after)
    }
}

/// Carries out a developer's action; true when something was built.
fn commit(
    grid: &mut PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    stats: &mut CityStats,
    journal: &mut CommitJournal,
    written: &mut WrittenPatches,
    tick: u32,
    action: &Action,
) -> bool {
    let (plot, id, density, (before, after)) = match action {
        Action::Nothing => return false,
        Action::Build(lots, plot, before, after) => {
            let (before, after) = (*before, *after);
            let lot = lots::apply(grid, lots, |i| written.note(i));
            let plot = Plot {
                lot,
                built: tick,
                rebuilt: tick,
                ..*plot
            };
            let id = grid.add_plot(plot);
            let kind = plot.land_use as usize;
            let (w, h) = (grid.width(), grid.height());
            for q in plot.patches() {
                let i = grid.index(q);
                grid.set_use(i, plot.land_use);
                grid.density[i] = 1;
                grid.plot_id[i] = id;
                grid.tick_built[i] = tick;
                grid.mark_dirty(q);
                written.note(i);
                PatchGrid::stamp_distance(
                    &mut grid.developed_distance,
                    w,
                    h,
                    q,
                    layout.stamp_radius,
                );
                stats.built_elevation_sum += grid.elevation[i] as f64;
            }
            stats.buildings[kind] = stats.buildings[kind].saturating_add(1);
            stats.built_patches[kind] += plot.area() as u32;
            stats.population[kind] += plot.area() as u64;
            if plot.land_use == LandUse::Residential {
                grid.new_homes.push(id);
            }
            (plot, id, 1, (before, after))
        }
        &Action::Densify(id, density, before, after) => {
            let kind = grid.plots[id as usize - 1].land_use;
            if lots::form_of(kind, density) != lots::form_of(kind, density + 1) {
                // A step of form: the building is replaced, and its age
                // starts again.
                grid.plots[id as usize - 1].rebuilt = tick;
                stats.rebuilt = stats.rebuilt.saturating_add(1);
            }
            let plot = grid.plots[id as usize - 1];
            for q in plot.patches() {
                let j = grid.index(q);
                grid.density[j] += 1;
                grid.tick_built[j] = tick;
                grid.mark_dirty(q);
                written.note(j);
            }
            stats.population[plot.land_use as usize] += plot.area() as u64;
            (plot, id, density + 1, (before, after))
        }
    };
    if journal.enabled {
        let ctx = ValueContext::new(grid, params, layout);
        journal.buildings.push(BuildingRecord {
            tick,
            plot: id,
            land_use: plot.land_use,
            density,
            area: plot.area() as u32,
            farthest_road: farthest_road(grid, plot.patches()),
            nearest_road: plot
                .patches()
                .map(|q| grid.road_distance[grid.index(q)])
                .min()
                .unwrap_or(u16::MAX),
            frontage: lots::frontage(grid, plot.patches()),
            value_before: before,
            value_after: after,
            terms: ctx.terms(plot.min, plot.land_use, density, id),
        });
    }
    true
}
