//! Bounded local searches used by the road agents: a best-first search that
//! follows the road-distance stamps (extenders, new connector segments) and a
//! breadth-first search over the road network (connectors).
//!
//! Both work in a square window around the agent with reusable scratch
//! buffers, so their cost depends on the window, never on the map size.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use bevy::math::IVec2;

use crate::sim::grid::{ORTHOGONAL, PatchGrid, UNSTAMPED};
use crate::sim::stats::Rejection;
use crate::sim::units::{GRADE_RUN, grade_percent, keeps_grade, max_step_rise};

/// Reusable buffers for searches in a window around a centre patch.
#[derive(Default)]
pub struct SearchScratch {
    side: i32,
    origin: IVec2,
    generation: u32,
    seen: Vec<u32>,
    cost: Vec<u32>,
    steps: Vec<u32>,
    parent: Vec<u32>,
    heap: BinaryHeap<Reverse<(u32, u32, u32)>>,
    queue: VecDeque<(u32, u32)>,
}

const NO_PARENT: u32 = u32::MAX;

impl SearchScratch {
    /// Prepares the window of half-size `radius` around `centre` for a new search.
    fn reset(&mut self, centre: IVec2, radius: i32) {
        self.side = 2 * radius + 1;
        self.origin = centre - IVec2::splat(radius);
        let n = (self.side * self.side) as usize;
        if self.seen.len() < n {
            self.seen.resize(n, 0);
            self.cost.resize(n, 0);
            self.steps.resize(n, 0);
            self.parent.resize(n, NO_PARENT);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.seen.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        self.heap.clear();
        self.queue.clear();
    }

    fn local(&self, p: IVec2) -> Option<u32> {
        let l = p - self.origin;
        (l.x >= 0 && l.y >= 0 && l.x < self.side && l.y < self.side)
            .then(|| (l.y * self.side + l.x) as u32)
    }

    fn global(&self, local: u32) -> IVec2 {
        self.origin + IVec2::new(local as i32 % self.side, local as i32 / self.side)
    }

    fn visit(&mut self, l: u32, cost: u32, parent: u32) {
        self.seen[l as usize] = self.generation;
        self.cost[l as usize] = cost;
        self.steps[l as usize] = if parent == NO_PARENT {
            1
        } else {
            self.steps[parent as usize] + 1
        };
        self.parent[l as usize] = parent;
    }

    fn is_seen(&self, l: u32) -> bool {
        self.seen[l as usize] == self.generation
    }

    fn trace(&self, mut l: u32) -> Vec<IVec2> {
        let mut path = vec![self.global(l)];
        while self.parent[l as usize] != NO_PARENT {
            l = self.parent[l as usize];
            path.push(self.global(l));
        }
        path.reverse();
        path
    }
}

/// Where a road search should end.
#[derive(Clone, Copy)]
pub enum RoadGoal<'a> {
    /// Next to a road patch that `accept` takes (extenders), guided by the road-distance stamps.
    AnyRoad {
        /// Which road patches the new segment may join.
        accept: &'a dyn Fn(IVec2) -> bool,
    },
    /// Next to a road patch that `accept` takes (connectors), guided by the
    /// Manhattan distance to `target`.
    Toward {
        /// The road patch the search heads for.
        target: IVec2,
        /// Which road patches the new segment may join.
        accept: &'a dyn Fn(IVec2) -> bool,
    },
}

/// What a road search may pass through and what it costs.
pub struct RoadSearch<'a, F: Fn(IVec2) -> Option<u32>> {
    /// The grid searched.
    pub grid: &'a PatchGrid,
    /// The sea's surface, metres: bridges run at the water's surface (this,
    /// or a lake's own), not on the bed.
    pub surface_floor: f32,
    /// Longest bridge, in patches; steps over water must run straight across it.
    pub max_bridge: u32,
    /// Extra cost (in patch steps) of laying a road at a patch, `None` where it may not go.
    pub pave_cost: F,
    /// Steepest grade allowed, percent, measured over
    /// [`GRADE_RUN`](crate::sim::units::GRADE_RUN) steps (see
    /// [`keeps_grade`](crate::sim::units::keeps_grade)).
    pub max_grade: f32,
    /// Extra cost per metre of elevation change.
    pub slope_cost: f32,
    /// Longest path, in patches.
    pub max_len: u32,
}

