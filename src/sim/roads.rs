//! Road generation, section 3 of the paper: extenders and connectors grow a
//! tertiary network, and every proposed segment must pass the same
//! constraint tests (road density, intersection spacing, deviation from its
//! start, grid deviation; water and slope are enforced by the path search).

use bevy::math::IVec2;
use bevy::prelude::*;
use rand::Rng;

use crate::sim::agents::{AgentId, AgentKind, AgentRng, Connector, Extender, Position};
use crate::sim::grid::{
    BRIDGE_HEADINGS, LandUse, NEIGHBOURS_8, ORTHOGONAL, PatchGrid, RoadClass, UNSTAMPED, Zone,
};
use crate::sim::journal::{CommitJournal, SegmentDraft, finish_segment, measure_segment};
use crate::sim::parallel::{
    Adaptive, Phase, Planned, ROAD_AGENTS_IN_PARALLEL, SimThreads, TickOptions, TickProfile,
    Written, plan_all, thread_count,
};
use crate::sim::params::{RoadStyle, SimParams};
use crate::sim::pathfind::{RoadGoal, RoadSearch, SearchScratch, network_distances};
use crate::sim::primaries::{PrimaryNetwork, junction_crowded, junction_near, junction_spacing_at};
use crate::sim::schedule::SimClock;
use crate::sim::setup::CityLayout;
use crate::sim::stats::{CityStats, Rejection};
use crate::sim::units::grade_percent;
use crate::sim::value::ValueContext;
use rand_chacha::ChaCha8Rng;

/// The road style that governs patch `i`.
pub fn style_at(grid: &PatchGrid, layout: &CityLayout, params: &SimParams, i: usize) -> RoadStyle {
    match grid.road_style[i] {
        0 => params.road_style,
        n => layout
            .region_styles
            .get(n as usize - 1)
            .copied()
            .unwrap_or(params.road_style),
    }
}

/// Whether a new road may be laid on patch `p`.
pub fn can_pave(grid: &PatchGrid, layout: &CityLayout, params: &SimParams, p: IVec2) -> bool {
    // Open, empty, dry land is exactly where paving costs nothing extra.
    pave_cost(grid, layout, params, p) == Some(0)
}

/// Extra cost (patch steps) of paving `p`, or `None` where no road may go.
///
/// Empty land costs nothing extra. Low-density buildings may be cut through,
/// at a price that grows with their density, so roads prefer open land but a
/// ring of new houses never seals the network in; dense buildings are obstacles.
pub fn pave_cost(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    p: IVec2,
) -> Option<u32> {
    pave_cost_on(grid, layout, params, p, false)
}

/// [`pave_cost`], or with `slanting` the cost of a water patch on a
/// slanting bridge whose whole crossing the street search has checked
/// (`PatchGrid::straight_crossing`): open water is paved at `bridge_cost`
/// wherever roads may go, though no crossing along x or y holds it.
pub fn pave_cost_on(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    p: IVec2,
    slanting: bool,
) -> Option<u32> {
    let i = grid.try_index(p)?;
    if grid.is_road(i) || grid.zone[i] == Zone::NoBuild {
        return None;
    }
    let rel = p - layout.grid_origin;
    if !style_at(grid, layout, params, i).allows(rel.x, rel.y) {
        return None;
    }
    if grid.water[i] {
        let open = params.max_bridge_length > 0
            && (slanting || bridgeable(grid, p, params.max_bridge_length));
        return open.then_some(params.bridge_cost);
    }
    match grid.land_use[i] {
        LandUse::Empty => Some(0),
        _ if grid.demolishable(i, params.max_demolish_density) => {
            Some(params.demolish_cost * (1 + grid.density[i] as u32))
        }
        _ => None,
    }
}

/// Whether water patch `p` lies on a straight crossing, along x or y, of at
/// most `max_len` water patches between two banks: a narrow river or inlet.
pub fn bridgeable(grid: &PatchGrid, p: IVec2, max_len: u32) -> bool {
    [IVec2::X, IVec2::Y]
        .into_iter()
        .any(|axis| grid.crossing_along(p, axis, max_len))
}

/// Whether water patch `p` lies on a straight crossing at any of the
/// [`BRIDGE_HEADINGS`] (see [`PatchGrid::crossing_along`]): where the
/// street search may bridge, along x or y or at a slant.
pub fn bridgeable_any_heading(grid: &PatchGrid, p: IVec2, max_len: u32) -> bool {
    // Each crossing runs both ways, so half the headings cover them all.
    BRIDGE_HEADINGS[..8]
        .iter()
        .any(|h| grid.crossing_along(p, *h, max_len))
}

/// Removes the plot covering patch `i` (a road is cutting through it).
pub fn demolish_plot(grid: &mut PatchGrid, stats: &mut CityStats, i: usize) {
    let Some(plot) = grid
        .plot_at(i)
        .copied()
        .filter(|p| p.land_use != LandUse::Empty)
    else {
        return;
    };
    let kind = plot.land_use as usize;
    let id = grid.plot_id[i];
    for q in plot.patches() {
        let j = grid.index(q);
        stats.population[kind] = stats.population[kind].saturating_sub(grid.density[j] as u64);
        stats.built_elevation_sum -= grid.elevation[j] as f64;
        grid.set_use(j, LandUse::Empty);
        grid.density[j] = 0;
        grid.plot_id[j] = 0;
        grid.mark_dirty(q);
    }
    stats.buildings[kind] = stats.buildings[kind].saturating_sub(1);
    stats.built_patches[kind] = stats.built_patches[kind].saturating_sub(plot.area() as u32);
    stats.demolished = stats.demolished.saturating_add(1);
    // An empty use marks the plot as gone; its id is reused by the next plot.
    grid.release_plot(id);
}

