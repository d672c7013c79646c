//! Primary road builders: the agents that plan and lay the arterials.
//!
//! The plan ([`Planner`]) is a queue of routes to build:
//!
//! 1. **Join the seeds**: the links of a minimum spanning tree of the city
//!    seeds (by straight distance), shortest first.
//! 2. **Lead out**: `primary_exits` routes from the seed nearest each
//!    heading to the map's edge, the headings spread evenly and turned so
//!    that as many as possible reach land on the edge.
//! 3. **Close the loops that matter**: once the queue is empty, each link of
//!    the seeds' relative-neighbourhood graph that is not in the tree is
//!    built if the primaries between its two seeds run more than 1.5 times
//!    their straight distance (or do not join them at all).
//! 4. **Grow with the city**: every [`GROWTH_CHECK_EVERY`] ticks, when no
//!    builder is busy, the built patch farthest from every primary, if it
//!    lies farther than half of `primary_spacing`, gets an arterial: a route
//!    from it to the nearest primary. (A second leg on from it to the map's
//!    edge was tried: primaries then made 41 % of the default city's road
//!    patches instead of 34 %, and trips were no shorter.)
//!
//! Each [`PrimaryBuilder`] takes the next route in the queue and searches it
//! one piece per tick ([`super::route`]), laying each piece as it goes.

use std::collections::{HashMap, VecDeque};

use bevy::math::{IVec2, Vec2};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::agents::{AgentId, Position};
use crate::sim::grid::PatchGrid;
use crate::sim::params::SimParams;
use crate::sim::schedule::SimClock;
use crate::sim::setup::{CityEpoch, CityLayout};
use crate::sim::stats::CityStats;
use crate::sim::streets::simplify;
use crate::sim::units::METRES_PER_PATCH;

use super::route::{Goal, Guide, Piece, RouteCosts, RouteTerrain, search_piece};
use super::{PrimaryNetwork, PrimaryRoad, PrimarySource, centre_of, station_key};

/// Ticks between two looks for built land far from every primary.
pub const GROWTH_CHECK_EVERY: u32 = 100;

/// Douglas-Peucker tolerance (metres) of a piece's centreline.
pub const ROUTE_TOLERANCE: f32 = 4.5;

/// A route network distance over this many times the straight distance
/// between two seeds gets a link of its own.
pub const LINK_DETOUR: f32 = 1.5;

/// A primary road builder: an agent that lays the routes of the plan.
#[derive(Component, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PrimaryBuilder {
    /// The route it is building, if any.
    pub job: Option<PrimaryJob>,
}

/// One route to build.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimaryJob {
    /// Why it is built.
    pub source: PrimarySource,
    /// Its route id (its pieces share it).
    pub route: u32,
    /// Where it starts.
    pub start: IVec2,
    /// Where it goes; for a link, the seed it joins (see [`PrimaryJob::seed`]).
    pub goal: Goal,
    /// For a link: the city seed (index into the layout's seeds) it joins.
    pub seed: Option<u32>,
    /// Where the next piece starts.
    pub head: IVec2,
    /// Pieces laid so far.
    pub pieces: u32,
    /// The goal the route's guide was searched for, and how many road
    /// pieces stood then (its guide is a function of these and the land).
    #[serde(default)]
    pub guide_for: Option<(Goal, u32)>,
}

impl PrimaryJob {
    /// A route of `source` from `start` toward `goal`, not begun.
    pub fn new(source: PrimarySource, route: u32, start: IVec2, goal: Goal) -> Self {
        Self {
            source,
            route,
            start,
            goal,
            seed: None,
            head: start,
            pieces: 0,
            guide_for: None,
        }
    }

    /// The legs of one route through `points` (metres), each from a
    /// point's patch to the next one's, in order.
    pub fn legs(source: PrimarySource, route: u32, points: &[Vec2]) -> Vec<Self> {
        points
            .windows(2)
            .map(|w| {
                let (a, b) = (super::patch_of(w[0]), super::patch_of(w[1]));
                Self::new(source, route, a, Goal::Point(b))
            })
            .collect()
    }
}

/// The builders' plan (see the module docs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Planner {
    /// Routes waiting for a builder, in order.
    pub queue: VecDeque<PrimaryJob>,
    /// City seeds planned for so far.
    pub seeds_planned: u32,
    /// Whether the relative-neighbourhood links have been looked at since
    /// the last seed was planned.
    pub links_checked: bool,
    /// Routes given up: blocked, or too long.
    pub failed: u32,
    /// What the builders found worth saying (a route given up, a route
    /// steeper than the limit), newest last; at most [`MAX_REPORTS`].
    pub reports: Vec<String>,
}

