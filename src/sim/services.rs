//! Walking distances along the roads to the nearest park and the nearest
//! school: what the park and civic planners ([`crate::sim::planners`]) read
//! to see which homes they serve, and what `metrics.json` counts residents
//! by.
//!
//! Each is a field of shortest walks over the road patches (4-connected, a
//! step of one patch, 10 m, on any class of road), from the road patches
//! beside a park or a school, up to the walking limit (`park_walk_m`,
//! `school_walk_m`). It is kept up to date exactly, as the accessibility
//! field is ([`crate::sim::access`]): from the road changes, and from the
//! road patches beside a park or school when one is laid out.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use bevy::math::IVec2;
use bevy::prelude::*;

use crate::sim::access::{UNREACHED, apply_field_changes, nearest_through_streets, relax_field};
use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid};
use crate::sim::params::SimParams;
use crate::sim::units::METRES_PER_PATCH;

/// A service homes walk to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Service {
    /// A park.
    Park,
    /// A school (a civic building other than the town hall).
    School,
}

/// Shortest walks, in patch steps, from every road patch to the nearest
/// road patch beside the service, up to the walking limit.
#[derive(Clone, Debug, Default)]
pub struct WalkField {
    /// Steps from each road patch ([`UNREACHED`] off the roads or beyond
    /// the limit); empty until first built.
    pub steps: Vec<u32>,
    /// Road patches laid or taken up, and road patches beside a newly laid
    /// out park or school, since the field was last brought up to date.
    pub changes: Vec<u32>,
    /// The limit (steps) the field was built for.
    cap: u32,
}

impl Service {
    /// The walking limit, in patch steps.
    pub fn cap(self, params: &SimParams) -> u32 {
        let m = match self {
            Service::Park => params.park_walk_m,
            Service::School => params.school_walk_m,
        };
        (m / METRES_PER_PATCH).round().max(1.0) as u32
    }

    /// Whether patch `i` is land of this service.
    pub fn is_service_land(self, grid: &PatchGrid, i: usize) -> bool {
        match self {
            Service::Park => grid.land_use[i] == LandUse::Park,
            Service::School => {
                grid.land_use[i] == LandUse::Civic && grid.plot_id[i] != grid.town_hall
            }
        }
    }

    /// Whether road patch `p` lies beside land of this service (a source).
    pub fn is_source(self, grid: &PatchGrid, p: IVec2) -> bool {
        grid.is_road_at(p)
            && ORTHOGONAL.iter().any(|&d| {
                grid.try_index(p + d)
                    .is_some_and(|j| self.is_service_land(grid, j))
            })
    }

    fn field(self, grid: &PatchGrid) -> &WalkField {
        match self {
            Service::Park => &grid.park_walk,
            Service::School => &grid.school_walk,
        }
    }

    fn field_mut(self, grid: &mut PatchGrid) -> &mut WalkField {
        match self {
            Service::Park => &mut grid.park_walk,
            Service::School => &mut grid.school_walk,
        }
    }
}

fn walk_cost(grid: &PatchGrid, i: usize) -> Option<u32> {
    grid.is_road(i).then_some(1)
}

/// Brings both walking fields up to date (see the module docs).
pub fn update_walks(mut grid: ResMut<PatchGrid>, params: Res<SimParams>) {
    refresh(&mut grid, &params);
}

/// [`update_walks`] for callers outside the schedule (loading, planners).
pub fn refresh(grid: &mut PatchGrid, params: &SimParams) {
    for service in [Service::Park, Service::School] {
        let cap = service.cap(params);
        let mut field = std::mem::take(service.field_mut(grid));
        if field.steps.len() != grid.len() || field.cap != cap {
            field.steps = build(grid, service, cap);
            field.changes.clear();
            field.cap = cap;
        } else if !field.changes.is_empty() {
            let mut changes = std::mem::take(&mut field.changes);
            changes.sort_unstable();
            changes.dedup();
            apply_field_changes(
                grid,
                &mut field.steps,
                &changes,
                &|i| walk_cost(grid, i),
                &|p| service.is_source(grid, p),
                cap,
            );
        }
        *service.field_mut(grid) = field;
    }
}

/// A walking field built anew: a Dijkstra from every source road patch.
pub fn build(grid: &PatchGrid, service: Service, cap: u32) -> Vec<u32> {
    let mut steps = vec![UNREACHED; grid.len()];
    let mut heap = BinaryHeap::new();
    for &i in &grid.road_patches {
        let i = i as usize;
        if service.is_source(grid, grid.position(i)) {
            steps[i] = 0;
            heap.push(Reverse((0, i as u32)));
        }
    }
    relax_field(grid, &mut steps, &mut heap, &|i| walk_cost(grid, i), cap);
    steps
}

/// Notes that the land beside these patches became land of `service`: the
/// road patches next to them become sources.
pub fn note_service_land(grid: &mut PatchGrid, service: Service, patches: &[usize]) {
    let mut roads = Vec::new();
    for &i in patches {
        let p = grid.position(i);
        for d in ORTHOGONAL {
            if let Some(j) = grid.try_index(p + d)
                && grid.is_road(j)
            {
                roads.push(j as u32);
            }
        }
    }
    service.field_mut(grid).changes.extend(roads);
}

/// The walk, in metres, from patch `p` to the nearest `service` along the
/// streets (the way to the first street counted as the crow flies, in
/// patch steps); `None` beyond the walking limit. Reads `steps` (the
/// grid's own field, or one [`build`] made).
pub fn walk_from(grid: &PatchGrid, steps: &[u32], p: IVec2, params: &SimParams) -> Option<f32> {
    let i = grid.index(p);
    let roam = params.developer_roam_distance as i32 + 1;
    let radius = (grid.road_distance[i] as i32 + 1).min(roam);
    let t = nearest_through_streets(grid, steps, 1, p, radius);
    (t != UNREACHED).then_some(t as f32 * METRES_PER_PATCH)
}

/// Whether patch `p` is within `service`'s walking limit on the grid's own field.
pub fn served(grid: &PatchGrid, service: Service, p: IVec2, params: &SimParams) -> bool {
    let limit = service.cap(params) as f32 * METRES_PER_PATCH;
    walk_from(grid, &service.field(grid).steps, p, params).is_some_and(|m| m <= limit)
}