/// Lays a road on `p` and updates the distance stamps and road counts around it.
///
/// Only streets (tertiary roads) stamp the road distance: a primary is a
/// limited-access road, so land beside it is served (for extenders and
/// developers) once a street reaches it, not by the primary itself.
pub fn lay_road(grid: &mut PatchGrid, layout: &CityLayout, p: IVec2, class: RoadClass, tick: u32) {
    let i = grid.index(p);
    if grid.is_road(i) {
        return;
    }
    grid.road[i] = class;
    grid.tick_built[i] = tick;
    let (w, h) = (grid.width(), grid.height());
    if class == RoadClass::Tertiary {
        PatchGrid::stamp_distance(&mut grid.road_distance, w, h, p, layout.stamp_radius);
    }
    grid.count_road_around(p, layout.density_radius);
    grid.road_patches.push(i as u32);
    grid.note_road_change(i as u32);
    grid.mark_dirty(p);
}

/// Raises the street on `p` to a primary, leaving its street-distance
/// stamps for [`restamp_many`] to bring up to date (see [`lay_road`]).
/// Returns whether it was a street.
pub(crate) fn raise_to_primary_unstamped(grid: &mut PatchGrid, p: IVec2) -> bool {
    let i = grid.index(p);
    if grid.road[i] != RoadClass::Tertiary {
        return false;
    }
    grid.road[i] = RoadClass::Primary;
    grid.note_road_change(i as u32);
    grid.mark_dirty(p);
    true
}

/// Takes up the street on `p` as [`remove_road`] does, leaving its
/// street-distance stamps for [`restamp_many`]. Returns whether it was a street.
pub(crate) fn take_up_street_unstamped(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    p: IVec2,
) -> bool {
    let Some(i) = grid
        .try_index(p)
        .filter(|i| grid.road[*i] == RoadClass::Tertiary)
    else {
        return false;
    };
    grid.road[i] = RoadClass::None;
    grid.road_patches.retain(|r| *r as usize != i);
    grid.uncount_road_around(p, layout.density_radius);
    grid.note_road_change(i as u32);
    grid.mark_dirty(p);
    true
}

/// Brings the street-distance stamps up to date after the streets on
/// `gone` stopped being streets: every patch whose stamp one of them could
/// have made is searched again once, however many of them it is near.
pub(crate) fn restamp_many(grid: &mut PatchGrid, layout: &CityLayout, gone: &[IVec2]) {
    let r = layout.stamp_radius;
    let mut again: Vec<u32> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &p in gone {
        for q in grid.window(p, r) {
            let d2 = (q - p).length_squared();
            if d2 > r * r {
                continue;
            }
            let j = grid.index(q);
            if grid.road_distance[j] == (d2 as f32).sqrt().ceil() as u16 && seen.insert(j) {
                again.push(j as u32);
            }
        }
    }
    for j in again {
        let q = grid.position(j as usize);
        grid.road_distance[j as usize] = nearest_road_stamp(grid, q, r);
    }
}

/// Removes the street on `p` (demolished by the overseer) and brings the
/// road-distance stamps and road counts around it up to date. Returns
/// whether there was a street. A primary's band is taken up only with its
/// road ([`crate::sim::primaries::PrimaryNetwork::remove`]).
pub fn remove_road(grid: &mut PatchGrid, layout: &CityLayout, p: IVec2) -> bool {
    if grid.is_primary_at(p) {
        return false;
    }
    take_up_road(grid, layout, p)
}

/// Removes the road of any class on `p`, as [`remove_road`] does.
pub(crate) fn take_up_road(grid: &mut PatchGrid, layout: &CityLayout, p: IVec2) -> bool {
    let Some(i) = grid.try_index(p).filter(|i| grid.is_road(*i)) else {
        return false;
    };
    let street = grid.road[i] == RoadClass::Tertiary;
    grid.road[i] = RoadClass::None;
    grid.road_patches.retain(|r| *r as usize != i);
    grid.uncount_road_around(p, layout.density_radius);
    if street {
        restamp_around(grid, layout, p);
    }
    grid.note_road_change(i as u32);
    grid.mark_dirty(p);
    true
}

/// After the street on `p` is gone: only a patch whose stamp it could have
/// made (its stamp equals its distance to `p`) can change; it takes the
/// nearest street left.
fn restamp_around(grid: &mut PatchGrid, layout: &CityLayout, p: IVec2) {
    let r = layout.stamp_radius;
    let window: Vec<IVec2> = grid.window(p, r).collect();
    for q in window {
        let d2 = (q - p).length_squared();
        if d2 > r * r {
            continue;
        }
        let j = grid.index(q);
        if grid.road_distance[j] == (d2 as f32).sqrt().ceil() as u16 {
            grid.road_distance[j] = nearest_road_stamp(grid, q, r);
        }
    }
}

