//! The route search of primary roads, in bounded pieces.
//!
//! A route from a start to a goal is never searched in one go: each tick a
//! builder searches one **piece**, a Dijkstra search over the patches of a
//! window `primary_search_radius` patches around its head, moving in eight
//! directions and across water on straight bridges at any of sixteen
//! headings. If the goal lies in the window the piece ends there; if not,
//! it heads for the window's edge where its cost so far plus a **guide**
//! (the cost to the goal over a coarse grid of 8x8-patch cells, searched
//! from the land alone, never from what is built, so that a world loaded
//! mid-route computes the guide it had) is lowest, and lays the first
//! 60 % of the way. So no tick does unbounded work, and the guide keeps
//! the pieces from walking into bays and dead ends.
//!
//! # Costs (per metre)
//!
//! * 1 on open land;
//! * grade: `primary_grade_weight` × (grade / limit)², and a route
//!   steeper than `max_primary_grade` over 30 m pays 40 × (grade / limit)
//!   extra, so it is taken only where nothing gentler exists (and is
//!   reported, [`super::PrimaryRoad::steep_stations`]);
//! * valley floors: `primary_valley_weight` × the height above the mean of
//!   the land within 200 m, per 10 m (up to 1);
//! * shores: a discount of `primary_shore_weight` for running
//!   `shore_setback` from the water, and a surcharge closer in;
//! * buildings up to `max_demolish_density`: 0.3 per density unit (denser
//!   ones block the way);
//! * crossing another primary: 3;
//! * on grid-styled land, 6 off the primary grid lines (every N-th grid
//!   line, N = `primary_spacing` / the grid spacing) and for diagonal moves;
//! * bridges: `primary_bridge_cost` per metre, at most `max_primary_bridge`.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use bevy::math::{IVec2, Vec2};

use crate::sim::grid::{LandUse, PatchGrid, RoadClass, UNSTAMPED, Zone};
use crate::sim::params::SimParams;
use crate::sim::roads::style_at;
use crate::sim::setup::CityLayout;
use crate::sim::units::METRES_PER_PATCH;

use super::{PrimaryNetwork, centre_of};

/// Side (patches) of a cell of the coarse guide grid.
pub const GUIDE_CELL: i32 = 8;

/// Share of a piece's path laid when the goal is not in its window.
pub const PIECE_SHARE: f32 = 0.6;

/// Extra cost per metre, on grid-styled land, off the primary grid lines
/// (and of a diagonal move there).
const OFF_GRID_COST: f32 = 6.0;

/// Extra cost per metre (times grade over the limit) of a move steeper than the limit.
const STEEP_COST: f32 = 40.0;

/// Where a route is going.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Goal {
    /// Within a patch of this one.
    Point(IVec2),
    /// Any patch on the map's border within `span` patches of `at` (a border patch).
    Edge {
        /// The border patch aimed at.
        at: IVec2,
        /// How far along the border from it still counts.
        span: i32,
    },
    /// Next to the band of any of these routes.
    Routes(Vec<u32>),
}

/// Half-size of the window (patches: 21 x 21, about 200 m) whose mean
/// elevation a valley floor lies below.
pub const VALLEY_RADIUS: usize = 10;

/// Static terrain the route costs read: the mean elevation of the land
/// within 200 m of each patch (a 21x21 window), for valley floors, and the
/// per-patch cost factor of the land itself ([`RouteCosts::terrain_factor`]),
/// computed once for the parameters it was made with.
#[derive(Clone, Debug, Default)]
pub struct RouteTerrain {
    /// Per patch, metres.
    pub local_mean: Vec<f32>,
    /// Per patch: the land's cost factor.
    pub factor: Vec<f32>,
    /// The parameters the factors were computed for.
    pub made_for: TerrainKey,
}

/// The parameters the land's cost factors depend on: valley and shore
/// weights, the shore setback, the primary spacing and the road style.
pub type TerrainKey = (f32, f32, f32, f32, crate::sim::params::RoadStyle);

impl RouteTerrain {
    /// The parameters the land's cost factors depend on.
    pub fn key(params: &SimParams) -> TerrainKey {
        (
            params.primary_valley_weight,
            params.primary_shore_weight,
            params.shore_setback,
            params.primary_spacing,
            params.road_style,
        )
    }