/// Cost units per patch step (costs are integers so the search order is exact).
const STEP: u32 = 16;

impl<F: Fn(IVec2) -> Option<u32>> RoadSearch<'_, F> {
    /// The surface a road runs on at `p`: the land, or the water's surface
    /// where it bridges.
    fn surface(&self, p: IVec2) -> f32 {
        self.grid.surface(self.grid.index(p), self.surface_floor)
    }

    /// Whether stepping from the path ending at local patch `l` onto `q`
    /// keeps the grade: `q` against the patch [`GRADE_RUN`] steps back
    /// along the path (after `before`, the road the path leaves from), or
    /// the earliest there is, and no single step rising more than the run's
    /// allowance.
    fn grade_allows(
        &self,
        scratch: &SearchScratch,
        l: u32,
        q: IVec2,
        before: Option<IVec2>,
    ) -> bool {
        let zq = self.surface(q);
        let mut at = scratch.global(l);
        if (zq - self.surface(at)).abs() > max_step_rise(self.max_grade) {
            return false;
        }
        let mut back = 1;
        let mut cursor = l;
        while back < GRADE_RUN {
            let parent = scratch.parent[cursor as usize];
            if parent != NO_PARENT {
                cursor = parent;
                at = scratch.global(parent);
            } else if let Some(b) = before.filter(|_| back == scratch.steps[l as usize] as usize) {
                at = b;
            } else {
                break;
            }
            back += 1;
        }
        grade_percent(zq - self.surface(at), back) <= self.max_grade
    }

    /// Best-first search from `starts` to a patch next to the goal; `before`
    /// is the road patch the starts leave from, if any (a connector's own),
    /// which the grade is measured against for the first steps.
    ///
    /// Returns the new road patches in order from the start, and the existing
    /// road patch the last one joins. Every returned patch is passable and
    /// the whole run, from `before` to the join, keeps the grade. When there
    /// is none, the reason is [`Rejection::TooLong`] if the search was cut
    /// off at `max_len` patches (a longer path might exist), else
    /// [`Rejection::NoPath`].
    pub fn find(
        &self,
        scratch: &mut SearchScratch,
        starts: &[IVec2],
        before: Option<IVec2>,
        goal: RoadGoal,
    ) -> Result<(Vec<IVec2>, IVec2), Rejection> {
        let centre = *starts.first().ok_or(Rejection::NoPath)?;
        let mut cut_off = false;
        scratch.reset(centre, self.max_len as i32 + 1);
        let mut order = 0u32;
        for &s in starts {
            if let Some(l) = scratch.local(s)
                && (self.pave_cost)(s).is_some()
                && !scratch.is_seen(l)
            {
                scratch.visit(l, 0, NO_PARENT);
                scratch
                    .heap
                    .push(Reverse((self.heuristic(s, goal), order, l)));
                order += 1;
            }
        }
        while let Some(Reverse((_, _, l))) = scratch.heap.pop() {
            let p = scratch.global(l);
            if let Some(join) = self.joins(scratch, l, before, goal) {
                let path = scratch.trace(l);
                // A patch reached again more cheaply changes the chain behind
                // its later steps, so the grade is checked once more on the
                // path as laid.
                let heights: Vec<f32> = before
                    .iter()
                    .chain(&path)
                    .chain(std::iter::once(&join))
                    .map(|q| self.surface(*q))
                    .collect();
                if keeps_grade(&heights, self.max_grade) {
                    return Ok((path, join));
                }
                // Otherwise the search goes on from here, as from any patch.
            }
            let g = scratch.cost[l as usize];
            if scratch.steps[l as usize] >= self.max_len {
                cut_off = true;
                continue;
            }
            let here = self.grid.index(p);
            for d in ORTHOGONAL {
                let q = p + d;
                let (Some(lq), Some(iq)) = (scratch.local(q), self.grid.try_index(q)) else {
                    continue;
                };
                let Some(extra) = (self.pave_cost)(q) else {
                    continue;
                };
                // Bridges cross water straight; a road never runs along a river.
                if self.grid.water[iq] && !self.grid.crossing_along(q, d.abs(), self.max_bridge) {
                    continue;
                }
                if !self.grade_allows(scratch, l, q, before) {
                    continue;
                }
                let surface = |i: usize| self.grid.surface(i, self.surface_floor);
                let dz = (surface(iq) - surface(here)).abs();
                let cost = g + STEP * (1 + extra) + (dz * self.slope_cost * STEP as f32) as u32;
                if scratch.is_seen(lq) && scratch.cost[lq as usize] <= cost {
                    continue;
                }
                scratch.visit(lq, cost, l);
                scratch
                    .heap
                    .push(Reverse((cost + self.heuristic(q, goal), order, lq)));
                order += 1;
            }
        }
        Err(if cut_off {
            Rejection::TooLong
        } else {
            Rejection::NoPath
        })
    }

    fn heuristic(&self, p: IVec2, goal: RoadGoal) -> u32 {
        match goal {
            RoadGoal::AnyRoad { .. } => {
                // Streets stamp the road distance, primaries their own layer
                // (tenths of a patch): the nearer of the two.
                let i = self.grid.index(p);
                let d = self.grid.road_distance[i];
                let street = if d == UNSTAMPED {
                    STEP * 4 * self.max_len
                } else {
                    STEP * (d as u32).saturating_sub(1)
                };
                let q = self.grid.primary_distance[i];
                let primary = if q == UNSTAMPED {
                    u32::MAX
                } else {
                    STEP * (q as u32 / 10).saturating_sub(1)
                };
                street.min(primary)
            }
            RoadGoal::Toward { target, .. } => {
                let m = (target - p).abs();
                STEP * (m.x + m.y).saturating_sub(1) as u32
            }
        }
    }

    /// The road patch next to the path's end `l` that the goal accepts, if
    /// any (fixed neighbour order). The step onto it keeps the grade too.
    fn joins(
        &self,
        scratch: &SearchScratch,
        l: u32,
        before: Option<IVec2>,
        goal: RoadGoal,
    ) -> Option<IVec2> {
        let accept = match goal {
            RoadGoal::AnyRoad { accept } | RoadGoal::Toward { accept, .. } => accept,
        };
        let p = scratch.global(l);
        ORTHOGONAL.iter().map(|d| p + *d).find(|q| {
            self.grid.is_road_at(*q) && self.grade_allows(scratch, l, *q, before) && accept(*q)
        })
    }
}