/// The road-distance stamp patch `q` takes from the streets within `radius`
/// (as [`PatchGrid::stamp_distance`] makes them): the rounded-up distance to
/// the nearest, searched ring by ring outwards, so a near road ends the search.
fn nearest_road_stamp(grid: &PatchGrid, q: IVec2, radius: i32) -> u16 {
    let mut best = UNSTAMPED;
    for k in 0..=radius {
        // Every road beyond this ring lies more than k away.
        if (best as i32) <= k {
            break;
        }
        let ring = (-k..=k).flat_map(|t| {
            [
                IVec2::new(t, -k),
                IVec2::new(t, k),
                IVec2::new(-k, t),
                IVec2::new(k, t),
            ]
        });
        for d in ring {
            let d2 = d.length_squared();
            let street = grid
                .try_index(q + d)
                .is_some_and(|j| grid.road[j] == RoadClass::Tertiary);
            if d2 <= radius * radius && street {
                best = best.min((d2 as f32).sqrt().ceil() as u16);
            }
        }
    }
    best
}

/// Fraction of road patches in the density window around patch `i`.
pub fn road_density(grid: &PatchGrid, layout: &CityLayout, i: usize) -> f32 {
    let side = 2 * layout.density_radius + 1;
    grid.road_count[i] as f32 / (side * side) as f32
}

/// Whether an intersection other than `join` lies within `spacing` of `join`.
fn intersection_near(grid: &PatchGrid, join: IVec2, spacing: i32) -> bool {
    grid.window(join, spacing)
        .any(|q| q != join && grid.is_intersection(q))
}

/// The constraint tests of section 3, applied to a proposed segment.
///
/// `path` holds the new road patches, `from` the patch the segment starts at
/// (the agent's start, or its own road patch for connectors) and `joins` the
/// road patches the segment connects to.
pub fn check_segment(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    network: &PrimaryNetwork,
    path: &[IVec2],
    from: IVec2,
    joins: &[IVec2],
) -> Result<(), Rejection> {
    let Some(&last) = joins.last() else {
        return Err(Rejection::NoPath);
    };
    if path.is_empty() {
        return Err(Rejection::NoPath);
    }
    // The road runs from `from` (a connector's own patch, or the first new
    // patch of an extender's path) to the patch it joins: its steps against
    // the Manhattan distance between those ends.
    let steps = path.len() + usize::from(from != path[0]);
    let span = (last - from).abs();
    let span = (span.x + span.y).max(1) as f32;
    if steps as f32 > params.max_detour * span {
        return Err(Rejection::Detour);
    }
    let mid = grid.index(path[path.len() / 2]);
    if road_density(grid, layout, mid) > params.max_road_density {
        return Err(Rejection::RoadDensity);
    }
    // A segment that hugs existing roads along its length adds pavement, not access.
    let hugging = path[1..path.len().saturating_sub(1).max(1)]
        .iter()
        .filter(|p| grid.road_neighbours(**p) > 0)
        .count();
    let tolerated = 1 + (path.len() as f64 * params.max_hugging_share as f64) as usize;
    if hugging > tolerated {
        return Err(Rejection::RoadDensity);
    }
    let spacing = params.min_intersection_spacing as i32;
    if spacing > 0 {
        // Every junction the segment would create (at its joins, and where
        // it touches other roads) keeps the spacing from every other one.
        let new = junctions_created(grid, path);
        for (k, j) in new.iter().enumerate() {
            let crowded = grid
                .window(*j, spacing)
                .any(|q| q != *j && grid.is_intersection(q))
                || new[k + 1..]
                    .iter()
                    .any(|o| (*o - *j).abs().max_element() <= spacing);
            if crowded {
                return Err(Rejection::NearIntersection);
            }
        }
    }
    // Streets meet a primary only at junctions `primary_junction_spacing`
    // apart along it (the grid spacing on grid-styled land).
    let contacts: Vec<IVec2> = path
        .iter()
        .copied()
        .filter(|p| ORTHOGONAL.iter().any(|d| grid.is_primary_at(*p + *d)))
        .collect();
    for (k, c) in contacts.iter().enumerate() {
        let spacing = junction_spacing_at(grid, layout, params, *c);
        if spacing > 0.0 && junction_crowded(grid, network, *c, spacing, &contacts[..k]) {
            return Err(Rejection::NearIntersection);
        }
    }
    Ok(())
}

/// Whether a street may join primary band patch `q`: no other street
/// junction on the primary within the junction spacing of the station there.
fn primary_join_ok(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    network: &PrimaryNetwork,
    q: IVec2,
) -> bool {
    let spacing = junction_spacing_at(grid, layout, params, q);
    let Some(key) = network.index().station_of(grid.index(q)) else {
        return true;
    };
    spacing <= 0.0 || !junction_near(grid, network, key, spacing, q)
}

