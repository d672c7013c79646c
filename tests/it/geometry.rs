//! The 3D view's plain geometry: blocks per plot, strips per road patch,
//! heights from density, and chunk dirt marks that follow the simulation.

use sprawl::scene::geometry::{all_chunks, building_height, chunk_mesh, terrain_mesh};
use sprawl::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid};

use crate::common::{grow, small_level};

#[test]
fn every_plot_is_one_block_and_every_road_patch_one_strip() {
    let app = grow(&small_level(), 800);
    let grid = app.world().resource::<PatchGrid>();
    let chunks = all_chunks(grid, 24, 10.0);
    let triangles: usize = chunks.iter().map(|(_, m)| m.triangles()).sum();
    let standing = grid
        .plots
        .iter()
        .filter(|p| p.land_use != LandUse::Empty)
        .count();
    let roads = grid.road_patches.len();
    // A block is 5 faces (no floor) of 2 triangles; a road strip is one quad.
    assert_eq!(triangles, standing * 10 + roads * 2);
    let (cw, ch) = grid.chunk_counts();
    assert_eq!(chunks.len() as u32, cw * ch);
    assert_eq!(cw, 128u32.div_ceil(CHUNK_SIDE));
}

#[test]
fn denser_buildings_stand_taller() {
    assert!(building_height(1) < building_height(2));
    assert!(building_height(24) > 8.0 * building_height(1));
}

#[test]
fn growth_marks_only_the_chunks_it_touches() {
    let level = small_level();
    let mut app = grow(&level, 200);
    let first = app
        .world_mut()
        .resource_mut::<PatchGrid>()
        .take_dirty_chunks();
    assert!(!first.is_empty(), "growth marked chunks");
    assert!(
        app.world_mut()
            .resource_mut::<PatchGrid>()
            .take_dirty_chunks()
            .is_empty()
    );
    sprawl::sim::step(&mut app, 1);
    let next = app
        .world_mut()
        .resource_mut::<PatchGrid>()
        .take_dirty_chunks();
    let (cw, ch) = app.world().resource::<PatchGrid>().chunk_counts();
    assert!(
        next.len() < (cw * ch) as usize,
        "one tick dirties few chunks: {}",
        next.len()
    );
}

#[test]
fn terrain_mesh_covers_the_map() {
    let app = grow(&small_level(), 1);
    let grid = app.world().resource::<PatchGrid>();
    let mesh = terrain_mesh(grid, 40.0, 10.0, 1);
    assert_eq!(mesh.positions.len(), 129 * 129);
    assert_eq!(mesh.triangles(), 128 * 128 * 2);
    let coarse = terrain_mesh(grid, 40.0, 10.0, 3);
    assert!(coarse.positions.len() < mesh.positions.len() / 8);
    let chunk = chunk_mesh(grid, (0, 0), 24, 10.0);
    assert!(
        chunk.positions.len() == chunk.normals.len() && chunk.normals.len() == chunk.colors.len()
    );
}