    /// Computes the layers (linear in the map: a summed-area table for the means).
    pub fn new(grid: &PatchGrid, layout: &CityLayout, params: &SimParams) -> Self {
        let local_mean = crate::sim::terrain::local_mean_elevation(grid, VALLEY_RADIUS);
        let mut out = Self {
            local_mean,
            factor: Vec::new(),
            made_for: Self::key(params),
        };
        let factor = (0..grid.len())
            .map(|i| land_factor(grid, layout, params, &out.local_mean, grid.position(i)))
            .collect();
        out.factor = factor;
        out
    }
}

/// The cost factor (per metre) of the land at `p` alone: ground, water,
/// road style (see the module docs).
fn land_factor(
    g: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    local_mean: &[f32],
    p: IVec2,
) -> f32 {
    let i = g.index(p);
    let mut f = 1.0;
    let high = ((g.elevation[i] - local_mean[i]) / METRES_PER_PATCH).clamp(0.0, 1.0);
    f += params.primary_valley_weight * high;
    let setback = params.shore_setback / METRES_PER_PATCH;
    let wd = g.water_distance[i];
    if wd != UNSTAMPED && setback > 0.0 {
        let wd = wd as f32;
        if wd < setback {
            f += 0.5 * (setback - wd) / setback;
        }
        let z = (wd - setback) / 1.5;
        f -= params.primary_shore_weight * libm::expf(-z * z);
    }
    if let Some(l) = primary_line_spacing(g, layout, params, p) {
        let rel = p - layout.grid_origin;
        if rel.x.rem_euclid(l) != 0 && rel.y.rem_euclid(l) != 0 {
            f += OFF_GRID_COST;
        }
    }
    f.max(0.05)
}

/// The primary grid line spacing (patches) at `p`, on grid-styled land.
fn primary_line_spacing(
    g: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    p: IVec2,
) -> Option<i32> {
    let style = style_at(g, layout, params, g.index(p));
    if style.is_organic() {
        return None;
    }
    let s = style.grid_spacing.max(1) as f32;
    let n = (params.primary_spacing / (s * METRES_PER_PATCH))
        .round()
        .max(1.0);
    Some((s * n) as i32)
}

/// Everything a route search reads.
pub struct RouteCosts<'a> {
    /// The grid.
    pub grid: &'a PatchGrid,
    /// City constants.
    pub layout: &'a CityLayout,
    /// Parameters.
    pub params: &'a SimParams,
    /// The primaries laid so far.
    pub network: &'a PrimaryNetwork,
    /// Local mean elevations.
    pub terrain: &'a RouteTerrain,
    /// The route being built (its own band is open ground to it).
    pub route: u32,
}

impl RouteCosts<'_> {
    fn passable(&self, p: IVec2) -> bool {
        let g = self.grid;
        let limit = self.params.max_demolish_density;
        // With bridges, the band may overhang a shore; without, never water.
        let overhang = self.params.max_primary_bridge > 0.0;
        // The band covers the patch and its neighbours up and to the right.
        [IVec2::ZERO, IVec2::X, IVec2::Y, IVec2::ONE]
            .into_iter()
            .all(|d| match g.try_index(p + d) {
                None => d != IVec2::ZERO,
                Some(i) => {
                    ((d != IVec2::ZERO && overhang) || !g.water[i])
                        && g.zone[i] != Zone::NoBuild
                        && g.demolishable(i, limit)
                }
            })
    }

    /// Cost factor (per metre) of being on patch `p`.
    fn factor(&self, p: IVec2) -> f32 {
        let g = self.grid;
        let i = g.index(p);
        let mut f = self.terrain_factor(p);
        if g.land_use[i] != LandUse::Empty {
            f += 0.3 * g.density[i] as f32;
        }
        if g.road[i] == RoadClass::Primary && !self.own(i) {
            f += 3.0;
        }
        f.max(0.05)
    }

    /// The part of [`RouteCosts::factor`] that depends on the land alone
    /// (ground, water, road style), never on what is built: the guide
    /// reads only this, so a guide computed again after loading a world is
    /// the guide the running world had.
    fn terrain_factor(&self, p: IVec2) -> f32 {
        self.terrain.factor[self.grid.index(p)]
    }

    fn own(&self, i: usize) -> bool {
        self.network
            .index()
            .roads_covering(i)
            .any(|r| self.network.roads[r as usize].route == self.route)
    }

    /// The primary grid line spacing (patches) at `p`, on grid-styled land.
    fn grid_line(&self, p: IVec2) -> Option<i32> {
        primary_line_spacing(self.grid, self.layout, self.params, p)
    }

    fn height(&self, p: IVec2) -> f32 {
        self.grid
            .surface(self.grid.index(p), self.layout.water_level)
    }

    fn water(&self, p: IVec2) -> bool {
        self.grid.try_index(p).is_some_and(|i| self.grid.water[i])
    }

    /// Land patch across the water from `a` along `dir`, with its length in
    /// metres, when the crossing is a straight bridge within the limit.
    fn bridge(&self, a: IVec2, dir: IVec2) -> Option<(IVec2, f32)> {
        if !self.water(a + dir.signum()) && !self.water(a + dir) {
            return None;
        }
        let step = dir.as_vec2().length() * METRES_PER_PATCH;
        let most = (self.params.max_primary_bridge / step).floor() as i32 + 1;
        for k in 1..=most {
            let b = a + dir * k;
            if !self.grid.contains(b) {
                return None;
            }
            // Every patch the straight line crosses is water until land.
            if !self.water(b) {
                let len = (b - a).as_vec2().length() * METRES_PER_PATCH;
                let wet = crossed(a, b)
                    .iter()
                    .all(|q| *q == a || *q == b || self.water(*q));
                return (wet && len <= self.params.max_primary_bridge + step && self.passable(b))
                    .then_some((b, len));
            }
        }
        None
    }
}