/// The patches that would become junctions (three or more road neighbours)
/// if `path` were laid: its own patches, and road patches next to it, that
/// are not junctions already. In a fixed order.
pub fn junctions_created(grid: &PatchGrid, path: &[IVec2]) -> Vec<IVec2> {
    // Membership only (the order of the result follows the path).
    let on: std::collections::HashSet<IVec2> = path.iter().copied().collect();
    let on_path = |q: IVec2| on.contains(&q);
    let after = |q: IVec2| {
        ORTHOGONAL
            .iter()
            .filter(|d| grid.is_road_at(q + **d) || on_path(q + **d))
            .count()
    };
    let mut seen = std::collections::HashSet::new();
    let mut out: Vec<IVec2> = Vec::new();
    for &p in path {
        for q in std::iter::once(p).chain(ORTHOGONAL.iter().map(|d| p + *d)) {
            let road_after = on_path(q) || grid.is_road_at(q);
            if road_after && seen.insert(q) && after(q) >= 3 && !grid.is_intersection(q) {
                out.push(q);
            }
        }
    }
    out
}

/// The path search every road agent uses: over pave-able land, avoiding
/// steep steps, at most a segment long.
fn road_search<'a>(
    grid: &'a PatchGrid,
    layout: &'a CityLayout,
    params: &'a SimParams,
) -> RoadSearch<'a, impl Fn(IVec2, bool) -> Option<u32> + 'a> {
    RoadSearch {
        grid,
        surface_floor: layout.water_level,
        max_bridge: params.max_bridge_length,
        slanting: params.slanting_street_bridges,
        pave_cost: move |p, slanting| pave_cost_on(grid, layout, params, p, slanting),
        max_grade: params.max_road_grade,
        slope_cost: params.slope_cost,
        max_len: params.max_segment_length,
    }
}

/// Lays a checked segment and counts it.
fn commit_segment(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    stats: &mut CityStats,
    path: &[IVec2],
    tick: u32,
    written: &mut Written,
) {
    for &p in path {
        let i = grid.index(p);
        if grid.land_use[i] != LandUse::Empty {
            // Every patch of the demolished plot changes, not only this one.
            if let Some(plot) = grid.plot_at(i).copied() {
                plot.patches().for_each(|q| written.note(q));
            }
            demolish_plot(grid, stats, i);
        }
        lay_road(grid, layout, p, RoadClass::Tertiary, tick);
        written.note(p);
    }
    if params.stubs_pruned {
        let stubs = stubs_left(grid, path, params.min_intersection_spacing as i32, false);
        for &q in &stubs {
            remove_road(grid, layout, q);
            written.note(q);
        }
        for q in demolish_stranded(grid, stats, &stubs) {
            written.note(q);
        }
    }
    written.roads_added = true;
    stats.road_patches = grid.road_patches.len() as u32;
}

/// After the road patches `gone` were taken up: a building beside them
/// whose lot is left with no road patch 4-adjacent to it is demolished and
/// its lot dissolved (no lot is ever left without a street). Returns the
/// patches demolished.
pub fn demolish_stranded(
    grid: &mut PatchGrid,
    stats: &mut CityStats,
    gone: &[IVec2],
) -> Vec<IVec2> {
    let mut out = Vec::new();
    for &q in gone {
        for d in ORTHOGONAL {
            let Some(j) = grid.try_index(q + d) else {
                continue;
            };
            let id = grid.lot_id[j];
            if id == 0 || grid.is_road(j) {
                continue;
            }
            let lot = grid.lots[id as usize - 1];
            if crate::sim::lots::frontage(grid, lot.patches()) > 0 {
                continue;
            }
            if grid.plot_id[j] != 0 {
                if grid.land_use[j].is_public() {
                    continue;
                }
                out.extend(lot.patches());
                demolish_plot(grid, stats, j);
            }
            grid.dissolve_lot(id);
        }
    }
    out
}

/// The road patches of the stubs that laying `path` left: dead-end runs of
/// at most `spacing` patches from a junction on or next to the path to
/// their end, in a fixed order. With `from_band`, `path` is a primary's
/// band and runs from its own patches count too (a street cut short by a
/// primary laid over it).
pub fn stubs_left(grid: &PatchGrid, path: &[IVec2], spacing: i32, from_band: bool) -> Vec<IVec2> {
    let mut out: Vec<IVec2> = Vec::new();
    if spacing <= 0 {
        return out;
    }
    let mut junctions: Vec<IVec2> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &p in path {
        for q in std::iter::once(p).chain(ORTHOGONAL.iter().map(|d| p + *d)) {
            let start = grid.is_intersection(q) || (from_band && q == p && grid.is_primary_at(q));
            if start && seen.insert(q) {
                junctions.push(q);
            }
        }
    }
    for j in junctions {
        for d in ORTHOGONAL {
            let (mut prev, mut cur) = (j, j + d);
            let mut run = Vec::new();
            // Only streets are taken up: a run that reaches a primary is no stub.
            while grid
                .try_index(cur)
                .is_some_and(|i| grid.road[i] == RoadClass::Tertiary)
                && run.len() < spacing as usize
            {
                run.push(cur);
                let next: Vec<IVec2> = ORTHOGONAL
                    .iter()
                    .map(|e| cur + *e)
                    .filter(|n| *n != prev && grid.is_road_at(*n))
                    .collect();
                if next.iter().any(|n| grid.is_primary_at(*n) && *n != j) {
                    break;
                }
                match next.as_slice() {
                    [] => {
                        // A dead end within reach: the whole run is a stub,
                        // unless it is all of the segment just laid.
                        if path.iter().all(|p| run.contains(p)) {
                            break;
                        }
                        for q in run.drain(..) {
                            if !out.contains(&q) {
                                out.push(q);
                            }
                        }
                        break;
                    }
                    [n] => (prev, cur) = (cur, *n),
                    _ => break,
                }
            }
        }
    }
    out
}

