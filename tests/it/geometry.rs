//! The 3D view's plain geometry: blocks per plot, ribbons per street,
//! heights from density, and chunk dirt marks that follow the simulation.

use bevy::math::IVec2;
use sprawl::scene::buildings::plot_footprint;
use sprawl::scene::geometry::{Detail, all_chunks, building_height, chunk_mesh, terrain_mesh};
use sprawl::scene::streets::RoadBuffer;
use sprawl::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid};
use sprawl::sim::streets::StreetGraph;

use crate::common::{grow, small_level};

#[test]
fn every_plot_is_one_block_at_far_detail_and_the_streets_are_ribbons() {
    let mut app = grow(&small_level(), 800);
    sprawl::sim::streets::refresh(app.world_mut());
    let grid = app.world().resource::<PatchGrid>();
    let graph = app.world().resource::<StreetGraph>();
    let chunks = all_chunks(
        grid,
        graph,
        sprawl::scene::geometry::Look::near(24, 10.0, 0),
    );
    // At far detail (what distant chunks draw) each building is one block:
    // 5 faces (no floor) of 2 triangles; a patch of open ground (park,
    // cemetery) one quad. A building the road buffer leaves too little
    // room is not drawn (counted below).
    let (mut buildings, mut ribbons, mut standing, mut dropped) = (0, 0, 0, 0);
    let (cw, ch) = grid.chunk_counts();
    for cy in 0..ch {
        for cx in 0..cw {
            let (lo, hi) = sprawl::scene::geometry::chunk_rect(grid, (cx, cy));
            let parts = sprawl::scene::geometry::rect_parts(
                grid,
                graph,
                lo,
                hi,
                sprawl::scene::geometry::Look::near(24, 10.0, 0).at(Detail::Far),
            );
            buildings += parts.buildings.iter().map(|m| m.triangles()).sum::<usize>();
            ribbons += parts.roads.iter().map(|m| m.triangles()).sum::<usize>();
            let buffer = RoadBuffer::near(
                graph,
                grid,
                lo - IVec2::splat(sprawl::scene::streets::PLOT_REACH),
                hi + IVec2::splat(sprawl::scene::streets::PLOT_REACH),
            );
            for plot in grid.plots.iter().filter(|p| {
                p.land_use != LandUse::Empty
                    && !p.land_use.is_open()
                    && p.first_patch().cmpge(lo).all()
                    && p.first_patch().cmplt(hi).all()
            }) {
                standing += 1;
                if plot_footprint(plot, &buffer).is_none() {
                    dropped += 1;
                }
            }
        }
    }
    let open = (0..grid.len())
        .filter(|&i| grid.land_use[i].is_open())
        .count();
    assert!(open > 0, "the city has parks");
    println!(
        "{standing} buildings, {dropped} left out by the road buffer; {ribbons} ribbon triangles"
    );
    assert_eq!(buildings, (standing - dropped) * 10 + open * 2);
    assert!(dropped * 50 < standing, "{dropped} of {standing} left out");
    // Every edge of the street graph is drawn, by the chunk of its first node.
    assert!(ribbons > 0);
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
    let chunk = chunk_mesh(
        grid,
        &StreetGraph::build(grid),
        (0, 0),
        sprawl::scene::geometry::Look::near(24, 10.0, 0),
    );
    assert!(
        chunk.positions.len() == chunk.normals.len() && chunk.normals.len() == chunk.colors.len()
    );
}

/// A 24 x 24 grid with one building of each kind and storeys given, on
/// plots of the sizes given, for the building-form tests.
fn street_of_buildings(buildings: &[(IVec2, IVec2, LandUse, u16)]) -> PatchGrid {
    let mut grid = PatchGrid::new(24, 24);
    for &(min, size, land_use, storeys) in buildings {
        grid.plots
            .push(sprawl::sim::grid::Plot::rect(min, size, land_use, 0));
        let id = grid.plots.len() as u32;
        for q in grid.plots[id as usize - 1].patches().collect::<Vec<_>>() {
            let i = grid.index(q);
            grid.land_use[i] = land_use;
            grid.density[i] = storeys;
            grid.plot_id[i] = id;
        }
    }
    grid
}