/// Most reports kept.
pub const MAX_REPORTS: usize = 32;

impl Planner {
    fn report(&mut self, text: String) {
        if self.reports.len() >= MAX_REPORTS {
            self.reports.remove(0);
        }
        self.reports.push(text);
    }
}

/// What the builders keep between ticks that follows from the world
/// alone: the route terrain and each route's guide.
#[derive(Default)]
pub struct BuilderCache {
    epoch: u64,
    terrain: Option<RouteTerrain>,
    /// Per route: the goal and road count the guide was searched for.
    guides: HashMap<u32, ((Goal, u32), Guide)>,
}

/// The builders' system: plans, then lets each builder (in id order) lay
/// one piece of its route.
#[allow(clippy::too_many_arguments)]
pub fn run_primary_builders(
    mut grid: ResMut<PatchGrid>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    epoch: Option<Res<CityEpoch>>,
    mut stats: ResMut<CityStats>,
    mut network: ResMut<PrimaryNetwork>,
    mut cache: Local<BuilderCache>,
    mut builders: Query<(&AgentId, &mut Position, &mut PrimaryBuilder)>,
) {
    let mut order: Vec<_> = builders.iter_mut().collect();
    if order.is_empty() {
        return;
    }
    order.sort_unstable_by_key(|(id, ..)| **id);
    let e = epoch.map_or(0, |e| e.0);
    let made_for = RouteTerrain::key(&params);
    let stale = cache
        .terrain
        .as_ref()
        .is_none_or(|t| t.made_for != made_for);
    if cache.epoch != e || stale {
        *cache = BuilderCache {
            epoch: e,
            terrain: Some(RouteTerrain::new(&grid, &layout, &params)),
            guides: HashMap::new(),
        };
    }
    let busy = order.iter().any(|(_, _, b)| b.job.is_some());
    plan(&grid, &params, &layout, &mut network, busy, clock.tick);
    let BuilderCache {
        terrain, guides, ..
    } = &mut *cache;
    let terrain = terrain.as_ref().expect("made above");
    for (_, pos, builder) in order.iter_mut() {
        if builder.job.is_none() {
            builder.job = network.plan.queue.pop_front();
        }
        let Some(mut job) = builder.job.take() else {
            continue;
        };
        pos.0 = job.head;
        let done = build_piece(
            &mut grid,
            &params,
            &layout,
            &mut stats,
            &mut network,
            terrain,
            guides,
            &mut job,
            clock.tick,
        );
        pos.0 = job.head;
        if done {
            guides.remove(&job.route);
        } else {
            builder.job = Some(job);
        }
    }
}

/// The goal a job heads for now: a link's seed, or any route through it.
fn current_goal(network: &PrimaryNetwork, layout: &CityLayout, job: &PrimaryJob) -> Goal {
    let Some(seed) = job.seed else {
        return job.goal.clone();
    };
    let at = layout.spawn_points[seed as usize];
    let routes = routes_joined_to(network, at, job.route);
    if routes.is_empty() {
        Goal::Point(at)
    } else {
        Goal::Routes(routes)
    }
}

/// Every route (but `except`) in the network reached from the station at
/// seed patch `seed`.
fn routes_joined_to(network: &PrimaryNetwork, seed: IVec2, except: u32) -> Vec<u32> {
    let comps = components(network);
    let key = station_key(centre_of(seed));
    let Some(comp) = network
        .index()
        .station(key)
        .and_then(|_| network.index().roads_at(key).next())
        .map(|r| comps[&network.roads[r as usize].route])
    else {
        return Vec::new();
    };
    let mut out: Vec<u32> = comps
        .iter()
        .filter(|(route, c)| **c == comp && **route != except)
        .map(|(route, _)| *route)
        .collect();
    out.sort_unstable();
    out
}

