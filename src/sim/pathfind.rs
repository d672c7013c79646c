//! Bounded local searches used by the road agents: a best-first search that
//! follows the road-distance stamps (extenders, new connector segments) and a
//! breadth-first search over the road network (connectors).
//!
//! Both work in a square window around the agent with reusable scratch
//! buffers, so their cost depends on the window, never on the map size.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use bevy::math::IVec2;

use crate::sim::grid::{BRIDGE_HEADINGS, ORTHOGONAL, PatchGrid, UNSTAMPED, is_slanting, line_walk};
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
    /// How the search reached each patch from its parent: 0 by one step,
    /// `1 + k` over the straight bridge along `BRIDGE_HEADINGS[k]` (its
    /// water patches are not states of the search; [`Self::trace`] walks
    /// them again). Bit [`DECK_END`] marks the last water patch of such a
    /// bridge that lands on a road: popped only to join that road.
    via: Vec<u8>,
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
            self.via.resize(n, 0);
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
        self.visit_via(l, cost, parent, 0, 1);
    }

    /// Visits `l` from `parent` over `patches` new patches (one by a step,
    /// more over a bridge), reached as `via` says.
    fn visit_via(&mut self, l: u32, cost: u32, parent: u32, via: u8, patches: u32) {
        self.seen[l as usize] = self.generation;
        self.cost[l as usize] = cost;
        self.steps[l as usize] = if parent == NO_PARENT {
            patches
        } else {
            self.steps[parent as usize] + patches
        };
        self.parent[l as usize] = parent;
        self.via[l as usize] = via;
    }

    /// Whether the path to `l` crosses a slanting bridge.
    fn crosses_slanting_bridge(&self, mut l: u32) -> bool {
        loop {
            if self.via[l as usize] != 0 {
                return true;
            }
            match self.parent[l as usize] {
                NO_PARENT => return false,
                p => l = p,
            }
        }
    }

    fn is_deck_end(&self, l: u32) -> bool {
        self.via[l as usize] & DECK_END != 0
    }

    /// The slanting bridge that reached `l`: the patch it starts from (its
    /// parent) and its heading.
    fn bridge_into(&self, l: u32) -> Option<(IVec2, IVec2)> {
        let v = self.via[l as usize] & !DECK_END;
        if v == 0 {
            return None;
        }
        let from = match self.parent[l as usize] {
            NO_PARENT => return None,
            p => self.global(p),
        };
        Some((from, BRIDGE_HEADINGS[v as usize - 1]))
    }

    fn is_seen(&self, l: u32) -> bool {
        self.seen[l as usize] == self.generation
    }

    fn trace(&self, mut l: u32) -> Vec<IVec2> {
        let mut path = Vec::new();
        loop {
            let at = self.global(l);
            match self.bridge_into(l) {
                Some((from, heading)) => {
                    // The bridge's water patches, back from `l`.
                    let mut span: Vec<IVec2> =
                        line_walk(from, heading).take_while(|q| *q != at).collect();
                    if self.is_deck_end(l) {
                        span.push(at);
                    } else {
                        path.push(at);
                    }
                    path.extend(span.into_iter().rev());
                }
                None => path.push(at),
            }
            match self.parent[l as usize] {
                NO_PARENT => break,
                p => l = p,
            }
        }
        path.reverse();
        path
    }
}

/// [`SearchScratch::via`]'s mark of a slanting bridge's last water patch
/// that lands on a road.
const DECK_END: u8 = 0x80;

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
pub struct RoadSearch<'a, F: Fn(IVec2, bool) -> Option<u32>> {
    /// The grid searched.
    pub grid: &'a PatchGrid,
    /// The sea's surface, metres: bridges run at the water's surface (this,
    /// or a lake's own), not on the bed.
    pub surface_floor: f32,
    /// Longest bridge, in patches: steps over water must run straight
    /// across it along x or y (at most this many water patches), and with
    /// [`Self::slanting`], where no such crossing leaves a bank patch, the
    /// search bridges from it at the other [`BRIDGE_HEADINGS`] (the banks'
    /// centres at most this many patches apart, plus one; see
    /// [`PatchGrid::straight_crossing`]).
    pub max_bridge: u32,
    /// Whether the search bridges at a slant where it cannot along x or y.
    pub slanting: bool,
    /// Extra cost (in patch steps) of laying a road at a patch, `None` where
    /// it may not go; with `true`, of a water patch on a slanting bridge the
    /// search has checked whole.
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