/// A checked segment about to be laid, and who laid it.
struct Segment<'a> {
    builder: AgentKind,
    agent_at: IVec2,
    patches: &'a [IVec2],
    joins: &'a [IVec2],
}

/// Lays a checked segment, recording it in the journal (when on) before and
/// after.
fn lay_segment(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    stats: &mut CityStats,
    journal: &mut CommitJournal,
    written: &mut Written,
    tick: u32,
    segment: &Segment,
) {
    let journal_on = journal.enabled;
    if journal_on {
        let draft = SegmentDraft {
            tick,
            builder: segment.builder,
            agent_at: segment.agent_at,
            patches: segment.patches,
            joins: segment.joins,
            density_radius: layout.density_radius,
            water_level: layout.water_level,
        };
        journal.segments.push(measure_segment(grid, &draft));
    }
    commit_segment(grid, layout, params, stats, segment.patches, tick, written);
    if let Some(record) = journal.segments.last_mut().filter(|_| journal_on) {
        finish_segment(grid, record);
    }
}

/// Extenders roam unserviced land near development and build roads back to
/// the network: they plan in parallel, then commit in id order (see
/// [`crate::sim::parallel`]).
pub fn run_extenders(
    mut grid: ResMut<PatchGrid>,
    network: Res<PrimaryNetwork>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    mut stats: ResMut<CityStats>,
    mut journal: ResMut<CommitJournal>,
    options: Res<TickOptions>,
    threads: Option<Res<SimThreads>>,
    mut profile: ResMut<TickProfile>,
    mut workspaces: Local<Vec<SearchScratch>>,
    mut written: Local<Written>,
    mut adaptive: Local<Adaptive>,
    mut agents: Query<(&AgentId, &mut Position, &mut AgentRng), With<Extender>>,
) {
    let mut order: Vec<_> = agents.iter_mut().collect();
    order.sort_unstable_by_key(|(id, ..)| **id);
    let starts: Vec<(IVec2, ChaCha8Rng)> =
        order.iter().map(|(_, p, r)| (p.0, r.0.clone())).collect();
    let started = std::time::Instant::now();
    let plans = plan_all(
        &starts,
        adaptive.threads(thread_count(threads.map(|t| t.0))),
        ROAD_AGENTS_IN_PARALLEL,
        &mut workspaces,
        SearchScratch::default,
        |(pos, rng), scratch| {
            plan_extender(
                &grid,
                &params,
                &layout,
                &network,
                *pos,
                rng.clone(),
                scratch,
            )
        },
    );
    let mut planned = Planned::new(plans, Phase::Extenders, started, &mut profile);
    written.clear();
    // The road-distance stamps a plan read change wherever a road was laid
    // within the stamp radius: that far around its window counts.
    let reach = layout.stamp_radius;
    for (k, (_, mut pos, mut rng)) in order.into_iter().enumerate() {
        let stale = |p: &ExtenderPlan| written.near(p.window, reach);
        let plan = planned
            .take(k, options.replan_every_agent, stale)
            .unwrap_or_else(|| {
                let (p, r) = &starts[k];
                plan_extender(
                    &grid,
                    &params,
                    &layout,
                    &network,
                    *p,
                    r.clone(),
                    &mut workspaces[0],
                )
            });
        pos.0 = plan.pos;
        rng.0 = plan.rng;
        match plan.outcome {
            None => {}
            Some(Ok((path, join))) => {
                let segment = Segment {
                    builder: AgentKind::Extender,
                    agent_at: plan.pos,
                    patches: &path,
                    joins: &[join],
                };
                lay_segment(
                    &mut grid,
                    &layout,
                    &params,
                    &mut stats,
                    &mut journal,
                    &mut written,
                    clock.tick,
                    &segment,
                );
                stats.extender_segments = stats.extender_segments.saturating_add(1);
            }
            Some(Err(why)) => stats.reject(why),
        }
    }
    planned.finish(&mut profile, &mut adaptive);
}

/// An extender's plan: where it walked to, its random stream after, and
/// the segment it proposes (`None`: the land there is serviced).
#[derive(Clone)]
struct ExtenderPlan {
    pos: IVec2,
    rng: ChaCha8Rng,
    outcome: Option<Result<(Vec<IVec2>, IVec2), Rejection>>,
    /// Every patch whose road, building or stamps the plan read lies in
    /// this window (the stamps also depend on roads up to a stamp radius
    /// beyond it).
    window: (IVec2, IVec2),
}