/// The patches a straight line between patch centres passes through
/// (sampled every quarter patch).
fn crossed(a: IVec2, b: IVec2) -> Vec<IVec2> {
    let (ca, cb) = (a.as_vec2() + 0.5, b.as_vec2() + 0.5);
    let n = ((cb - ca).length() * 4.0).ceil().max(1.0) as usize;
    let mut out: Vec<IVec2> = (0..=n)
        .map(|k| ca.lerp(cb, k as f32 / n as f32).floor().as_ivec2())
        .collect();
    out.dedup();
    out
}

/// The guide: cost to the goal from every coarse cell, searched once per route.
#[derive(Clone, Debug)]
pub struct Guide {
    cols: i32,
    rows: i32,
    cost: Vec<f32>,
}

impl Guide {
    /// Searches the coarse grid from the goal's cells (for a goal of
    /// routes, from the stations of their first `roads` pieces).
    pub fn new(costs: &RouteCosts, goal: &Goal, roads: usize) -> Self {
        let g = costs.grid;
        let cols = (g.width() as i32 + GUIDE_CELL - 1) / GUIDE_CELL;
        let rows = (g.height() as i32 + GUIDE_CELL - 1) / GUIDE_CELL;
        let n = (cols * rows) as usize;
        // Per cell: mean factor of its land samples and its water share.
        let mut factor = vec![f32::INFINITY; n];
        for cy in 0..rows {
            for cx in 0..cols {
                let (mut land, mut wet, mut sum) = (0, 0, 0.0);
                for sy in (0..GUIDE_CELL).step_by(2) {
                    for sx in (0..GUIDE_CELL).step_by(2) {
                        let p = IVec2::new(cx * GUIDE_CELL + sx, cy * GUIDE_CELL + sy);
                        let Some(i) = g.try_index(p) else { continue };
                        if g.water[i] {
                            wet += 1;
                        } else if g.zone[i] != Zone::NoBuild {
                            land += 1;
                            sum += costs.terrain_factor(p);
                        }
                    }
                }
                if land > 0 {
                    let share = wet as f32 / (land + wet) as f32;
                    factor[(cy * cols + cx) as usize] =
                        sum / land as f32 + share * costs.params.primary_bridge_cost;
                } else if wet > 0 && costs.params.max_primary_bridge >= GUIDE_CELL as f32 * 10.0 {
                    factor[(cy * cols + cx) as usize] = costs.params.primary_bridge_cost;
                }
            }
        }
        let mut cost = vec![f32::INFINITY; n];
        let mut heap: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
        let cell_of = |p: IVec2| (p.y / GUIDE_CELL * cols + p.x / GUIDE_CELL) as usize;
        let mut targets: Vec<usize> = Vec::new();
        match goal {
            Goal::Point(t) => targets.push(cell_of(g.clamp(*t))),
            Goal::Edge { at, span } => {
                for k in -span..=*span {
                    for d in [IVec2::X, IVec2::Y] {
                        let q = *at + d * k;
                        if g.contains(q) {
                            targets.push(cell_of(q));
                        }
                    }
                }
            }
            Goal::Routes(routes) => {
                for (_, road) in costs
                    .network
                    .live()
                    .filter(|(id, r)| (*id as usize) < roads && routes.contains(&r.route))
                {
                    for s in road.stations() {
                        let p = g.clamp(super::patch_of(s));
                        targets.push(cell_of(p));
                    }
                }
            }
        }
        targets.sort_unstable();
        targets.dedup();
        for t in targets {
            cost[t] = 0.0;
            heap.push(Reverse((0, t as u32)));
        }
        let side = GUIDE_CELL as f32;
        while let Some(Reverse((c, i))) = heap.pop() {
            let c = f32::from_bits(c);
            if c > cost[i as usize] {
                continue;
            }
            let (x, y) = (i as i32 % cols, i as i32 / cols);
            for d in crate::sim::grid::NEIGHBOURS_8 {
                let (nx, ny) = (x + d.x, y + d.y);
                if nx < 0 || ny < 0 || nx >= cols || ny >= rows {
                    continue;
                }
                let j = (ny * cols + nx) as usize;
                let f = (factor[i as usize].min(1e6) + factor[j]) * 0.5;
                if !f.is_finite() {
                    continue;
                }
                let nc = c + side * d.as_vec2().length() * f;
                if nc < cost[j] {
                    cost[j] = nc;
                    heap.push(Reverse((nc.to_bits(), j as u32)));
                }
            }
        }
        Self { cols, rows, cost }
    }