impl<F: Fn(IVec2, bool) -> Option<u32>> RoadSearch<'_, F> {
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
        // Back along the path as it is laid: a slanting bridge, one move of
        // the search, counts each of its water patches as a step.
        let mut back = 1;
        let mut cursor = l;
        'walk: while back < GRADE_RUN {
            if let Some((from, heading)) = scratch.bridge_into(cursor) {
                let end = scratch.global(cursor);
                let span: Vec<IVec2> = line_walk(from, heading).take_while(|w| *w != end).collect();
                for w in span.iter().rev().chain(std::iter::once(&from)) {
                    at = *w;
                    back += 1;
                    if back == GRADE_RUN {
                        break 'walk;
                    }
                }
                cursor = scratch.parent[cursor as usize];
                continue;
            }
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
                && (self.pave_cost)(s, false).is_some()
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
                // A path that crossed a slanting bridge's water again, or ran
                // past the length, is no way (its water patches are no states
                // of the search).
                if scratch.crosses_slanting_bridge(l)
                    && (path.len() > self.max_len as usize || {
                        let mut seen = crate::sim::grid::PatchSet::default();
                        !path.iter().all(|q| seen.insert(*q))
                    })
                {
                    continue;
                }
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
            if scratch.is_deck_end(l) {
                // A slanting bridge's last span, kept only to join the road
                // it lands on.
                continue;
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
                let Some(extra) = (self.pave_cost)(q, false) else {
                    continue;
                };
                // Bridges cross water straight; a road never runs along a river.
                if self.grid.water[iq] && !self.grid.crossing_along(q, d.abs(), self.max_bridge) {
                    continue;
                }
                if !self.grade_allows(scratch, l, q, before) {
                    continue;
                }
                let cost = g + self.step_cost(here, iq, extra);
                if scratch.is_seen(lq) && scratch.cost[lq as usize] <= cost {
                    continue;
                }
                scratch.visit(lq, cost, l);
                scratch
                    .heap
                    .push(Reverse((cost + self.heuristic(q, goal), order, lq)));
                order += 1;
            }
            if self.slanting_bridges_from(p) {
                // The surface along the path as laid up to here, read once
                // for every heading's grade test.
                let laid: Vec<f32> = before
                    .into_iter()
                    .chain(scratch.trace(l))
                    .map(|q| self.surface(q))
                    .collect();
                for (k, heading) in BRIDGE_HEADINGS.iter().enumerate() {
                    if is_slanting(*heading) {
                        self.bridge(scratch, l, k, &laid, goal, &mut order, &mut cut_off);
                    }
                }
            }
        }
        Err(if cut_off {
            Rejection::TooLong
        } else {
            Rejection::NoPath
        })
    }

    /// Whether the search bridges from land patch `p` at the slanting
    /// headings: where water lies beside it and no crossing along x or y
    /// leaves it (the orthogonal steps take those, as they always did).
    fn slanting_bridges_from(&self, p: IVec2) -> bool {
        if !self.slanting
            || self.max_bridge == 0
            || self.grid.try_index(p).is_none_or(|i| self.grid.water[i])
        {
            return false;
        }
        let mut wet = false;
        for d in ORTHOGONAL {
            let q = p + d;
            if self.grid.try_index(q).is_some_and(|i| self.grid.water[i]) {
                if self.grid.crossing_along(q, d.abs(), self.max_bridge) {
                    return false;
                }
                wet = true;
            }
        }
        wet
    }

    /// Tries the straight bridge from the land patch that ends the path at
    /// local patch `l` along the slanting `BRIDGE_HEADINGS[k]`
    /// ([`PatchGrid::straight_crossing`]). The bridge is one move of the
    /// search: the far bank is queued as any step's patch is, reached over
    /// the water patches between (which are no states of the search, so
    /// bridges never block one another); where the bridge lands on a road,
    /// its last water patch is queued instead, to join that road alone.
    /// Every test comes first, on the path as it would be laid: each water
    /// patch open to a road, the length within `max_len`, and the grade
    /// from the surface `laid` so far over the bridge onto the bank.
    #[allow(clippy::too_many_arguments)]
    fn bridge(
        &self,
        scratch: &mut SearchScratch,
        l: u32,
        k: usize,
        laid: &[f32],
        goal: RoadGoal,
        order: &mut u32,
        cut_off: &mut bool,
    ) {
        let p = scratch.global(l);
        let heading = BRIDGE_HEADINGS[k];
        let Some((wet, bank)) = self.grid.straight_crossing(p, heading, self.max_bridge) else {
            return;
        };
        let ib = self.grid.index(bank);
        let lands_on_road = self.grid.is_road(ib);
        let new = wet.len() + usize::from(!lands_on_road);
        if scratch.steps[l as usize] as usize + new > self.max_len as usize {
            *cut_off = true;
            return;
        }
        let mut extra = 0;
        for &w in &wet {
            match (self.pave_cost)(w, true) {
                Some(e) => extra += e,
                None => return,
            }
        }
        let bank_extra = if lands_on_road {
            0
        } else {
            match (self.pave_cost)(bank, false) {
                Some(e) => e,
                None => return,
            }
        };
        // The end state: the bank, or the last water patch before a road.
        let end = if lands_on_road {
            *wet.last().expect("a bridge crosses water")
        } else {
            bank
        };
        let Some(le) = scratch.local(end) else {
            return;
        };
        // The grade over the ramp down, the level deck and the ramp up.
        let heights: Vec<f32> = laid
            .iter()
            .copied()
            .chain(wet.iter().chain([&bank]).map(|q| self.surface(*q)))
            .collect();
        if !keeps_grade(&heights, self.max_grade) {
            return;
        }
        let mut cost = scratch.cost[l as usize];
        let mut at = self.grid.index(p);
        for &w in &wet {
            let iw = self.grid.index(w);
            cost += self.step_cost(at, iw, 0);
            at = iw;
        }
        cost += extra * STEP;
        if !lands_on_road {
            cost += self.step_cost(at, ib, bank_extra);
        }
        // A deck's last span never takes over a state the search reached
        // otherwise: that state may have been expanded already, and its
        // successors would then turn off the bridge's side.
        if scratch.is_seen(le) && (lands_on_road || scratch.cost[le as usize] <= cost) {
            return;
        }
        let via = (k as u8 + 1) | if lands_on_road { DECK_END } else { 0 };
        scratch.visit_via(le, cost, l, via, new as u32);
        scratch
            .heap
            .push(Reverse((cost + self.heuristic(end, goal), *order, le)));
        *order += 1;
    }

    /// Cost of the step from patch `here` onto `to`, paved at `extra`, as
    /// the orthogonal steps count it.
    fn step_cost(&self, here: usize, to: usize, extra: u32) -> u32 {
        let surface = |i: usize| self.grid.surface(i, self.surface_floor);
        let dz = (surface(to) - surface(here)).abs();
        STEP * (1 + extra) + (dz * self.slope_cost * STEP as f32) as u32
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
        // A slanting bridge's last water patch joins only the road it lands on.
        let landing = scratch
            .is_deck_end(l)
            .then(|| scratch.bridge_into(l))
            .flatten()
            .and_then(|(from, heading)| line_walk(from, heading).skip_while(|q| *q != p).nth(1));
        ORTHOGONAL.iter().map(|d| p + *d).find(|q| {
            landing.is_none_or(|b| b == *q)
                && self.grid.is_road_at(*q)
                && self.grade_allows(scratch, l, *q, before)
                && accept(*q)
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