/// An extender's step, planned on `grid` as it stands.
fn plan_extender(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    network: &PrimaryNetwork,
    mut pos: IVec2,
    mut rng: ChaCha8Rng,
    scratch: &mut SearchScratch,
) -> ExtenderPlan {
    for _ in 0..params.extender_steps {
        pos = roam_step(grid, params, layout, pos, &mut rng);
    }
    // The search reaches a segment and a join from the (snapped) start; the
    // checks look a spacing and a density window beyond.
    let snap = style_at(grid, layout, params, grid.index(pos)).grid_spacing as i32 / 2 + 1;
    let margin = params.max_segment_length as i32
        + 2
        + snap
        + params.min_intersection_spacing as i32
        + layout.density_radius;
    let window = (pos - IVec2::splat(margin), pos + IVec2::splat(margin));
    let outcome = is_unserviced(grid, params, pos)
        .then(|| propose_extension(grid, layout, params, network, scratch, pos));
    ExtenderPlan {
        pos,
        rng,
        outcome,
        window,
    }
}

/// One random step of an extender: onto dry land, never farther from
/// development than allowed (a step that comes closer passes that test
/// even from beyond it), and down the land's value only with probability
/// `exp(-extender_value_bias * loss)` (a Metropolis walk, so extenders
/// linger, and streets reach first, where water and elevation make land
/// worth most; the value test applies to every step).
fn roam_step(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    pos: IVec2,
    rng: &mut impl Rng,
) -> IVec2 {
    let here = grid.developed_distance[grid.index(pos)];
    if here == UNSTAMPED && params.strays_return_to_seeds {
        return layout.spawn_points[rng.random_range(0..layout.spawn_points.len())];
    }
    let next = pos + NEIGHBOURS_8[rng.random_range(0..NEIGHBOURS_8.len())];
    let Some(i) = grid.try_index(next) else {
        return pos;
    };
    let d = grid.developed_distance[i];
    // Water is walked only where a street could cross it straight along x
    // or y, and with slanting street bridges also on a street's bridge or
    // where one could cross it at any of the bridge headings.
    let wet = grid.water[i]
        && if params.slanting_street_bridges {
            grid.road[i] != RoadClass::Tertiary
                && !bridgeable_any_heading(grid, next, params.max_bridge_length)
        } else {
            !bridgeable(grid, next, params.max_bridge_length)
        };
    if wet || (d as u32 > params.extender_roam_distance && d > here) {
        return pos;
    }
    // Metropolis: a step down the land's value is taken with probability
    // exp(-bias * loss), so the walk lingers where land is worth most.
    if params.extender_value_bias > 0.0 {
        let value = ValueContext::new(grid, params, layout);
        let loss = value.land_terms(grid.index(pos)).land() - value.land_terms(i).land();
        if loss > 0.0 && rng.random::<f32>() >= libm::expf(-params.extender_value_bias * loss) {
            return pos;
        }
    }
    next
}

/// Land the network does not serve yet (no street within the service
/// distance), but close enough to find the way back: within the stamp
/// radius of a street, or of a primary (which serves land only through the
/// streets that join it).
fn is_unserviced(grid: &PatchGrid, params: &SimParams, p: IVec2) -> bool {
    let i = grid.index(p);
    let d = grid.road_distance[i];
    let primary = grid.primary_distance[i];
    let near =
        d != UNSTAMPED || (primary != UNSTAMPED && primary as u32 <= params.road_stamp_radius * 10);
    !grid.is_road(i)
        && grid.land_use[i] == LandUse::Empty
        && grid.is_buildable_land(i)
        && near
        && d as u32 > params.service_distance
}

/// Follows the road-distance stamps from `start` back to the network and tests the result.
fn propose_extension(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    network: &PrimaryNetwork,
    scratch: &mut SearchScratch,
    start: IVec2,
) -> Result<(Vec<IVec2>, IVec2), Rejection> {
    let start = snap_to_grid(grid, layout, params, start).ok_or(Rejection::NoPath)?;
    let search = road_search(grid, layout, params);
    let spacing = params.min_intersection_spacing as i32;
    let well_spaced = |q: IVec2| {
        (spacing == 0 || !intersection_near(grid, q, spacing))
            && (!grid.is_primary_at(q) || primary_join_ok(grid, layout, params, network, q))
    };
    let (path, join) = search.find(
        scratch,
        &[start],
        None,
        RoadGoal::AnyRoad {
            accept: &well_spaced,
        },
    )?;
    check_segment(grid, layout, params, network, &path, path[0], &[join])?;
    Ok((path, join))
}

/// The nearest patch to `p` that a road may use under the local style (ties broken in scan order).
fn snap_to_grid(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    p: IVec2,
) -> Option<IVec2> {
    let style = style_at(grid, layout, params, grid.index(p));
    if style.is_organic() {
        return can_pave(grid, layout, params, p).then_some(p);
    }
    let r = (style.grid_spacing as i32 / 2).max(1);
    grid.window(p, r)
        .filter(|q| can_pave(grid, layout, params, *q))
        .min_by_key(|q| {
            let d = (*q - p).abs();
            d.x + d.y
        })
}