fn drawn(grid: &PatchGrid, k: usize, detail: Detail) -> sprawl::scene::geometry::MeshData {
    let plot = grid.plots[k];
    let mut mesh = sprawl::scene::geometry::MeshData::default();
    let i = grid.index(plot.min);
    let kind = grid.land_use[i];
    if let Some(footprint) =
        sprawl::scene::buildings::footprint(kind, plot.min, plot.size, &RoadBuffer::default())
    {
        sprawl::scene::buildings::draw(
            &mut mesh,
            grid,
            i,
            plot.min,
            plot.size,
            footprint,
            sprawl::scene::geometry::Look::near(24, 10.0, 0).at(detail),
        );
    }
    mesh
}

/// Triangles whose normal slopes (neither a wall nor a flat roof).
fn sloped_triangles(mesh: &sprawl::scene::geometry::MeshData) -> usize {
    mesh.indices
        .chunks(3)
        .filter(|t| {
            let n = mesh.normals[t[0] as usize][1];
            n > 0.05 && n < 0.99
        })
        .count()
}

#[test]
fn building_forms_follow_use_and_storeys() {
    use sprawl::scene::buildings::{Form, TOWER_MIN_STOREYS, form};
    let r = LandUse::Residential;
    let c = LandUse::Commercial;
    let buildings = [
        (IVec2::new(1, 1), IVec2::new(1, 1), r, 1),
        (IVec2::new(3, 1), IVec2::new(2, 1), r, 2),
        (IVec2::new(6, 1), IVec2::new(2, 2), r, 5),
        (IVec2::new(9, 1), IVec2::new(3, 3), r, 14),
        (IVec2::new(13, 1), IVec2::new(2, 2), c, 2),
        (IVec2::new(16, 1), IVec2::new(2, 2), c, 6),
        (IVec2::new(19, 1), IVec2::new(3, 3), c, 20),
        (IVec2::new(1, 6), IVec2::new(3, 2), r, 1),
    ];
    let grid = street_of_buildings(&buildings);
    let mut lines = Vec::new();
    for (k, &(min, size, kind, storeys)) in buildings.iter().enumerate() {
        let near = drawn(&grid, k, Detail::Near);
        let far = drawn(&grid, k, Detail::Far);
        let f = form(kind, storeys);
        lines.push(format!(
            "{kind:?} {storeys} storeys: {f:?}, {} triangles near, {} far, {} sloped",
            near.triangles(),
            far.triangles(),
            sloped_triangles(&near)
        ));
        // Every vertex stands on the building's own plot.
        for p in &near.positions {
            assert!(
                p[0] >= min.x as f32 && p[0] <= (min.x + size.x) as f32,
                "{lines:?}"
            );
            assert!(
                p[2] >= min.y as f32 && p[2] <= (min.y + size.y) as f32,
                "{lines:?}"
            );
        }
        // Far away a building is its block alone: fewer triangles.
        assert_eq!(far.triangles(), 10);
        assert!(near.triangles() > far.triangles(), "{lines:?}");
        // Low homes are houses with pitched roofs; nothing else slopes.
        if kind == r && storeys <= 2 {
            assert_eq!(f, Form::House);
            assert!(sloped_triangles(&near) >= 4, "{lines:?}");
        } else {
            assert_eq!(sloped_triangles(&near), 0, "{lines:?}");
        }
        // Towers only from TOWER_MIN_STOREYS: their top stands back from the plot's edge.
        let top = near.positions.iter().map(|p| p[1]).fold(f32::MIN, f32::max);
        let top_x: Vec<f32> = near
            .positions
            .iter()
            .filter(|p| p[1] > top - 1e-4)
            .map(|p| p[0])
            .collect();
        let inset = top_x.iter().fold(f32::MAX, |m, x| m.min(x - min.x as f32));
        if storeys >= TOWER_MIN_STOREYS {
            assert_eq!(f, Form::Tower);
            assert!(inset > 0.3, "{lines:?}: the tower's top is inset {inset}");
        } else {
            assert_ne!(f, Form::Tower);
            assert!(inset < 0.3 || f == Form::House, "{lines:?}");
        }
        // The same building draws the same every time.
        assert_eq!(near, drawn(&grid, k, Detail::Near));
    }
    // Seeded variation: the two single-storey houses differ in colour.
    let a = drawn(&grid, 0, Detail::Near);
    let b = drawn(&grid, 7, Detail::Near);
    assert_ne!(
        a.colors[0], b.colors[0],
        "walls vary from building to building"
    );
    println!("{}", lines.join("\n"));
}