impl SearchScratch {
    /// After [`network_distances`]: the network distance to `p`, if it was reached.
    pub fn reached(&self, p: IVec2) -> Option<u32> {
        let l = self.local(p)?;
        self.is_seen(l).then(|| self.cost[l as usize])
    }
}

/// Breadth-first search over the road network from `from`, staying within
/// `radius` of it and going at most `max_len` steps; read the results with
/// [`SearchScratch::reached`].
pub fn network_distances(
    grid: &PatchGrid,
    scratch: &mut SearchScratch,
    from: IVec2,
    radius: i32,
    max_len: u32,
) {
    road_distance_within(grid, scratch, from, None, radius, max_len);
}

/// Length of the shortest road path from `from` to `to` that stays within
/// `radius` of `from` and is at most `max_len` long; `None` if there is none
/// (with `to = None`, the whole window is searched and `None` returned).
pub fn road_distance_within(
    grid: &PatchGrid,
    scratch: &mut SearchScratch,
    from: IVec2,
    to: Option<IVec2>,
    radius: i32,
    max_len: u32,
) -> Option<u32> {
    scratch.reset(from, radius);
    let start = scratch.local(from)?;
    scratch.visit(start, 0, NO_PARENT);
    scratch.queue.push_back((start, 0));
    while let Some((l, d)) = scratch.queue.pop_front() {
        let p = scratch.global(l);
        if Some(p) == to {
            return Some(d);
        }
        if d >= max_len {
            continue;
        }
        for dir in ORTHOGONAL {
            let q = p + dir;
            if let Some(lq) = scratch.local(q)
                && !scratch.is_seen(lq)
                && grid.is_road_at(q)
            {
                scratch.visit(lq, d + 1, l);
                scratch.queue.push_back((lq, d + 1));
            }
        }
    }
    None
}