    /// The cell `k` cells on from `p`'s along the guide's steepest descent,
    /// and whether it is a goal cell (or the descent ends before).
    pub fn ahead(&self, p: IVec2, k: i32) -> (IVec2, bool) {
        let mut cur = IVec2::new(p.x / GUIDE_CELL, p.y / GUIDE_CELL);
        let cost = |c: IVec2| self.cost[(c.y * self.cols + c.x) as usize];
        for _ in 0..k {
            if cost(cur) == 0.0 {
                return (cur, true);
            }
            let next = crate::sim::grid::NEIGHBOURS_8
                .iter()
                .map(|d| cur + *d)
                .filter(|c| c.x >= 0 && c.y >= 0 && c.x < self.cols && c.y < self.rows)
                .filter(|c| cost(*c) < cost(cur))
                .min_by(|a, b| {
                    cost(*a)
                        .total_cmp(&cost(*b))
                        .then((a.y, a.x).cmp(&(b.y, b.x)))
                });
            match next {
                Some(c) => cur = c,
                None => return (cur, true),
            }
        }
        (cur, cost(cur) == 0.0)
    }

    /// Estimated cost (patch lengths) from patch `p` to the goal.
    pub fn at(&self, p: IVec2) -> f32 {
        let (cx, cy) = (p.x / GUIDE_CELL, p.y / GUIDE_CELL);
        if cx < 0 || cy < 0 || cx >= self.cols || cy >= self.rows {
            return f32::INFINITY;
        }
        let centre = IVec2::new(cx, cy) * GUIDE_CELL + GUIDE_CELL / 2;
        self.cost[(cy * self.cols + cx) as usize] + (p - centre).as_vec2().length() * 0.5
    }
}

/// What one piece of search found.
#[derive(Clone, Debug, PartialEq)]
pub enum Piece {
    /// The goal is reached: the path (patches), and where it ends on
    /// another road (road id, point in metres), if it does.
    Reached(Vec<IVec2>, Option<(u32, Vec2)>),
    /// Part of the way: the path to lay now.
    Partial(Vec<IVec2>),
    /// Nowhere to go from here.
    Blocked,
}