#[test]
fn a_far_chunk_draws_fewer_triangles_than_its_near_mesh() {
    let mut app = grow(&small_level(), 1500);
    sprawl::sim::streets::refresh(app.world_mut());
    let grid = app.world().resource::<PatchGrid>();
    let graph = app.world().resource::<StreetGraph>();
    let (cw, ch) = grid.chunk_counts();
    let (mut near_sum, mut far_sum) = (0, 0);
    for cy in 0..ch {
        for cx in 0..cw {
            let near = sprawl::scene::geometry::chunk_mesh(
                grid,
                graph,
                (cx, cy),
                sprawl::scene::geometry::Look::near(24, 10.0, 0).at(Detail::Near),
            );
            let far = sprawl::scene::geometry::chunk_mesh(
                grid,
                graph,
                (cx, cy),
                sprawl::scene::geometry::Look::near(24, 10.0, 0).at(Detail::Far),
            );
            assert!(far.triangles() <= near.triangles());
            near_sum += near.triangles();
            far_sum += far.triangles();
        }
    }
    println!("near {near_sum} triangles, far {far_sum}");
    assert!(far_sum * 2 < near_sum, "near {near_sum}, far {far_sum}");
}

/// Every chunk's parts as the view draws them (both levels of detail, a
/// cache each, `caches`), checked equal to a cold build, trees too;
/// returns (pieces kept, pieces drawn again, chunks whose trees were
/// placed again).
fn cached_rebuild(
    app: &bevy::app::App,
    caches: &mut std::collections::HashMap<(u32, u32), sprawl::scene::cache::ChunkCache>,
    now: u32,
) -> (usize, usize, usize) {
    use sprawl::scene::geometry::{Look, chunk_rect, rect_lods_cached, rect_parts};
    let grid = app.world().resource::<PatchGrid>();
    let graph = app.world().resource::<StreetGraph>();
    let (cw, ch) = grid.chunk_counts();
    let (mut kept, mut drawn, mut replanted) = (0, 0, 0);
    for cy in 0..ch {
        for cx in 0..cw {
            let (lo, hi) = chunk_rect(grid, (cx, cy));
            let look = Look::near(24, 10.0, now);
            let cache = caches.entry((cx, cy)).or_default();
            let built = rect_lods_cached(grid, graph, lo, hi, look, cache);
            replanted += usize::from(built.trees_changed);
            let warm = built.lods;
            // The trees kept or placed again are those placed from nothing.
            assert_eq!(
                cache.trees(),
                sprawl::scene::streets::trees(grid, graph, lo, hi).as_slice(),
                "chunk ({cx}, {cy}) trees"
            );
            for (d, detail) in [Detail::Near, Detail::Far].into_iter().enumerate() {
                let cold = rect_parts(grid, graph, lo, hi, look.at(detail));
                assert_eq!(warm[d].mesh, cold.merged(), "chunk ({cx}, {cy}) {detail:?}");
                // Each part where the cold build has it.
                let mut start = 0;
                for (k, part) in cold.meshes().enumerate() {
                    assert_eq!(
                        warm[d].part_vertices(k),
                        start..start + part.positions.len()
                    );
                    start += part.positions.len();
                    let i = warm[d].index_starts[k];
                    assert_eq!(warm[d].index_starts[k + 1], i + part.indices.len());
                }
                kept += cache.lods[d].hits;
                drawn += cache.lods[d].misses;
            }
        }
    }
    (kept, drawn, replanted)
}

