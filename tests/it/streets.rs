//! The street graph: hand-made rasters whose graphs are known, and the
//! incremental graph of a growing city against a full rebuild.

use bevy::math::{IVec2, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sprawl::sim::grid::{PatchGrid, RoadClass};
use sprawl::sim::roads::remove_road;
use sprawl::sim::setup::CityLayout;
use sprawl::sim::step;
use sprawl::sim::streets::{StreetGraph, refresh};

use crate::common::{grow, small_level};

/// A grid whose roads are the `#` of `rows` (the first row is the top, y
/// highest), on a margin of two empty patches.
pub fn raster(rows: &[&str]) -> PatchGrid {
    let h = rows.len() as u32 + 4;
    let w = rows.iter().map(|r| r.len()).max().unwrap_or(0) as u32 + 4;
    let mut grid = PatchGrid::new(w.max(8), h.max(8));
    for (r, row) in rows.iter().enumerate() {
        let y = rows.len() as i32 - 1 - r as i32 + 2;
        for (x, c) in row.chars().enumerate() {
            if c == '#' {
                let i = grid.index(IVec2::new(x as i32 + 2, y));
                grid.road[i] = RoadClass::Tertiary;
                grid.road_patches.push(i as u32);
            }
        }
    }
    grid
}

/// Streets at each node, sorted.
fn degrees(g: &StreetGraph) -> Vec<usize> {
    let mut d: Vec<usize> = g.nodes().map(|(k, _)| g.streets_at(k)).collect();
    d.sort_unstable();
    d
}

fn lengths(g: &StreetGraph) -> Vec<f32> {
    let mut l: Vec<f32> = g.edges().map(|(_, e)| e.length).collect();
    l.sort_by(f32::total_cmp);
    l
}

#[test]
fn a_plus_sign_is_one_junction_and_four_dead_ends() {
    let g = StreetGraph::build(&raster(&[
        "...#...", "...#...", "...#...", "#######", "...#...", "...#...", "...#...",
    ]));
    assert_eq!(degrees(&g), vec![1, 1, 1, 1, 4]);
    assert_eq!(g.edge_count(), 4);
    for l in lengths(&g) {
        assert!((l - 30.0).abs() < 1e-3, "{l}");
    }
}

#[test]
fn a_square_of_pavement_is_one_node() {
    // The 2x2 square in the middle is one node at its centre.
    let g = StreetGraph::build(&raster(&[
        "...#....", "...#....", "...#....", "...##...", "########", "...#....", "...#....",
        "...#....",
    ]));
    let junctions: Vec<_> = g.nodes().filter(|(k, _)| g.streets_at(*k) >= 3).collect();
    assert_eq!(junctions.len(), 1, "{:?}", g.canonical().nodes);
    assert_eq!(g.streets_at(junctions[0].0), 4);
    assert_eq!(degrees(&g).iter().filter(|d| **d == 1).count(), 4);
}

#[test]
fn a_band_two_patches_wide_runs_along_its_centreline() {
    let g = StreetGraph::build(&raster(&["##########", "##########"]));
    // One street from end to end, on the line between the two rows.
    assert_eq!(g.edge_count(), 1);
    let (_, e) = g.edges().next().unwrap();
    for p in &e.points {
        assert!((p.y - 30.0).abs() < 1e-3, "{p}");
    }
    assert!((e.length - 80.0).abs() < 1e-3, "{}", e.length);
}

#[test]
fn a_band_that_jogs_by_a_patch_stays_one_street() {
    // Two 2x2 squares a knight's move apart share no patch; the street
    // still runs through.
    let g = StreetGraph::build(&raster(&["......######", "....####....", "######......"]));
    assert_eq!(degrees(&g), vec![1, 1], "{:?}", g.canonical());
    assert_eq!(g.edge_count(), 1);
}

#[test]
fn a_grid_of_three_by_three_blocks() {
    let line = "#############";
    let cross = "#...#...#...#";
    let rows = [
        line, cross, cross, cross, line, cross, cross, cross, line, cross, cross, cross, line,
    ];
    let g = StreetGraph::build(&raster(&rows));
    // 16 crossings; the four corners carry two streets and are no nodes.
    assert_eq!(g.node_count(), 12);
    assert_eq!(g.edge_count(), 20);
    let d = degrees(&g);
    assert_eq!(d.iter().filter(|x| **x == 3).count(), 8);
    assert_eq!(d.iter().filter(|x| **x == 4).count(), 4);
    // The 16 straight edges between crossings are 40 m; the 4 round the
    // corners keep their corner, with a kerb cut of one diagonal step.
    let l = lengths(&g);
    assert_eq!(l.iter().filter(|l| (**l - 40.0).abs() < 1e-3).count(), 16);
    let corner = 60.0 + 200f32.sqrt();
    assert!(
        l.iter().rev().take(4).all(|l| (*l - corner).abs() < 1e-3),
        "{l:?}"
    );
    let corners = g.edges().filter(|(_, e)| e.points.len() == 4).count();
    assert_eq!(corners, 4);
}

#[test]
fn a_staircase_becomes_a_straight_diagonal() {
    for (run, rise) in [(1, 1), (2, 1), (3, 1)] {
        // A staircase of `run` steps along x for each step along y.
        let mut cells = Vec::new();
        let (mut x, mut y) = (0i32, 0i32);
        cells.push((x, y));
        for _ in 0..8 {
            for _ in 0..run {
                x += 1;
                cells.push((x, y));
            }
            for _ in 0..rise {
                y += 1;
                cells.push((x, y));
            }
        }
        let mut grid = PatchGrid::new(40, 20);
        for (cx, cy) in &cells {
            let i = grid.index(IVec2::new(cx + 2, cy + 2));
            grid.road[i] = RoadClass::Tertiary;
            grid.road_patches.push(i as u32);
        }
        let g = StreetGraph::build(&grid);
        assert_eq!(g.edge_count(), 1, "{run}:{rise}");
        let (_, e) = g.edges().next().unwrap();
        let straight = e.straight();
        println!(
            "staircase {run}:{rise}: {} points, length {:.1} m, straight {straight:.1} m, 8-connected chain {:.1} m, 4-connected {} m",
            e.points.len(),
            e.length,
            e.chain_length,
            (cells.len() - 1) * 10
        );
        assert!(e.length >= straight - 1e-3 && e.length <= e.chain_length + 1e-3);
        // Straightened: within 2 % of the straight line.
        assert!(e.length <= straight * 1.02, "{run}:{rise}: {}", e.length);
        if run == 1 {
            assert_eq!(e.points.len(), 2);
            assert!((e.chain_length - straight).abs() < 1e-3);
        } else {
            assert!(e.length >= 0.92 * e.chain_length, "{run}:{rise}");
        }
    }
}

#[test]
fn a_loop_with_a_dead_end_spur() {
    let g = StreetGraph::build(&raster(&[
        "...#...", "...#...", "...#...", "#######", "#.....#", "#.....#", "#.....#", "#######",
    ]));
    // The junction carries the loop twice and the spur once.
    assert_eq!(degrees(&g), vec![1, 3]);
    assert_eq!(g.edge_count(), 2);
    // A ring alone gets one node, carrying the ring as a loop.
    let ring = StreetGraph::build(&raster(&["#####", "#...#", "#...#", "#####"]));
    assert_eq!(degrees(&ring), vec![2]);
    assert_eq!(ring.edge_count(), 1);
}

/// Edge lengths lie between the straight distance and the 8-connected
/// chain, and come to 0.92 to 1.0 of the chains' total.
fn check_lengths(g: &StreetGraph) -> f64 {
    let (mut total, mut chains) = (0f64, 0f64);
    for (_, e) in g.edges() {
        assert!(
            e.length >= e.straight() - 1e-2 && e.length <= e.chain_length + 1e-2,
            "edge {} m, straight {}, chain {}",
            e.length,
            e.straight(),
            e.chain_length
        );
        total += e.length as f64;
        chains += e.chain_length as f64;
    }
    total / chains
}

#[test]
fn the_incremental_graph_equals_a_rebuild_as_the_city_grows_and_loses_roads() {
    let mut level = small_level();
    level.size = (160, 160);
    level.city_seeds = vec![(80, 80)];
    let mut app = grow(&level, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut removed = 0;
    for round in 0..10 {
        step(&mut app, 300);
        // The overseer demolishes a few roads now and then.
        if round % 3 == 1 {
            let world = app.world_mut();
            let layout: CityLayout = world.resource::<CityLayout>().clone();
            let mut grid = world.resource_mut::<sprawl::sim::grid::PatchGrid>();
            // Streets only: a primary's band goes with its road.
            let streets: Vec<u32> = grid
                .road_patches
                .iter()
                .copied()
                .filter(|i| grid.road[*i as usize] == sprawl::sim::grid::RoadClass::Tertiary)
                .collect();
            for _ in 0..12 {
                let k = rng.random_range(0..streets.len());
                let p = grid.position(streets[k] as usize);
                removed += remove_road(&mut grid, &layout, p) as u32;
            }
            // The stamps and counts removal left equal those of the roads that remain.
            let mut fresh = grid.clone();
            fresh.rebuild_derived(
                layout.stamp_radius,
                layout.density_radius,
                std::iter::empty(),
            );
            assert_eq!(fresh.road_distance, grid.road_distance);
            assert_eq!(fresh.road_count, grid.road_count);
        }
        refresh(app.world_mut());
        let world = app.world();
        let graph = world.resource::<StreetGraph>();
        let rebuilt = StreetGraph::build_with(
            world.resource::<PatchGrid>(),
            world.resource::<sprawl::sim::primaries::PrimaryNetwork>(),
        );
        assert_eq!(
            graph.canonical(),
            rebuilt.canonical(),
            "after {} ticks",
            (round + 1) * 300
        );
        let grid = world.resource::<PatchGrid>();
        assert_eq!(
            sprawl::sim::city_metrics::measure(grid, graph, &Default::default(), 0),
            sprawl::sim::city_metrics::measure(grid, &rebuilt, &Default::default(), 0),
            "the figures do not depend on the order of updates"
        );
        let share = check_lengths(graph);
        println!(
            "tick {}: {} nodes, {} edges, {} updates, length / 8-connected chains {share:.3}",
            (round + 1) * 300,
            graph.node_count(),
            graph.edge_count(),
            graph.updates
        );
        assert!((0.92..=1.0).contains(&share), "{share}");
        assert!(graph.updates > 0 && graph.rebuilds == 1);
    }
    assert!(removed >= 30, "{removed}");
}

#[test]
fn points_are_metres_on_patch_centres() {
    let g = StreetGraph::build(&raster(&["###"]));
    let (_, e) = g.edges().next().unwrap();
    assert_eq!(e.points, vec![Vec2::new(25.0, 25.0), Vec2::new(45.0, 25.0)]);
}
