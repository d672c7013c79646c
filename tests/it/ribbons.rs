//! Streets in 3D (issue 15): ribbons that follow the street graph, bridge
//! decks over water, buildings clear of the road buffer, trees only on
//! parks, cemeteries and verges (and where they stood before), and the
//! chunks a changed ribbon touches marked dirty. One shared fixture grows
//! the default level on two seeds.

use std::collections::BTreeSet;
use std::sync::OnceLock;

use bevy::math::{IVec2, Vec2};
use sprawl::io::level::Level;
use sprawl::scene::buildings::{footprint, setback};
use sprawl::scene::geometry::{Detail, MeshData, chunk_rect, world_height};
use sprawl::scene::streets::{
    RoadBuffer, TREE_CLEARANCE, centreline, draw_ribbon, half_width, ribbon_profile,
    ribbon_quads_per_piece, trees,
};
use sprawl::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid, RoadClass};
use sprawl::sim::primaries::BRIDGE_CLEARANCE;
use sprawl::sim::setup::CityLayout;
use sprawl::sim::streets::{StreetGraph, distance_to_segment};
use sprawl::sim::units::METRES_PER_PATCH;

use crate::common::grow;

/// Seeds of the fixture.
const SEEDS: [u64; 2] = [1, 2];
/// Ticks each city grows.
const TICKS: u32 = 2500;

/// A grown default city: its grid, street graph and sea level.
struct City {
    grid: PatchGrid,
    graph: StreetGraph,
    sea: f32,
}