/// Connectors wander the network and propose a shortcut where the network
/// is too roundabout: they plan in parallel, then commit in id order (see
/// [`crate::sim::parallel`]).
pub fn run_connectors(
    mut grid: ResMut<PatchGrid>,
    network: Res<PrimaryNetwork>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    mut stats: ResMut<CityStats>,
    mut journal: ResMut<CommitJournal>,
    options: Res<TickOptions>,
    threads: Option<Res<SimThreads>>,
    mut profile: ResMut<TickProfile>,
    mut workspaces: Local<Vec<[SearchScratch; 2]>>,
    mut written: Local<Written>,
    mut adaptive: Local<Adaptive>,
    mut agents: Query<(&AgentId, &mut Position, &mut AgentRng, &mut Connector)>,
) {
    let mut order: Vec<_> = agents.iter_mut().collect();
    order.sort_unstable_by_key(|(id, ..)| **id);
    let starts: Vec<(IVec2, ChaCha8Rng, Connector)> = order
        .iter()
        .map(|(_, p, r, c)| (p.0, r.0.clone(), **c))
        .collect();
    let started = std::time::Instant::now();
    let plans = plan_all(
        &starts,
        adaptive.threads(thread_count(threads.map(|t| t.0))),
        ROAD_AGENTS_IN_PARALLEL,
        &mut workspaces,
        Default::default,
        |(pos, rng, con), scratch| {
            plan_connector(
                &grid,
                &params,
                &layout,
                &network,
                *pos,
                rng.clone(),
                *con,
                scratch,
            )
        },
    );
    let mut planned = Planned::new(plans, Phase::Connectors, started, &mut profile);
    written.clear();
    for (k, (_, mut pos, mut rng, mut connector)) in order.into_iter().enumerate() {
        let stale =
            |p: &ConnectorPlan| written.near(p.window, 0) || (p.read_newest && written.roads_added);
        let plan = planned
            .take(k, options.replan_every_agent, stale)
            .unwrap_or_else(|| {
                let (p, r, con) = &starts[k];
                plan_connector(
                    &grid,
                    &params,
                    &layout,
                    &network,
                    *p,
                    r.clone(),
                    *con,
                    &mut workspaces[0],
                )
            });
        pos.0 = plan.pos;
        rng.0 = plan.rng;
        *connector = plan.connector;
        match plan.outcome {
            None | Some(Ok(None)) => {}
            Some(Ok(Some((path, joins)))) => {
                let segment = Segment {
                    builder: AgentKind::Connector,
                    agent_at: plan.pos,
                    patches: &path,
                    joins: &joins,
                };
                lay_segment(
                    &mut grid,
                    &layout,
                    &params,
                    &mut stats,
                    &mut journal,
                    &mut written,
                    clock.tick,
                    &segment,
                );
                stats.connector_segments = stats.connector_segments.saturating_add(1);
            }
            Some(Err(why)) => {
                stats.connector_rejections[why as usize] =
                    stats.connector_rejections[why as usize].saturating_add(1);
            }
        }
    }
    planned.finish(&mut profile, &mut adaptive);
}

/// A connector's plan: where it wandered, its stream and state after, and
/// the outcome of its proposal (`None`: it proposed nothing this tick).
#[derive(Clone)]
struct ConnectorPlan {
    pos: IVec2,
    rng: ChaCha8Rng,
    connector: Connector,
    outcome: Option<Result<Option<(Vec<IVec2>, [IVec2; 2])>, Rejection>>,
    /// Every road or building patch the plan read lies in this window.
    window: (IVec2, IVec2),
    /// Whether it read the end of the road list (moving to the newest roads).
    read_newest: bool,
}

/// A connector's step, planned on `grid` as it stands.
#[allow(clippy::too_many_arguments)]
fn plan_connector(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    network: &PrimaryNetwork,
    mut pos: IVec2,
    mut rng: ChaCha8Rng,
    mut connector: Connector,
    scratch: &mut [SearchScratch; 2],
) -> ConnectorPlan {
    let start = pos;
    let mut read_newest = false;
    let restless = params.connector_restless_misses;
    if restless > 0 && connector.misses >= restless && !grid.road_patches.is_empty() {
        pos = newest_road(grid, params.connector_newest_share, &mut rng);
        connector.misses = 0;
        read_newest = true;
    }
    if !grid.is_road_at(pos) {
        let window = (pos.min(start), pos.max(start));
        if params.strays_return_to_seeds {
            pos = layout.spawn_points[rng.random_range(0..layout.spawn_points.len())];
        }
        return ConnectorPlan {
            pos,
            rng,
            connector,
            outcome: None,
            window,
            read_newest,
        };
    }
    let (mut lo, mut hi) = (pos.min(start), pos.max(start));
    for _ in 0..params.connector_steps {
        pos = wander_road(grid, pos, &mut rng);
        (lo, hi) = (lo.min(pos), hi.max(pos));
        // Dead ends are where the network most needs another way out.
        if params.connectors_stop_at_dead_ends && grid.road_neighbours(pos) == 1 {
            break;
        }
    }
    // The network search, the segment search and the checks all stay this
    // close to where the connector stands.
    let reach = connector_reach(params)
        .max(params.max_segment_length + 1)
        .max(params.connector_radius) as i32;
    let margin = reach + 2 + params.min_intersection_spacing as i32 + layout.density_radius;
    let window = (lo - IVec2::splat(margin), hi + IVec2::splat(margin));
    let outcome = sample_road(grid, params, pos, &mut rng)
        .map(|target| propose_connection(grid, layout, params, network, scratch, pos, target));
    match &outcome {
        Some(Ok(None) | Err(_)) => connector.misses = connector.misses.saturating_add(1),
        Some(Ok(Some(_))) => connector.misses = 0,
        None => {}
    }
    ConnectorPlan {
        pos,
        rng,
        connector,
        outcome,
        window,
        read_newest,
    }
}