/// The connected component (lowest route id in it) of every route: routes
/// join where their pieces share a station at a vertex.
pub fn components(network: &PrimaryNetwork) -> HashMap<u32, u32> {
    let mut parent: HashMap<u32, u32> = HashMap::new();
    fn find(parent: &mut HashMap<u32, u32>, x: u32) -> u32 {
        let p = *parent.get(&x).unwrap_or(&x);
        if p == x {
            return x;
        }
        let r = find(parent, p);
        parent.insert(x, r);
        r
    }
    let mut at_vertex: HashMap<u64, u32> = HashMap::new();
    let mut live: Vec<(u32, &PrimaryRoad)> = network.live().collect();
    live.sort_by_key(|(id, _)| *id);
    for (_, road) in &live {
        parent.entry(road.route).or_insert(road.route);
        for p in &road.points {
            let k = station_key(*p);
            match at_vertex.get(&k) {
                Some(&other) => {
                    let (a, b) = (find(&mut parent, other), find(&mut parent, road.route));
                    if a != b {
                        parent.insert(a.max(b), a.min(b));
                    }
                }
                None => {
                    at_vertex.insert(k, road.route);
                }
            }
        }
    }
    let routes: Vec<u32> = parent.keys().copied().collect();
    routes
        .into_iter()
        .map(|r| (r, find(&mut parent, r)))
        .collect()
}

/// Adds the routes the plan calls for now (see the module docs).
fn plan(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    network: &mut PrimaryNetwork,
    busy: bool,
    tick: u32,
) {
    let seeds = &layout.spawn_points;
    let planned = network.plan.seeds_planned as usize;
    if planned < seeds.len() {
        if planned == 0 {
            for (a, b) in spanning_tree(seeds) {
                let route = network.new_route();
                network.plan.queue.push_back(link_job(seeds, a, b, route));
            }
            for (from, at) in exits(grid, seeds, params.primary_exits) {
                let route = network.new_route();
                // On grid-styled land the edge is reached along a primary
                // grid line, which may lie half a line spacing away.
                let style = crate::sim::roads::style_at(grid, layout, params, grid.index(at));
                let span = if style.is_organic() {
                    12
                } else {
                    let s = style.grid_spacing.max(1) as f32;
                    let n = (params.primary_spacing / (s * METRES_PER_PATCH))
                        .round()
                        .max(1.0);
                    ((s * n) as i32 / 2 + 1).max(12)
                };
                let goal = Goal::Edge { at, span };
                let job = PrimaryJob::new(PrimarySource::Exit, route, seeds[from], goal);
                network.plan.queue.push_back(job);
            }
        } else {
            // A seed placed since: joined to the nearest seed before it.
            for n in planned..seeds.len() {
                let near = (0..n)
                    .min_by_key(|k| ((seeds[*k] - seeds[n]).length_squared(), *k))
                    .expect("an earlier seed");
                let route = network.new_route();
                network
                    .plan
                    .queue
                    .push_back(link_job(seeds, n, near, route));
            }
        }
        network.plan.seeds_planned = seeds.len() as u32;
        network.plan.links_checked = false;
        return;
    }
    if busy || !network.plan.queue.is_empty() {
        return;
    }
    if !network.plan.links_checked {
        network.plan.links_checked = true;
        let tree = spanning_tree(seeds);
        for (a, b) in neighbourhood_graph(seeds) {
            if tree.contains(&(a, b)) || tree.contains(&(b, a)) {
                continue;
            }
            let straight = (seeds[a] - seeds[b]).as_vec2().length() * METRES_PER_PATCH;
            let over = network_distance(network, centre_of(seeds[a]), centre_of(seeds[b]));
            if over.is_none_or(|d| d > LINK_DETOUR * straight) {
                let route = network.new_route();
                network.plan.queue.push_back(link_job(seeds, a, b, route));
            }
        }
        return;
    }
    if tick.is_multiple_of(GROWTH_CHECK_EVERY) {
        grow(grid, params, network);
    }
}

fn link_job(seeds: &[IVec2], a: usize, b: usize, route: u32) -> PrimaryJob {
    PrimaryJob {
        seed: Some(b as u32),
        ..PrimaryJob::new(PrimarySource::Link, route, seeds[a], Goal::Point(seeds[b]))
    }
}

