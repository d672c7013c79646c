//! Whole-map measurements of a grown city: road network shape (components,
//! loops, dead ends, grid alignment) and where each land use sits.
//!
//! These scan every patch, so they are for tests, reports and the end of a
//! CLI run, never for the per-tick rule sets.

use std::collections::VecDeque;

use bevy::math::IVec2;

use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid};
use crate::sim::params::RoadStyle;

/// Shape of the road network, as a graph of road patches joined orthogonally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetworkShape {
    /// Road patches.
    pub patches: u32,
    /// Orthogonal adjacencies between road patches.
    pub links: u32,
    /// Connected pieces of the network.
    pub components: u32,
    /// Loops: the areas of non-road land (8-connected, water included) that
    /// roads enclose, away from the map's edge. On a raster this equals the
    /// cycle rank less the 2x2 squares of pavement.
    pub loops: u32,
    /// Cycle rank of the patch graph: links - patches + components.
    pub cycle_rank: u32,
    /// 2x2 squares made entirely of road patches (each closes a cycle but encloses nothing).
    pub road_squares: u32,
    /// Road patches with exactly one road neighbour.
    pub dead_ends: u32,
    /// Road patches with three or four road neighbours.
    pub intersections: u32,
}

/// Measures the road network.
pub fn network_shape(grid: &PatchGrid) -> NetworkShape {
    let mut seen = vec![false; grid.len()];
    let (mut patches, mut links, mut components, mut dead_ends, mut intersections) =
        (0, 0, 0, 0, 0);
    let mut road_squares = 0;
    for i in 0..grid.len() {
        if !grid.is_road(i) {
            continue;
        }
        patches += 1;
        let p = grid.position(i);
        let n = grid.road_neighbours(p);
        // Count each link once, from its left or lower end.
        links += [IVec2::X, IVec2::Y]
            .iter()
            .filter(|d| grid.is_road_at(p + **d))
            .count() as u32;
        if [IVec2::X, IVec2::Y, IVec2::ONE]
            .iter()
            .all(|d| grid.is_road_at(p + *d))
        {
            road_squares += 1;
        }
        match n {
            1 => dead_ends += 1,
            3 | 4 => intersections += 1,
            _ => {}
        }
        if !seen[i] {
            components += 1;
            flood(grid, i, &mut seen);
        }
    }
    NetworkShape {
        patches,
        links,
        components,
        loops: enclosed_areas(grid),
        cycle_rank: (links + components).saturating_sub(patches),
        road_squares,
        dead_ends,
        intersections,
    }
}

/// Areas of non-road land that roads enclose: 8-connected components of
/// non-road patches that do not reach the map's edge (off the map counts as
/// open land, so an area closed by roads and the edge is not enclosed).
pub fn enclosed_areas(grid: &PatchGrid) -> u32 {
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let mut seen = vec![false; grid.len()];
    let fill = |start: usize, seen: &mut [bool]| {
        let mut queue = VecDeque::from([start]);
        seen[start] = true;
        while let Some(i) = queue.pop_front() {
            let p = grid.position(i);
            for d in crate::sim::grid::NEIGHBOURS_8 {
                if let Some(j) = grid.try_index(p + d)
                    && !grid.is_road(j)
                    && !seen[j]
                {
                    seen[j] = true;
                    queue.push_back(j);
                }
            }
        }
    };
    for i in 0..grid.len() {
        let p = grid.position(i);
        let edge = p.x == 0 || p.y == 0 || p.x == w - 1 || p.y == h - 1;
        if edge && !grid.is_road(i) && !seen[i] {
            fill(i, &mut seen);
        }
    }
    let mut enclosed = 0;
    for i in 0..grid.len() {
        if !grid.is_road(i) && !seen[i] {
            enclosed += 1;
            fill(i, &mut seen);
        }
    }
    enclosed
}

fn flood(grid: &PatchGrid, start: usize, seen: &mut [bool]) {
    let mut queue = VecDeque::from([start]);
    seen[start] = true;
    while let Some(i) = queue.pop_front() {
        let p = grid.position(i);
        for d in ORTHOGONAL {
            if let Some(j) = grid.try_index(p + d)
                && grid.is_road(j)
                && !seen[j]
            {
                seen[j] = true;
                queue.push_back(j);
            }
        }
    }
}

/// Fraction of road patches that lie off the grid lines of `style` (origin `origin`).
pub fn off_grid_fraction(grid: &PatchGrid, style: &RoadStyle, origin: IVec2) -> f32 {
    let mut roads = 0u32;
    let mut off = 0u32;
    for i in 0..grid.len() {
        // Streets: a primary's band runs beside its grid line, by design.
        if grid.road[i] == crate::sim::grid::RoadClass::Tertiary {
            roads += 1;
            let r = grid.position(i) - origin;
            if style.grid_offset(r.x, r.y) != 0 {
                off += 1;
            }
        }
    }
    off as f32 / roads.max(1) as f32
}

/// Mean road distance and mean road density (fraction) of the patches of one land use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UseSiting {
    /// Built patches of this use.
    pub patches: u32,
    /// Mean distance to the nearest road, patches.
    pub mean_road_distance: f32,
    /// Mean fraction of road patches in the density window.
    pub mean_road_density: f32,
}

/// Where the patches of `kind` sit relative to the roads.
pub fn siting(grid: &PatchGrid, kind: LandUse, density_radius: i32) -> UseSiting {
    let cells = ((2 * density_radius + 1) * (2 * density_radius + 1)) as f32;
    let (mut n, mut dist, mut dens) = (0u32, 0f64, 0f64);
    for i in 0..grid.len() {
        if grid.land_use[i] == kind {
            n += 1;
            dist += grid.road_access(i) as f64;
            dens += grid.road_count[i] as f64 / cells as f64;
        }
    }
    let d = n.max(1) as f64;
    UseSiting {
        patches: n,
        mean_road_distance: (dist / d) as f32,
        mean_road_density: (dens / d) as f32,
    }
}