/// How far (network steps) a connector's search of the network reaches.
fn connector_reach(params: &SimParams) -> u32 {
    let farthest = (2 * params.connector_radius).max(params.max_segment_length + 1);
    (params.connector_k * farthest as f32)
        .ceil()
        .min(params.connector_search_cap as f32) as u32
}

/// A random road patch among the most recently laid: the growing edge of
/// the city, where open land still leaves room for new links.
fn newest_road(grid: &PatchGrid, share: f32, rng: &mut impl Rng) -> IVec2 {
    let n = grid.road_patches.len();
    let recent = ((n as f64 * share as f64) as usize).clamp(1, n);
    let i = grid.road_patches[n - 1 - rng.random_range(0..recent)];
    grid.position(i as usize)
}

/// One step along the road network to a random road neighbour.
fn wander_road(grid: &PatchGrid, pos: IVec2, rng: &mut impl Rng) -> IVec2 {
    let mut options = [IVec2::ZERO; 4];
    let mut n = 0;
    for d in ORTHOGONAL {
        if grid.is_road_at(pos + d) {
            options[n] = pos + d;
            n += 1;
        }
    }
    if n == 0 {
        pos
    } else {
        options[rng.random_range(0..n)]
    }
}

/// A random road patch within the connector radius, a few patches away at least.
fn sample_road(
    grid: &PatchGrid,
    params: &SimParams,
    pos: IVec2,
    rng: &mut impl Rng,
) -> Option<IVec2> {
    let r = params.connector_radius as i32;
    for _ in 0..8 {
        let d = IVec2::new(rng.random_range(-r..=r), rng.random_range(-r..=r));
        let q = pos + d;
        if d.length_squared() <= r * r && d.x.abs() + d.y.abs() >= 3 && grid.is_road_at(q) {
            return Some(q);
        }
    }
    None
}

/// Tests whether `from` reaches `to` well over the network; if not, proposes a segment.
///
/// The segment heads for `to` but may join the first road it meets, as long
/// as that road too is poorly connected to `from` (unreachable within the
/// radius, or more than k times its Manhattan distance away over the network).
/// `Ok(None)`: the network is good enough. `Ok(Some(path))`: a segment passed the tests.
fn propose_connection(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &SimParams,
    primaries: &PrimaryNetwork,
    scratch: &mut [SearchScratch; 2],
    from: IVec2,
    to: IVec2,
) -> Result<Option<(Vec<IVec2>, [IVec2; 2])>, Rejection> {
    // A connector standing on a street's slanting bridge builds nowhere: no
    // street leaves a deck sideways over water it cannot cross along x or y.
    let fi = grid.index(from);
    if params.slanting_street_bridges
        && grid.water[fi]
        && grid.road[fi] == RoadClass::Tertiary
        && !bridgeable(grid, from, params.max_bridge_length)
    {
        return Ok(None);
    }
    let k = params.connector_k;
    let [network, search_scratch] = scratch;
    // Any network path of length L stays within L of `from`, so searching
    // k times the farthest Manhattan distance of any patch asked about (a
    // target within the radius, or a join the segment search reaches, at
    // most a segment plus one away) decides "too far out of the way"
    // exactly, up to the cap that bounds the work.
    let reach = connector_reach(params);
    network_distances(grid, network, from, reach as i32, reach);
    let spacing = params.min_intersection_spacing as i32;
    let poorly_connected = |q: IVec2| {
        let m = (q - from).abs();
        let manhattan = (m.x + m.y) as f32;
        manhattan >= 2.0
            && network.reached(q).is_none_or(|d| d as f32 > k * manhattan)
            && (spacing == 0 || !intersection_near(grid, q, spacing))
            && (!grid.is_primary_at(q) || primary_join_ok(grid, layout, params, primaries, q))
    };
    if !poorly_connected(to) {
        return Ok(None);
    }
    // The first step, off the connector's own road patch, keeps the grade
    // like every other step of the segment (measured against `from`).
    let surface = |p: IVec2| grid.surface(grid.index(p), layout.water_level);
    let starts: Vec<IVec2> = ORTHOGONAL
        .iter()
        .map(|d| from + *d)
        .filter(|q| {
            pave_cost(grid, layout, params, *q).is_some()
                && grade_percent(surface(*q) - surface(from), 1) <= params.max_road_grade
        })
        .collect();
    if starts.is_empty() {
        return Err(Rejection::NoPath);
    }
    let search = road_search(grid, layout, params);
    let goal = RoadGoal::Toward {
        target: to,
        accept: &poorly_connected,
    };
    let (path, join) = search.find(search_scratch, &starts, Some(from), goal)?;
    check_segment(grid, layout, params, primaries, &path, from, &[from, join])?;
    Ok(Some((path, [from, join])))
}