fn fixture() -> &'static Vec<City> {
    static CITIES: OnceLock<Vec<City>> = OnceLock::new();
    CITIES.get_or_init(|| {
        std::thread::scope(|scope| {
            let handles: Vec<_> = SEEDS
                .iter()
                .map(|&seed| {
                    scope.spawn(move || {
                        let mut level =
                            Level::load(std::path::Path::new("levels/default.ron")).unwrap();
                        level.seed = seed;
                        let mut app = grow(&level, TICKS);
                        sprawl::sim::streets::refresh(app.world_mut());
                        let world = app.world();
                        City {
                            grid: world.resource::<PatchGrid>().clone(),
                            graph: world.resource::<StreetGraph>().clone(),
                            sea: world.resource::<CityLayout>().water_level,
                        }
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    })
}

/// Distance from `p` to the polyline `pts`.
fn to_polyline(p: Vec2, pts: &[Vec2]) -> f32 {
    pts.windows(2)
        .map(|w| distance_to_segment(p, w[0], w[1]))
        .fold(f32::MAX, f32::min)
}

#[test]
fn ribbons_follow_the_street_graph_at_their_class_width() {
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let (mut edges, mut checked, mut bridges, mut wet_samples) = (0, 0, 0, 0);
        for (_, edge) in city.graph.edges() {
            edges += 1;
            let profile = ribbon_profile(&city.grid, edge, city.sea);
            let pts = centreline(edge);
            // The drawn line keeps to the graph's polyline.
            let graph_line: Vec<Vec2> = edge.points.iter().map(|p| *p / METRES_PER_PATCH).collect();
            for p in &graph_line {
                // Both keep to the raster chain: the graph's points are
                // points of it, the drawn line within 0.6 patch of each.
                assert!(to_polyline(*p, &pts) <= 0.6 + 1e-3);
            }
            // Samples lie on the polyline, at most half a patch apart, from
            // its first point to its last.
            assert!(profile.len() >= 2);
            assert!((profile[0].at - pts[0]).length() < 1e-4);
            assert!((profile[profile.len() - 1].at - pts[pts.len() - 1]).length() < 1e-4);
            for w in profile.windows(2) {
                assert!((w[1].at - w[0].at).length() <= 0.5 + 1e-4);
                assert!(to_polyline(w[0].at, &pts) < 1e-4);
            }
            // Over water only as a bridge: a deck at the model's clearance.
            let wet: Vec<_> = profile.iter().filter(|p| p.wet).collect();
            if !wet.is_empty() {
                bridges += 1;
                wet_samples += wet.len();
            }
            for p in &wet {
                assert!(
                    p.height >= p.ground + world_height(BRIDGE_CLEARANCE) - 1e-3,
                    "seed {seed}: a ribbon over water at {:?} stands {:.3} over it",
                    p.at,
                    p.height - p.ground
                );
            }
            let (mut mesh, mut structure) = (MeshData::default(), MeshData::default());
            draw_ribbon(
                &mut mesh,
                &mut structure,
                &city.grid,
                edge,
                city.sea,
                Detail::Near,
            );
            assert_eq!(
                structure.is_empty(),
                wet.is_empty(),
                "piers where it is wet"
            );
            let hw = half_width(edge.class);
            // Every vertex of the surface within the class's half-width of
            // the drawn line (each segment a rectangle, each bend a disc):
            // inside the road buffer the buildings keep clear of.
            let far = mesh
                .positions
                .iter()
                .map(|v| to_polyline(Vec2::new(v[0], v[2]), &pts))
                .fold(0.0f32, f32::max);
            assert!(
                far <= hw + 1e-3,
                "seed {seed}: a vertex {far:.4} out, half-width {hw:.4}"
            );
            // No surface under water: a vertex over a water patch stands
            // above that water's surface.
            for v in &mesh.positions {
                let q = IVec2::new(v[0].floor() as i32, v[2].floor() as i32);
                if let Some(i) = city.grid.try_index(q)
                    && city.grid.water[i]
                {
                    let water = world_height(city.grid.surface(i, city.sea));
                    assert!(
                        v[1] > water,
                        "seed {seed}: the ribbon dips into the water at {q}: {v:?}, water {water}"
                    );
                }
            }
            let raised = profile.iter().any(|p| p.height > p.ground + 0.02);
            if pts.len() == 2 && !raised {
                // A straight ribbon on land: exactly its width, and four
                // vertices per quad of each piece between samples.
                assert!(
                    (far - hw).abs() < 1e-3,
                    "seed {seed}: {:?} ribbon {:.4} wide each side, class width {hw:.4}",
                    edge.class,
                    far
                );
                let quads = ribbon_quads_per_piece(edge.class, Detail::Near);
                assert_eq!(mesh.positions.len(), 4 * quads * (profile.len() - 1));
                checked += 1;
            }
        }
        println!(
            "seed {seed}: {edges} edges, {checked} straight ones checked exactly, {bridges} with bridges ({wet_samples} samples over water)"
        );
        assert!(
            checked * 3 > edges,
            "most edges are straight: {checked} of {edges}"
        );
        assert!(
            bridges > 0,
            "seed {seed}: the default city bridges its river"
        );
        // Every edge is drawn by exactly one chunk: its first node's.
        let (cw, ch) = city.grid.chunk_counts();
        let mut owned: Vec<u32> = Vec::new();
        for cy in 0..ch {
            for cx in 0..cw {
                let (lo, hi) = chunk_rect(&city.grid, (cx, cy));
                owned.extend(sprawl::scene::streets::owned_edges(
                    &city.graph,
                    &city.grid,
                    lo,
                    hi,
                ));
            }
        }
        owned.sort_unstable();
        let n = owned.len();
        owned.dedup();
        assert_eq!(n, owned.len(), "an edge drawn by two chunks");
        assert_eq!(n, edges, "every edge drawn");
    }
}

#[test]
fn no_building_stands_in_a_street() {
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let (grid, graph) = (&city.grid, &city.graph);
        let whole = RoadBuffer::whole(graph);
        let (mut standing, mut dropped, mut clipped) = (0, 0, 0);
        let (cw, ch) = grid.chunk_counts();
        for cy in 0..ch {
            for cx in 0..cw {
                let (lo, hi) = chunk_rect(grid, (cx, cy));
                let buffer = RoadBuffer::near(
                    graph,
                    grid,
                    lo - IVec2::splat(sprawl::scene::streets::PLOT_REACH),
                    hi + IVec2::splat(sprawl::scene::streets::PLOT_REACH),
                );
                for y in lo.y..hi.y {
                    for x in lo.x..hi.x {
                        let p = IVec2::new(x, y);
                        let i = grid.index(p);
                        let Some(plot) = grid.plot_at(i) else {
                            continue;
                        };
                        if plot.first_patch() != p || plot.land_use.is_open() || grid.is_road(i) {
                            continue;
                        }
                        standing += 1;
                        let (r_min, r_size) = plot.rect_of_building();
                        let Some((f_lo, f_hi)) = footprint(plot.land_use, r_min, r_size, &buffer)
                        else {
                            dropped += 1;
                            continue;
                        };
                        let inset = setback(plot.land_use);
                        if (f_hi - f_lo).x < r_size.x as f32 - 2.0 * inset - 1e-4
                            || (f_hi - f_lo).y < r_size.y as f32 - 2.0 * inset - 1e-4
                        {
                            clipped += 1;
                        }
                        // Clear of every ribbon and junction of the city,
                        // and inside its plot.
                        assert!(
                            whole.rect_clear(f_lo, f_hi, 0.0),
                            "seed {seed}: the building at {p} stands in a street"
                        );
                        assert!(
                            f_lo.cmpge(r_min.as_vec2()).all()
                                && f_hi.cmple((r_min + r_size).as_vec2()).all()
                        );
                        // What is drawn stays on the footprint.
                        let mut mesh = MeshData::default();
                        sprawl::scene::buildings::draw(
                            &mut mesh,
                            grid,
                            i,
                            r_min,
                            r_size,
                            (f_lo, f_hi),
                            sprawl::scene::geometry::Look::near(24, 10.0, 0),
                        );
                        for v in &mesh.positions {
                            assert!(
                                v[0] >= f_lo.x - 1e-4
                                    && v[0] <= f_hi.x + 1e-4
                                    && v[2] >= f_lo.y - 1e-4
                                    && v[2] <= f_hi.y + 1e-4,
                                "seed {seed}: the building at {p} reaches past its footprint"
                            );
                        }
                    }
                }
            }
        }
        println!(
            "seed {seed}: {standing} buildings; the road buffer trims {clipped} and leaves {dropped} out"
        );
        assert!(standing > 1000);
        assert!(clipped > 0, "diagonal streets trim some footprints");
        // Left out: lots too shallow beside a primary that runs
        // diagonally, where its band of two patches is narrower than the
        // 16 m ribbon (none of 1,600 on seeds 1 and 2 at 2500 ticks since
        // lots, 1.3 % before).
        assert!(dropped * 200 < standing, "{dropped} of {standing} left out");
    }
}

#[test]
fn trees_stand_on_parks_cemeteries_and_verges_only() {
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let (grid, graph) = (&city.grid, &city.graph);
        let whole = RoadBuffer::whole(graph);
        let (cw, ch) = grid.chunk_counts();
        let (mut open, mut verge) = (0, 0);
        let key =
            |t: &sprawl::scene::streets::Tree| (t.position.x.to_bits(), t.position.z.to_bits());
        let mut seen = BTreeSet::new();
        for cy in 0..ch {
            for cx in 0..cw {
                let (lo, hi) = chunk_rect(grid, (cx, cy));
                for t in trees(grid, graph, lo, hi) {
                    let at = Vec2::new(t.position.x, t.position.z);
                    let p = IVec2::new(at.x.floor() as i32, at.y.floor() as i32);
                    assert!(
                        seen.insert(key(&t)),
                        "seed {seed}: a tree drawn twice at {at:?}"
                    );
                    let i = grid.index(p);
                    assert!(
                        whole.clearance(at) >= TREE_CLEARANCE - 1e-4,
                        "seed {seed}: a tree on a ribbon at {at:?}"
                    );
                    assert!(!grid.water[i], "seed {seed}: a tree in the water at {at:?}");
                    match grid.land_use[i] {
                        LandUse::Park | LandUse::Cemetery if !grid.is_road(i) => open += 1,
                        // A verge: a primary's band beyond its ribbon.
                        _ if grid.road[i] == RoadClass::Primary => verge += 1,
                        other => panic!("seed {seed}: a tree on {other:?} land at {at:?}"),
                    }
                }
            }
        }
        println!("seed {seed}: {open} trees on parks and cemeteries, {verge} on verges");
        assert!(open > 100 && verge > 20);
    }
}

#[test]
fn trees_stay_put_as_the_city_grows() {
    let level = crate::common::small_level();
    let mut app = grow(&level, 1200);
    let snapshot = |app: &mut bevy::prelude::App| {
        sprawl::sim::streets::refresh(app.world_mut());
        let grid = app.world().resource::<PatchGrid>().clone();
        let graph = app.world().resource::<StreetGraph>();
        let (cw, ch) = grid.chunk_counts();
        let mut all = Vec::new();
        for cy in 0..ch {
            for cx in 0..cw {
                let (lo, hi) = chunk_rect(&grid, (cx, cy));
                all.extend(trees(&grid, graph, lo, hi));
            }
        }
        (grid, all)
    };
    let (before_grid, before) = snapshot(&mut app);
    sprawl::sim::step(&mut app, 600);
    let (after_grid, after) = snapshot(&mut app);
    let key = |t: &sprawl::scene::streets::Tree| {
        (
            t.position.x.to_bits(),
            t.position.z.to_bits(),
            t.height.to_bits(),
        )
    };
    let now: BTreeSet<_> = after.iter().map(key).collect();
    // A park or cemetery tree whose patch is still the same open land.
    let same_land = |t: &sprawl::scene::streets::Tree| {
        let i = before_grid.index(IVec2::new(
            t.position.x.floor() as i32,
            t.position.z.floor() as i32,
        ));
        before_grid.land_use[i].is_open() && after_grid.land_use[i] == before_grid.land_use[i]
    };
    let kept: Vec<_> = before.iter().filter(|t| same_land(t)).collect();
    let stayed = kept.iter().filter(|t| now.contains(&key(t))).count();
    println!(
        "{} trees before, {} after; of {} on land still open, {stayed} stand where they stood",
        before.len(),
        after.len(),
        kept.len()
    );
    assert!(kept.len() > 30);
    assert!(
        stayed * 100 >= kept.len() * 98,
        "{stayed} of {}",
        kept.len()
    );
}

#[test]
fn a_changed_ribbon_marks_every_chunk_it_touches() {
    let level = crate::common::small_level();
    let mut app = grow(&level, 900);
    sprawl::sim::streets::refresh(app.world_mut());
    let polylines = |app: &bevy::prelude::App| -> BTreeSet<Vec<(u32, u32)>> {
        app.world()
            .resource::<StreetGraph>()
            .edges()
            .map(|(_, e)| {
                e.drawn
                    .iter()
                    .map(|p| (p.x.to_bits(), p.y.to_bits()))
                    .collect()
            })
            .collect()
    };
    let mut changed_chunks_seen = 0;
    for _ in 0..40 {
        let before = polylines(&app);
        let _ = app
            .world_mut()
            .resource_mut::<PatchGrid>()
            .take_dirty_chunks();
        sprawl::sim::step(&mut app, 1);
        sprawl::sim::streets::refresh(app.world_mut());
        let after = polylines(&app);
        let dirty: BTreeSet<(u32, u32)> = app
            .world_mut()
            .resource_mut::<PatchGrid>()
            .take_dirty_chunks()
            .into_iter()
            .collect();
        let side = CHUNK_SIDE as f32 * METRES_PER_PATCH;
        for line in before.symmetric_difference(&after) {
            // Every chunk the ribbon passes over, sampled every metre.
            let pts: Vec<Vec2> = line
                .iter()
                .map(|(x, y)| Vec2::new(f32::from_bits(*x), f32::from_bits(*y)))
                .collect();
            for w in pts.windows(2) {
                let n = ((w[1] - w[0]).length().ceil() as usize).max(1);
                for k in 0..=n {
                    let m = w[0].lerp(w[1], k as f32 / n as f32);
                    let c = ((m.x / side) as u32, (m.y / side) as u32);
                    assert!(
                        dirty.contains(&c),
                        "a changed ribbon crosses chunk {c:?}, which was not marked"
                    );
                }
            }
            changed_chunks_seen += 1;
        }
    }
    println!("{changed_chunks_seen} ribbons changed over 40 ticks");
    assert!(changed_chunks_seen > 10);
}