/// An arterial for the built patch farthest from every primary, if it lies
/// beyond half the spacing.
fn grow(grid: &PatchGrid, params: &SimParams, network: &mut PrimaryNetwork) {
    // The layer counts tenths of a patch.
    let half = (params.primary_spacing / 2.0 / METRES_PER_PATCH * 10.0).round() as u32;
    let mut far: Option<(u16, u32, IVec2)> = None;
    // Developed land calls for arterials; parks, civic land and cemeteries
    // (public land no road crosses) do not.
    for plot in grid.plots.iter().filter(|p| p.land_use.is_developed()) {
        // A band (two patches wide) could not start beside public land.
        let hemmed = [IVec2::ZERO, IVec2::X, IVec2::Y, IVec2::ONE]
            .iter()
            .any(|d| {
                grid.try_index(plot.min + *d)
                    .is_some_and(|j| grid.land_use[j].is_public())
            });
        if hemmed {
            continue;
        }
        let i = grid.index(plot.min);
        let d = grid.primary_distance[i];
        if (d as u32) <= half {
            continue;
        }
        let key = (d, u32::MAX - i as u32);
        if far.is_none_or(|(fd, fi, _)| key > (fd, fi)) {
            far = Some((key.0, key.1, plot.min));
        }
    }
    let Some((_, _, at)) = far else {
        return;
    };
    let routes: Vec<u32> = {
        let mut r: Vec<u32> = network.live().map(|(_, r)| r.route).collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    if routes.is_empty() {
        return;
    }
    let route = network.new_route();
    let job = PrimaryJob::new(PrimarySource::Arterial, route, at, Goal::Routes(routes));
    network.plan.queue.push_back(job);
}

/// Lays the next piece of `job`. Returns whether the job is over (built,
/// or given up).
#[allow(clippy::too_many_arguments)]
fn build_piece(
    grid: &mut PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    stats: &mut CityStats,
    network: &mut PrimaryNetwork,
    terrain: &RouteTerrain,
    guides: &mut HashMap<u32, ((Goal, u32), Guide)>,
    job: &mut PrimaryJob,
    tick: u32,
) -> bool {
    let goal = current_goal(network, layout, job);
    let piece = {
        let costs = RouteCosts {
            grid,
            layout,
            params,
            network,
            terrain,
            route: job.route,
        };
        // A new goal gets a new guide, searched for the roads standing now.
        if job.guide_for.as_ref().is_none_or(|(g, _)| *g != goal) {
            job.guide_for = Some((goal.clone(), network.roads.len() as u32));
        }
        let key = job.guide_for.clone().expect("set above");
        if guides.get(&job.route).is_none_or(|(k, _)| *k != key) {
            let guide = Guide::new(&costs, &goal, key.1 as usize);
            guides.insert(job.route, (key, guide));
        }
        let guide = &guides[&job.route].1;
        search_piece(&costs, guide, &goal, job.head, job.start)
    };
    let most = 4 * (grid.width() + grid.height()) / params.primary_search_radius.max(1) + 4;
    let (path, end, done) = match piece {
        Piece::Blocked => {
            give_up(network, job, "found no way on");
            return true;
        }
        Piece::Reached(path, end) => (path, end, true),
        Piece::Partial(path) => (path, None, false),
    };
    let mut points: Vec<Vec2> = path.iter().map(|p| centre_of(*p)).collect();
    if let Some((_, foot)) = end {
        points.push(foot);
    }
    // A route that reaches its point ends exactly there, where the next
    // leg or the roads from a seed begin.
    if let (true, Goal::Point(t)) = (done, &goal)
        && path.last() != Some(t)
    {
        points.push(centre_of(*t));
    }
    let simple = simplify(&points, ROUTE_TOLERANCE);
    let road = |pts: Vec<Vec2>| PrimaryRoad::new(pts, job.route, job.source, true, tick);
    let (mut a, mut b) = (road(simple), road(points));
    a.steep_stations = steep_stations(&a, grid, layout, params);
    b.steep_stations = steep_stations(&b, grid, layout, params);
    // The simplified line, unless it is steeper or reaches over more water.
    let wet = |r: &PrimaryRoad| {
        super::band_patches(grid, &r.points)
            .iter()
            .filter(|(p, ..)| grid.water[grid.index(*p)])
            .count()
    };
    let chosen =
        if a.steep_stations <= b.steep_stations && a.points.len() >= 2 && wet(&a) <= wet(&b) {
            a
        } else {
            b
        };
    if chosen.points.len() >= 2 {
        if chosen.steep_stations > 0 {
            let text = format!(
                "primary route {} ({}) climbs steeper than {} % at {} stations near patch ({}, {}): no gentler way was found",
                job.route,
                chosen.source.name(),
                params.max_primary_grade,
                chosen.steep_stations,
                job.head.x,
                job.head.y
            );
            network.plan.report(text);
        }
        network.lay(grid, layout, stats, chosen, params);
    }
    job.head = *path.last().expect("a path");
    job.pieces += 1;
    if !done && job.pieces >= most {
        give_up(network, job, "ran past its length limit");
        return true;
    }
    done
}

fn give_up(network: &mut PrimaryNetwork, job: &PrimaryJob, why: &str) {
    network.plan.failed += 1;
    let text = format!(
        "primary route {} ({}) from patch ({}, {}) {why} at ({}, {}) and was given up",
        job.route,
        job.source.name(),
        job.start.x,
        job.start.y,
        job.head.x,
        job.head.y
    );
    network.plan.report(text);
}

/// Stations of `road` on land whose 30 m run (back along the road) is
/// steeper than `max_primary_grade`.
pub fn steep_stations(
    road: &PrimaryRoad,
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
) -> u32 {
    let profile = road.profile(grid, layout.water_level, params.max_primary_grade);
    let limit = params.max_primary_grade + 0.01;
    let mut n = 0;
    let mut j = 0;
    for k in 1..profile.len() {
        while j + 1 < k && profile[k].s - profile[j + 1].s >= 30.0 {
            j += 1;
        }
        let run = profile[k].s - profile[j].s;
        if run <= 0.0 || profile[k].wet {
            continue;
        }
        let grade = (profile[k].height - profile[j].height).abs() / run * 100.0;
        if grade > limit {
            n += 1;
        }
    }
    n
}

/// The minimum spanning tree of the seeds (Prim's, by straight distance),
/// as (from, to) pairs, shortest first.
pub fn spanning_tree(seeds: &[IVec2]) -> Vec<(usize, usize)> {
    let n = seeds.len();
    if n < 2 {
        return Vec::new();
    }
    let d = |a: usize, b: usize| (seeds[a] - seeds[b]).length_squared();
    let mut inside = vec![false; n];
    inside[0] = true;
    let mut out = Vec::new();
    for _ in 1..n {
        let best = (0..n)
            .filter(|a| inside[*a])
            .flat_map(|a| (0..n).filter(|b| !inside[*b]).map(move |b| (a, b)))
            .min_by_key(|&(a, b)| (d(a, b), a, b))
            .expect("a seed outside");
        inside[best.1] = true;
        out.push(best);
    }
    out.sort_by_key(|&(a, b)| (d(a, b), a, b));
    out
}

/// The relative-neighbourhood graph of the seeds: pairs with no third seed
/// nearer to both than they are to each other, as (lower, higher).
pub fn neighbourhood_graph(seeds: &[IVec2]) -> Vec<(usize, usize)> {
    let d = |a: usize, b: usize| (seeds[a] - seeds[b]).length_squared();
    let n = seeds.len();
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            let dab = d(a, b);
            if !(0..n).any(|c| c != a && c != b && d(a, c) < dab && d(b, c) < dab) {
                out.push((a, b));
            }
        }
    }
    out
}

