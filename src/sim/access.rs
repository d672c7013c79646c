//! Accessibility: the travel time along the roads from every road patch to
//! the city's founding points (its seeds), with primaries driven at
//! arterial speed and streets at street speed.
//!
//! The paper's value terms are all local (water, elevation, road density,
//! neighbours). Real land is worth most where it is easiest to reach, and
//! the bid-rent models of urban economics (Alonso, Muth) derive a city's
//! density gradient from exactly this: land closer, in travel time, to the
//! centre is bid up and built denser, commerce bidding the most. Sprawl's
//! accessibility term (a named departure, `ValueWeights::access_halving_s`
//! and the `*_access` weights) reads this field, so a downtown can grow
//! where the roads, and above all the primaries, make the city quickest to
//! reach, without anything being painted.
//!
//! The field is exact shortest travel times (a Dijkstra over the road
//! patches, 4-connected, integer tenths of a second) and is kept up to date
//! incrementally from the road changes noted in [`AccessField::changes`]:
//! a new road patch lowers times in a wave from it; a patch taken up (or
//! raised to another class) resets the patches whose shortest path ran
//! through it and searches them again from their neighbours. Integer costs
//! make the result independent of the order the changes come in, so a
//! rebuilt field (after loading) equals the running one.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use bevy::math::IVec2;
use bevy::prelude::*;

use crate::sim::grid::{ORTHOGONAL, PatchGrid, RoadClass};
use crate::sim::params::SimParams;
use crate::sim::setup::CityLayout;
use crate::sim::units::METRES_PER_PATCH;

/// Travel time of a patch no seed can be reached from.
pub const UNREACHED: u32 = u32::MAX;

/// Road patches within this many patches (Chebyshev) of a seed point are
/// the field's sources (time 0): the seed's own cross of streets.
const SOURCE_RADIUS: i32 = 1;

/// Travel times from every road patch to the nearest city seed.
#[derive(Clone, Debug, Default)]
pub struct AccessField {
    /// Tenths of a second from each patch to a seed along the roads
    /// ([`UNREACHED`] off the roads or cut off); empty until first built.
    pub time: Vec<u32>,
    /// Road patches laid, taken up or changed in class since the field was
    /// last brought up to date.
    pub changes: Vec<u32>,
    /// The seeds and step costs the field was built for: when they change
    /// the field is built again.
    built_for: (Vec<IVec2>, u32, u32),
}

/// Tenths of a second to drive one patch at `kmh`.
fn step_cost(kmh: f32) -> u32 {
    let metres_per_second = kmh.max(1.0) / 3.6;
    ((METRES_PER_PATCH / metres_per_second) * 10.0)
        .round()
        .max(1.0) as u32
}

/// The step costs (street, primary) the parameters give.
pub fn step_costs(params: &SimParams) -> (u32, u32) {
    (
        step_cost(params.value.street_speed_kmh),
        step_cost(params.value.primary_speed_kmh),
    )
}

/// Brings the grid's accessibility field up to date with the roads: from
/// the noted changes, or built anew when it is missing or the seeds or
/// speeds changed. Runs at the start of the developers' phase, so every
/// developer of a tick sees the roads that tick laid.
pub fn update_access(mut grid: ResMut<PatchGrid>, params: Res<SimParams>, layout: Res<CityLayout>) {
    refresh(&mut grid, &params, &layout);
}

/// [`update_access`] for callers outside the schedule (setup, loading).
pub fn refresh(grid: &mut PatchGrid, params: &SimParams, layout: &CityLayout) {
    let (street, primary) = step_costs(params);
    let key = (layout.spawn_points.clone(), street, primary);
    let mut field = std::mem::take(&mut grid.access);
    if field.time.len() != grid.len() || field.built_for != key {
        field.time = vec![UNREACHED; grid.len()];
        field.changes.clear();
        field.built_for = key;
        let mut heap = BinaryHeap::new();
        seed_sources(grid, &mut field, &mut heap);
        relax(grid, &mut field, &mut heap);
    } else if !field.changes.is_empty() {
        let mut changes = std::mem::take(&mut field.changes);
        changes.sort_unstable();
        changes.dedup();
        apply_changes(grid, &mut field, &changes);
    }
    grid.access = field;
}

fn seed_sources(
    grid: &PatchGrid,
    field: &mut AccessField,
    heap: &mut BinaryHeap<Reverse<(u32, u32)>>,
) {
    let seeds = field.built_for.0.clone();
    for s in seeds {
        for q in grid.window(s, SOURCE_RADIUS) {
            let i = grid.index(q);
            if grid.is_road(i) && field.time[i] != 0 {
                field.time[i] = 0;
                heap.push(Reverse((0, i as u32)));
            }
        }
    }
}

fn neighbours(grid: &PatchGrid, i: usize) -> impl Iterator<Item = usize> + '_ {
    let p = grid.position(i);
    ORTHOGONAL
        .iter()
        .filter_map(move |&d| grid.try_index(p + d))
}

/// Dijkstra from the patches on the heap (their times already set).
fn relax(grid: &PatchGrid, field: &mut AccessField, heap: &mut BinaryHeap<Reverse<(u32, u32)>>) {
    let costs = (field.built_for.1, field.built_for.2);
    relax_field(
        grid,
        &mut field.time,
        heap,
        &|i| road_cost(grid, i, costs),
        u32::MAX,
    );
}

/// The step cost of entering patch `i` at the `(street, primary)` costs.
fn road_cost(grid: &PatchGrid, i: usize, (street, primary): (u32, u32)) -> Option<u32> {
    match grid.road[i] {
        RoadClass::None => None,
        RoadClass::Tertiary => Some(street),
        RoadClass::Primary => Some(primary),
    }
}