/// Searches one piece from `head` toward `goal`; `start_zone` is where the
/// route began (other primaries within 3 patches of it do not end it).
///
/// The piece heads for the guide cell `primary_search_radius` patches on
/// along the guide's descent (a waypoint), searched in the box around the
/// head and that cell; where the goal is nearer, for the goal itself in the
/// window around the head. If neither can be reached, it heads for the
/// window's edge (see the module docs).
pub fn search_piece(
    costs: &RouteCosts,
    guide: &Guide,
    goal: &Goal,
    head: IVec2,
    start_zone: IVec2,
) -> Piece {
    let g = costs.grid;
    let r = costs.params.primary_search_radius as i32;
    let (cell, last) = guide.ahead(head, (r / GUIDE_CELL).max(1));
    if !last {
        let c0 = cell * GUIDE_CELL;
        let c1 = c0 + IVec2::splat(GUIDE_CELL - 1);
        let margin = IVec2::splat(12);
        let lo = g.clamp(head.min(c0) - margin);
        let hi = g.clamp(head.max(c1) + margin);
        let in_cell = |p: IVec2| p.x >= c0.x && p.y >= c0.y && p.x <= c1.x && p.y <= c1.y;
        if let Some(path) = search_box(costs, head, lo, hi, &in_cell) {
            return Piece::Partial(path);
        }
    }
    let lo = g.clamp(head - IVec2::splat(r));
    let hi = g.clamp(head + IVec2::splat(r));
    let at_goal = |p: IVec2| is_goal(costs, goal, p, start_zone);
    if let Some(path) = search_box(costs, head, lo, hi, &at_goal) {
        let end = match goal {
            Goal::Routes(routes) => end_on(costs, routes, *path.last().expect("a path")),
            _ => None,
        };
        return Piece::Reached(path, end);
    }
    let (cost, parent, bw) = dijkstra(costs, head, lo, hi, &|_| false);
    let pos = |k: usize| IVec2::new((k % bw) as i32 + lo.x, (k / bw) as i32 + lo.y);
    // The window's edge (inside the map), by cost so far plus the guide.
    let frame = |p: IVec2| {
        let edge = |v: i32, l: i32, h: i32, max: i32| (v == l && l > 0) || (v == h && h < max);
        edge(p.x, lo.x, hi.x, g.width() as i32 - 1) || edge(p.y, lo.y, hi.y, g.height() as i32 - 1)
    };
    let best = (0..cost.len())
        .filter(|k| cost[*k].is_finite() && frame(pos(*k)))
        .map(|k| (cost[k] + guide.at(pos(k)), k))
        .filter(|(f, _)| f.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    match best {
        Some((_, k)) => {
            let path = path_to(&parent, k, &pos);
            let keep = ((path.len() as f32 * PIECE_SHARE).ceil() as usize).clamp(2, path.len());
            Piece::Partial(path[..keep].to_vec())
        }
        None => Piece::Blocked,
    }
}

fn path_to(parent: &[u32], mut k: usize, pos: &impl Fn(usize) -> IVec2) -> Vec<IVec2> {
    let mut path = vec![pos(k)];
    while parent[k] != u32::MAX {
        k = parent[k] as usize;
        path.push(pos(k));
    }
    path.reverse();
    path
}

/// The cheapest path from `head` to a patch that `done` accepts, searched
/// within the box `lo`..=`hi`.
fn search_box(
    costs: &RouteCosts,
    head: IVec2,
    lo: IVec2,
    hi: IVec2,
    done: &dyn Fn(IVec2) -> bool,
) -> Option<Vec<IVec2>> {
    let bw = (hi.x - lo.x + 1) as usize;
    let pos = |k: usize| IVec2::new((k % bw) as i32 + lo.x, (k / bw) as i32 + lo.y);
    let (cost, parent, _) = dijkstra(costs, head, lo, hi, done);
    (0..cost.len())
        .filter(|k| cost[*k].is_finite() && pos(*k) != head && done(pos(*k)))
        .min_by(|a, b| cost[*a].total_cmp(&cost[*b]).then(a.cmp(b)))
        .map(|k| path_to(&parent, k, &pos))
}

/// Dijkstra over the box from `head`, not expanding past patches `stop`
/// accepts: (cost, parent, box width) per box patch.
fn dijkstra(
    costs: &RouteCosts,
    head: IVec2,
    lo: IVec2,
    hi: IVec2,
    stop: &dyn Fn(IVec2) -> bool,
) -> (Vec<f32>, Vec<u32>, usize) {
    let bw = (hi.x - lo.x + 1) as usize;
    let bh = (hi.y - lo.y + 1) as usize;
    let at = |p: IVec2| (p.y - lo.y) as usize * bw + (p.x - lo.x) as usize;
    let inside = |p: IVec2| p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y;
    let pos = |k: usize| IVec2::new((k % bw) as i32 + lo.x, (k / bw) as i32 + lo.y);
    let n = bw * bh;
    let mut cost = vec![f32::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut heap: BinaryHeap<Reverse<(u32, u32)>> = BinaryHeap::new();
    cost[at(head)] = 0.0;
    heap.push(Reverse((0, at(head) as u32)));
    let limit = costs.params.max_primary_grade;
    let m = METRES_PER_PATCH;
    while let Some(Reverse((c, k))) = heap.pop() {
        let c = f32::from_bits(c);
        let k = k as usize;
        if c > cost[k] {
            continue;
        }
        let p = pos(k);
        if p != head && stop(p) {
            continue;
        }
        let fp = costs.factor(p);
        let grid_here = costs.grid_line(p).is_some();
        let mut relax =
            |q: IVec2, len_m: f32, extra: f32, heap: &mut BinaryHeap<Reverse<(u32, u32)>>| {
                let j = at(q);
                // The grade over the 30 m back along the path.
                let (mut back, mut run, mut hops) = (k, len_m, 0);
                while run < 30.0 && hops < 3 && parent[back] != u32::MAX {
                    let prev = parent[back] as usize;
                    run += (pos(back) - pos(prev)).as_vec2().length() * m;
                    back = prev;
                    hops += 1;
                }
                let rise = (costs.height(q) - costs.height(pos(back))).abs();
                let grade = rise / run * 100.0;
                let over = (grade / limit.max(0.1)).max(0.0);
                let mut f = (fp + costs.factor(q)) * 0.5
                    + costs.params.primary_grade_weight * over.min(1.0) * over.min(1.0);
                if grade > limit {
                    f += STEEP_COST * over;
                }
                let nc = c + len_m / m * f + extra;
                if nc < cost[j] {
                    cost[j] = nc;
                    parent[j] = k as u32;
                    heap.push(Reverse((nc.to_bits(), j as u32)));
                }
            };
        for d in crate::sim::grid::NEIGHBOURS_8 {
            let q = p + d;
            if !inside(q) || !costs.passable(q) {
                continue;
            }
            let diagonal = d.x != 0 && d.y != 0;
            if diagonal
                && !(costs.passable(p + IVec2::new(d.x, 0))
                    && costs.passable(p + IVec2::new(0, d.y)))
            {
                continue;
            }
            let extra = if diagonal && (grid_here || costs.grid_line(q).is_some()) {
                OFF_GRID_COST * std::f32::consts::SQRT_2
            } else {
                0.0
            };
            relax(q, d.as_vec2().length() * m, extra, &mut heap);
        }
        for dir in crate::sim::grid::BRIDGE_HEADINGS {
            if let Some((b, len)) = costs.bridge(p, dir)
                && inside(b)
            {
                let extra = len / m * (costs.params.primary_bridge_cost - 1.0);
                relax(b, len, extra, &mut heap);
            }
        }
    }
    (cost, parent, bw)
}

fn is_goal(costs: &RouteCosts, goal: &Goal, p: IVec2, start_zone: IVec2) -> bool {
    let g = costs.grid;
    match goal {
        Goal::Point(t) => (p - *t).abs().max_element() <= 1,
        Goal::Edge { at, span } => {
            let border =
                p.x == 0 || p.y == 0 || p.x == g.width() as i32 - 1 || p.y == g.height() as i32 - 1;
            border && (p - *at).abs().max_element() <= *span
        }
        Goal::Routes(routes) => {
            if (p - start_zone).abs().max_element() <= 3 || g.road[g.index(p)] == RoadClass::Primary
            {
                return false;
            }
            crate::sim::grid::ORTHOGONAL.iter().any(|d| {
                g.try_index(p + *d).is_some_and(|j| {
                    g.road[j] == RoadClass::Primary
                        && costs
                            .network
                            .index()
                            .roads_covering(j)
                            .any(|r| routes.contains(&costs.network.roads[r as usize].route))
                })
            })
        }
    }
}

/// Where a route ending next to patch `p` meets the nearest of `routes`:
/// the foot of the perpendicular from `p`'s centre on that road.
fn end_on(costs: &RouteCosts, routes: &[u32], p: IVec2) -> Option<(u32, Vec2)> {
    let c = centre_of(p);
    costs
        .network
        .live()
        .filter(|(_, r)| routes.contains(&r.route))
        .flat_map(|(id, r)| {
            r.points.windows(2).map(move |w| {
                let ab = w[1] - w[0];
                let t = if ab.length_squared() == 0.0 {
                    0.0
                } else {
                    ((c - w[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                };
                let foot = w[0] + ab * t;
                ((foot - c).length(), id, foot)
            })
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, id, foot)| (id, foot))
}