/// Distance (metres) over the primaries between two points that are stations.
pub fn network_distance(network: &PrimaryNetwork, from: Vec2, to: Vec2) -> Option<f32> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let mut next: HashMap<u64, Vec<(u64, f32)>> = HashMap::new();
    for (_, road) in network.live() {
        let st = road.stations();
        for w in st.windows(2) {
            let (a, b) = (station_key(w[0]), station_key(w[1]));
            let len = (w[1] - w[0]).length();
            next.entry(a).or_default().push((b, len));
            next.entry(b).or_default().push((a, len));
        }
    }
    let (s, t) = (station_key(from), station_key(to));
    let mut best: HashMap<u64, f32> = HashMap::from([(s, 0.0)]);
    let mut heap = BinaryHeap::from([Reverse((0u32, s))]);
    while let Some(Reverse((c, k))) = heap.pop() {
        let c = f32::from_bits(c);
        if k == t {
            return Some(c);
        }
        if best.get(&k).is_some_and(|b| c > *b) {
            continue;
        }
        for &(n, len) in next.get(&k).into_iter().flatten() {
            let nc = c + len;
            if best.get(&n).is_none_or(|b| nc < *b) {
                best.insert(n, nc);
                heap.push(Reverse((nc.to_bits(), n)));
            }
        }
    }
    None
}