#[test]
fn a_cached_rebuild_draws_only_what_changed_and_matches_a_cold_one() {
    let level = small_level();
    let mut app = grow(&level, 600);
    sprawl::sim::streets::refresh(app.world_mut());
    let mut caches = Default::default();
    let (_, first, planted) = cached_rebuild(&app, &mut caches, 600);
    // Nothing changed: every piece comes from the cache, no tree moves.
    let (kept, drawn, replanted) = cached_rebuild(&app, &mut caches, 600);
    println!(
        "{first} pieces drawn the first time (trees of {planted} chunks placed); again: {kept} kept, {drawn} drawn, trees of {replanted} chunks placed"
    );
    assert_eq!((kept, drawn, replanted), (first, 0, 0));
    // Twenty ticks of growth: a few pieces are drawn again, the rest kept,
    // and the result is still the cold build's, chunk for chunk.
    sprawl::sim::step(&mut app, 20);
    sprawl::sim::streets::refresh(app.world_mut());
    let (kept, drawn, replanted) = cached_rebuild(&app, &mut caches, 620);
    println!(
        "after 20 ticks: {kept} kept, {drawn} drawn again, trees of {replanted} chunks placed again"
    );
    assert!(
        drawn > 0 && drawn * 10 < kept,
        "{drawn} of {}",
        kept + drawn
    );
    // A step of weathering draws the buildings again but keeps the roads.
    let step = sprawl::scene::buildings::WEATHER_STEP_TICKS;
    let (kept, drawn, replanted) = cached_rebuild(&app, &mut caches, 620 + step);
    println!("a weathering step later: {kept} kept, {drawn} drawn again");
    assert!(drawn > 0 && kept > 0);
    assert_eq!(replanted, 0, "weathering moves no tree");
}

#[test]
fn older_buildings_weather_and_a_rebuild_makes_them_new() {
    use sprawl::scene::buildings::{WEATHER_STEP_TICKS, WEATHER_STEPS, weathering};
    use sprawl::scene::geometry::{Look, MeshData};
    // Steps of the city's clock, capped.
    assert_eq!(weathering(0, WEATHER_STEP_TICKS - 1), 0);
    assert_eq!(weathering(0, WEATHER_STEP_TICKS), 1);
    assert_eq!(weathering(100, 100 * WEATHER_STEP_TICKS), WEATHER_STEPS);
    assert_eq!(
        weathering(5 * WEATHER_STEP_TICKS, 5 * WEATHER_STEP_TICKS),
        0
    );
    let mut grid =
        street_of_buildings(&[(IVec2::new(4, 4), IVec2::new(3, 2), LandUse::Residential, 6)]);
    let draw = |grid: &PatchGrid, now: u32| -> MeshData {
        let plot = grid.plots[0];
        let i = grid.index(plot.min);
        let f = sprawl::scene::buildings::footprint(
            plot.land_use,
            plot.min,
            plot.size,
            &RoadBuffer::default(),
        )
        .unwrap();
        let mut mesh = MeshData::default();
        sprawl::scene::buildings::draw(
            &mut mesh,
            grid,
            i,
            plot.min,
            plot.size,
            f,
            Look::near(24, 10.0, now),
        );
        mesh
    };
    let brightness = |m: &MeshData| -> f32 {
        m.colors.iter().map(|c| c[0] + c[1] + c[2]).sum::<f32>() / m.colors.len() as f32
    };
    let old = 10 * WEATHER_STEP_TICKS;
    let (new, aged) = (draw(&grid, 0), draw(&grid, old));
    // The same form, only its colours older: darker, by a little.
    assert_eq!(new.positions, aged.positions);
    let (b_new, b_aged) = (brightness(&new), brightness(&aged));
    println!("mean brightness new {b_new:.3}, weathered {b_aged:.3}");
    assert!(
        b_aged < b_new && b_aged > 0.75 * b_new,
        "{b_aged} vs {b_new}"
    );
    // The same building drawn twice looks the same.
    assert_eq!(draw(&grid, old), aged);
    // Rebuilt (a step of form) at `old`, it is new again.
    grid.plots[0].rebuilt = old;
    assert_eq!(draw(&grid, old).colors, new.colors);
}

#[test]
fn the_default_camera_sees_the_city_around_its_first_seed() {
    use sprawl::scene::camera::{WINDOW, default_orbit};
    let app = grow(&small_level(), 10);
    let grid = app.world().resource::<PatchGrid>();
    let layout = crate::common::layout(&app);
    let orbit = default_orbit(grid, layout);
    let frustum = orbit.frustum(WINDOW.0 as f32 / WINDOW.1 as f32);
    let f = orbit.focus;
    assert!(frustum.intersects(f, f), "the focus is in view");
    let eye = orbit.eye();
    assert!((eye.distance(f) - orbit.distance).abs() < 1e-3);
    assert!(eye.y > f.y, "it looks down");
    // Behind the camera, and far to one side, is out of view.
    let behind = eye + (eye - f);
    assert!(!frustum.intersects(behind, behind));
    let aside = f + (eye - f).cross(bevy::math::Vec3::Y).normalize() * 10.0 * orbit.distance;
    assert!(!frustum.intersects(aside, aside));
}