/// Applies road changes to the accessibility field (see [`apply_field_changes`]).
fn apply_changes(grid: &PatchGrid, field: &mut AccessField, changes: &[u32]) {
    let costs = (field.built_for.1, field.built_for.2);
    let seeds = field.built_for.0.clone();
    let is_source = |p: IVec2| {
        seeds
            .iter()
            .any(|s| (p - *s).abs().max_element() <= SOURCE_RADIUS)
            && grid.is_road_at(p)
    };
    apply_field_changes(
        grid,
        &mut field.time,
        changes,
        &|i| road_cost(grid, i, costs),
        &is_source,
        u32::MAX,
    );
}

/// Dijkstra over the roads from the patches on the heap (their times
/// already set), stepping into patch `i` at `cost(i)` (`None`: not a road)
/// and never past `cap`. Shared by accessibility and the walking fields of
/// [`crate::sim::services`].
pub(crate) fn relax_field(
    grid: &PatchGrid,
    time: &mut [u32],
    heap: &mut BinaryHeap<Reverse<(u32, u32)>>,
    cost: &dyn Fn(usize) -> Option<u32>,
    cap: u32,
) {
    while let Some(Reverse((t, i))) = heap.pop() {
        let i = i as usize;
        if t != time[i] {
            continue;
        }
        for n in neighbours(grid, i) {
            let Some(c) = cost(n) else {
                continue;
            };
            let next = t.saturating_add(c);
            if next < time[n] && next <= cap {
                time[n] = next;
                heap.push(Reverse((next, n as u32)));
            }
        }
    }
}

/// Applies changes to a field of shortest times over the roads: every
/// changed patch's shortest-path subtree is reset, then the reset patches
/// and the new road patches are reached again from their neighbours (or
/// set to 0 where `is_source`). Integer costs make the result the same as a
/// field built anew, whatever order the changes came in.
pub(crate) fn apply_field_changes(
    grid: &PatchGrid,
    time: &mut [u32],
    changes: &[u32],
    cost: &dyn Fn(usize) -> Option<u32>,
    is_source: &dyn Fn(IVec2) -> bool,
    cap: u32,
) {
    // 1. Reset the changed patches and every patch whose time came through
    // one of them (a child's time is its parent's plus its own step).
    let mut reset: Vec<usize> = Vec::new();
    let mut queue: Vec<(usize, u32)> = Vec::new();
    for &c in changes {
        let c = c as usize;
        let old = time[c];
        if old != UNREACHED {
            time[c] = UNREACHED;
            queue.push((c, old));
        }
        reset.push(c);
    }
    while let Some((x, old)) = queue.pop() {
        for n in neighbours(grid, x) {
            let t = time[n];
            if t == UNREACHED || t == 0 {
                continue;
            }
            if cost(n).is_some_and(|c| t == old.saturating_add(c)) {
                time[n] = UNREACHED;
                queue.push((n, t));
                reset.push(n);
            }
        }
    }
    // 2. Reach them again: sources at 0, the rest from their neighbours
    // that kept their times.
    let mut heap = BinaryHeap::new();
    for &i in &reset {
        let Some(c) = cost(i) else {
            continue;
        };
        if is_source(grid.position(i)) {
            time[i] = 0;
            heap.push(Reverse((0, i as u32)));
            continue;
        }
        let best = neighbours(grid, i)
            .map(|n| time[n])
            .filter(|&t| t != UNREACHED)
            .min()
            .map(|t| t.saturating_add(c));
        if let Some(t) = best.filter(|&t| t < time[i] && t <= cap) {
            time[i] = t;
            heap.push(Reverse((t, i as u32)));
        }
    }
    relax_field(grid, time, &mut heap, cost, cap);
}

/// The travel time (tenths of a second) from patch `p` to a seed: through
/// the quickest street within `radius` patches, counting the way to it at
/// street speed; [`UNREACHED`] when no reached street is that near.
/// Primaries carry traffic but are limited-access: land reaches them
/// through the streets, as it is served by them.
pub fn time_at(grid: &PatchGrid, p: IVec2, radius: i32) -> u32 {
    let field = &grid.access;
    nearest_through_streets(grid, &field.time, field.built_for.1, p, radius)
}

/// The least of `time[q]` plus `step` per patch (Chebyshev) from `p` to
/// `q`, over the street patches `q` within `radius` patches of `p`;
/// [`UNREACHED`] when none is reached.
pub(crate) fn nearest_through_streets(
    grid: &PatchGrid,
    time: &[u32],
    step: u32,
    p: IVec2,
    radius: i32,
) -> u32 {
    if time.len() != grid.len() {
        return UNREACHED;
    }
    let lo = grid.clamp(p - IVec2::splat(radius));
    let hi = grid.clamp(p + IVec2::splat(radius));
    let width = grid.width() as usize;
    let mut best = UNREACHED;
    // Row by row over slices: this is asked for every value a developer
    // weighs, so it avoids a bounds check per patch.
    for y in lo.y..=hi.y {
        let start = y as usize * width + lo.x as usize;
        let end = y as usize * width + hi.x as usize + 1;
        let dy = (y - p.y).unsigned_abs();
        let roads = &grid.road[start..end];
        let times = &time[start..end];
        // Branch-free, so the row vectorizes: a patch that is no street, or
        // not reached, counts as UNREACHED (u32::MAX), which the saturating
        // sum keeps above any time found.
        let x0 = lo.x - p.x;
        for (k, (road, &t)) in roads.iter().zip(times).enumerate() {
            let t = if *road == RoadClass::Tertiary {
                t
            } else {
                UNREACHED
            };
            let dx = (x0 + k as i32).unsigned_abs();
            best = best.min(t.saturating_add(dx.max(dy) * step));
        }
    }
    best
}