/// The exits: for each of `n` headings spread evenly (turned so that the
/// most reach land), the seed nearest the border point the heading hits
/// and a land patch on the border near it.
pub fn exits(grid: &PatchGrid, seeds: &[IVec2], n: u32) -> Vec<(usize, IVec2)> {
    if n == 0 || seeds.is_empty() {
        return Vec::new();
    }
    let centre = seeds.iter().map(|s| s.as_vec2()).sum::<Vec2>() / seeds.len() as f32;
    let at = centre.round().as_ivec2();
    let mut best: Option<(usize, Vec<(usize, IVec2)>)> = None;
    for turn in 0..16 {
        let base = turn as f32 / 16.0 * std::f32::consts::TAU / n as f32;
        let mut out = Vec::new();
        for k in 0..n {
            let a = base + k as f32 / n as f32 * std::f32::consts::TAU;
            let dir = Vec2::new(libm::cosf(a), libm::sinf(a));
            if let Some(edge) = border_along(grid, at, dir) {
                let from = (0..seeds.len())
                    .min_by_key(|s| ((seeds[*s] - edge).length_squared(), *s))
                    .expect("a seed");
                if !out.iter().any(|(_, e): &(usize, IVec2)| *e == edge) {
                    out.push((from, edge));
                }
            }
        }
        if best.as_ref().is_none_or(|(c, _)| out.len() > *c) {
            best = Some((out.len(), out));
        }
    }
    best.map(|b| b.1).unwrap_or_default()
}

/// The dry border patch nearest (along the border, within an eighth of it)
/// to where a ray from `from` along `dir` leaves the map.
pub fn border_along(grid: &PatchGrid, from: IVec2, dir: Vec2) -> Option<IVec2> {
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let o = from.as_vec2() + 0.5;
    let mut t = f32::INFINITY;
    if dir.x > 1e-6 {
        t = t.min((w as f32 - 0.5 - o.x) / dir.x);
    }
    if dir.x < -1e-6 {
        t = t.min((0.5 - o.x) / dir.x);
    }
    if dir.y > 1e-6 {
        t = t.min((h as f32 - 0.5 - o.y) / dir.y);
    }
    if dir.y < -1e-6 {
        t = t.min((0.5 - o.y) / dir.y);
    }
    if !t.is_finite() {
        return None;
    }
    let hit = grid.clamp((o + dir * t).floor().as_ivec2());
    // The border as one loop, to walk along it both ways.
    let perimeter = 2 * (w + h) - 4;
    let to_index = |p: IVec2| -> i32 {
        if p.y == 0 {
            p.x
        } else if p.x == w - 1 {
            w - 1 + p.y
        } else if p.y == h - 1 {
            w - 1 + h - 1 + (w - 1 - p.x)
        } else {
            2 * (w - 1) + h - 1 + (h - 1 - p.y)
        }
    };
    let from_index = |k: i32| -> IVec2 {
        let k = k.rem_euclid(perimeter);
        if k < w - 1 {
            IVec2::new(k, 0)
        } else if k < w - 1 + h - 1 {
            IVec2::new(w - 1, k - (w - 1))
        } else if k < 2 * (w - 1) + h - 1 {
            IVec2::new(w - 1 - (k - (w - 1) - (h - 1)), h - 1)
        } else {
            IVec2::new(0, h - 1 - (k - 2 * (w - 1) - (h - 1)))
        }
    };
    let start = to_index(hit);
    let dry = |p: IVec2| {
        let i = grid.index(p);
        !grid.water[i] && grid.zone[i] != crate::sim::grid::Zone::NoBuild
    };
    (0..=perimeter / 8).find_map(|k| {
        [start + k, start - k]
            .into_iter()
            .map(from_index)
            .find(|p| dry(*p))
    })
}

/// The way a builder would route a primary from patch `from` to patch `to`
/// on the world as it stands (for the overseer's preview): the pieces
/// searched one after another, up to the length limit a builder keeps.
/// Empty when no way is found.
pub fn preview_route(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    network: &PrimaryNetwork,
    terrain: &RouteTerrain,
    from: IVec2,
    to: IVec2,
) -> Vec<IVec2> {
    let costs = RouteCosts {
        grid,
        layout,
        params,
        network,
        terrain,
        route: u32::MAX,
    };
    let goal = Goal::Point(to);
    let guide = Guide::new(&costs, &goal, network.roads.len());
    let most = 4 * (grid.width() + grid.height()) / params.primary_search_radius.max(1) + 4;
    let mut path = vec![from];
    let mut head = from;
    for _ in 0..most {
        match search_piece(&costs, &guide, &goal, head, from) {
            Piece::Reached(p, _) => {
                path.extend_from_slice(&p[1..]);
                return path;
            }
            Piece::Partial(p) => {
                path.extend_from_slice(&p[1..]);
                head = *path.last().expect("a path");
            }
            Piece::Blocked => break,
        }
    }
    Vec::new()
}
