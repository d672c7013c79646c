//! Section 3: road extenders and connectors, their constraints, and the
//! network shapes of Figure 5.

use sprawl::sim::metrics::{network_shape, off_grid_fraction};
use sprawl::sim::params::RoadStyle;

use crate::common::{grid, grow, layout, small_level};

#[test]
fn roads_form_one_network_grown_from_the_seed() {
    let city = crate::common::small_city();
    let g = &city.grid;
    let shape = network_shape(g);
    let seed = g.index(bevy::math::IVec2::new(64, 64));
    assert!(g.is_road(seed), "the seed patch carries the first road");
    assert!(
        shape.patches > 200,
        "the network grew: {} road patches",
        shape.patches
    );
    assert_eq!(shape.components, 1, "one connected network: {shape:?}");
    let stats = &city.stats;
    assert!(
        stats.extender_segments > 10,
        "extenders laid {} segments",
        stats.extender_segments
    );
    assert!(
        stats.connector_segments > 0,
        "connectors laid {} segments",
        stats.connector_segments
    );
    assert_eq!(
        stats.road_patches, shape.patches,
        "running count matches the map"
    );
}

#[test]
fn several_seeds_grow_at_most_one_network_each() {
    let mut level = small_level();
    level.city_seeds = vec![(40, 64), (90, 64)];
    let app = grow(&level, 800);
    let shape = network_shape(grid(&app));
    assert!(shape.components >= 1 && shape.components <= 2, "{shape:?}");
}

#[test]
fn roads_never_cross_water_or_no_build_zones() {
    let mut level = small_level();
    level.params.max_bridge_length = 0;
    level.params.max_primary_bridge = 0.0;
    level.zones.push(sprawl::io::level::ZoneRegion {
        area: sprawl::io::level::Area::Rect {
            min: (70, 40),
            max: (100, 90),
        },
        zone: sprawl::sim::grid::Zone::NoBuild,
    });
    let app = grow(&level, 1500);
    let g = grid(&app);
    let mut roads = 0;
    for i in 0..g.len() {
        if g.is_road(i) {
            roads += 1;
            assert!(!g.water[i], "road on water at {}", g.position(i));
            let p = g.position(i);
            let in_zone = (70..=100).contains(&p.x) && (40..=90).contains(&p.y);
            assert!(!in_zone, "road in the no-build zone at {p}");
        }
        if g.zone[i] == sprawl::sim::grid::Zone::NoBuild {
            assert_eq!(g.land_use[i], sprawl::sim::grid::LandUse::Empty);
        }
    }
    assert!(
        roads > 100,
        "the city still grew around the zone: {roads} road patches"
    );
}

#[test]
fn zero_grid_deviation_keeps_every_road_on_the_grid() {
    let mut level = small_level();
    level.params.road_style = RoadStyle {
        grid_spacing: 6,
        grid_deviation: 0.0,
    };
    let app = grow(&level, 1500);
    let g = grid(&app);
    let origin = layout(&app).grid_origin;
    let style = level.params.road_style;
    assert_eq!(off_grid_fraction(g, &style, origin), 0.0);
    let shape = network_shape(g);
    assert!(shape.patches > 200, "grid city grew: {shape:?}");
    // Axis-aligned: every road patch continues straight or turns at a grid crossing.
    // Streets only: a primary's band is two patches wide beside its line.
    let street = |q: bevy::math::IVec2| {
        g.try_index(q)
            .is_some_and(|j| g.road[j] == sprawl::sim::grid::RoadClass::Tertiary)
    };
    for i in 0..g.len() {
        if g.road[i] != sprawl::sim::grid::RoadClass::Tertiary {
            continue;
        }
        let p = g.position(i);
        let r = p - origin;
        let on_x_line = r.x.rem_euclid(6) == 0;
        let on_y_line = r.y.rem_euclid(6) == 0;
        let horizontal = street(p + bevy::math::IVec2::X) || street(p - bevy::math::IVec2::X);
        let vertical = street(p + bevy::math::IVec2::Y) || street(p - bevy::math::IVec2::Y);
        if horizontal {
            assert!(on_y_line, "horizontal road off a grid row at {p}");
        }
        if vertical {
            assert!(on_x_line, "vertical road off a grid column at {p}");
        }
    }
}

#[test]
fn large_grid_deviation_grows_organic_roads() {
    let mut level = small_level();
    level.params.road_style = RoadStyle {
        grid_spacing: 6,
        grid_deviation: 50.0,
    };
    let app = grow(&level, 1500);
    let style = RoadStyle {
        grid_spacing: 6,
        grid_deviation: 0.0,
    };
    let off = off_grid_fraction(grid(&app), &style, layout(&app).grid_origin);
    assert!(
        off > 0.4,
        "most organic roads ignore the grid: {:.0}% off it",
        off * 100.0
    );
}

#[test]
fn lower_k_gives_more_loops_and_fewer_dead_ends() {
    // Section 3's k, on four agent seeds: k = 1 closes more loops (enclosed
    // areas) and leaves fewer dead ends per road patch than k = 5, on every seed.
    let (mut loop_ratio, mut dead_ratio) = (Vec::new(), Vec::new());
    for seed in [1, 2, 3, 4] {
        let mut per_k = Vec::new();
        for k in [1.0, 5.0] {
            let mut level = small_level();
            level.seed = seed;
            level.params.connector_k = k;
            let app = grow(&level, 1500);
            let shape = network_shape(grid(&app));
            assert_eq!(
                shape.loops,
                shape.cycle_rank - shape.road_squares,
                "enclosed areas = cycle rank - 2x2 squares: {shape:?}"
            );
            per_k.push((
                shape.loops as f32 / shape.patches as f32,
                shape.dead_ends as f32 / shape.patches as f32,
            ));
        }
        let (tight, loose) = (per_k[0], per_k[1]);
        println!(
            "seed {seed}: loops per road patch k=1 {:.4}, k=5 {:.4} (x{:.2}); dead ends k=1 {:.4}, k=5 {:.4} (x{:.2})",
            tight.0,
            loose.0,
            tight.0 / loose.0,
            tight.1,
            loose.1,
            tight.1 / loose.1
        );
        loop_ratio.push(tight.0 / loose.0);
        dead_ratio.push(tight.1 / loose.1);
    }
    let fewest = loop_ratio.iter().copied().fold(f32::MAX, f32::min);
    let most = dead_ratio.iter().copied().fold(f32::MIN, f32::max);
    println!(
        "k margins: loops ratio at least {fewest:.2} (limit 1.5), dead-end ratio at most {most:.2} (limit 0.85)"
    );
    assert!(
        fewest > 1.5,
        "k=1 closes more loops on every seed: {loop_ratio:?}"
    );
    assert!(
        most < 0.85,
        "k=1 leaves fewer dead ends on every seed: {dead_ratio:?}"
    );
}

#[test]
fn extenders_stay_near_developed_land() {
    let level = small_level();
    let mut app = grow(&level, 600);
    let roam = level.params.extender_roam_distance as u16;
    let mut query = app
        .world_mut()
        .query_filtered::<&sprawl::sim::agents::Position, bevy::prelude::With<sprawl::sim::agents::Extender>>();
    let positions: Vec<_> = query.iter(app.world()).map(|p| p.0).collect();
    let g = grid(&app);
    assert_eq!(positions.len() as u32, level.params.extenders);
    for p in positions {
        let d = g.developed_distance[g.index(p)];
        assert!(
            d <= roam,
            "extender at {p} is {d} patches from developed land (max {roam})"
        );
    }
}

/// The small test level on low hills with `river`, its town founded at
/// `seed_at`, and no primaries (so that only streets bridge the river).
fn river_level(river: sprawl::io::level::River, seed_at: (i32, i32)) -> sprawl::io::level::Level {
    let mut level = small_level();
    level.params.primary_builders = 0;
    level.terrain =
        sprawl::io::level::TerrainSource::Generated(sprawl::io::level::GeneratedTerrain {
            seed: 9,
            octaves: 3,
            frequency: 1.5,
            water_level: 0.12,
            relief: 30.0,
            river: Some(river),
            ..Default::default()
        });
    level.city_seeds = vec![seed_at];
    level
}

#[test]
fn bridges_cross_narrow_rivers_straight() {
    let river = sprawl::io::level::River {
        width: 4.0,
        north_south: true,
        meander: 0.1,
        diagonal: false,
    };
    let level = river_level(river, (40, 64));
    let max = level.params.max_bridge_length;
    let app = grow(&level, 4000);
    let g = grid(&app);
    let (mut bridge, mut east_built) = (0, 0);
    let bridges = street_bridges(g, max);
    for i in 0..g.len() {
        let p = g.position(i);
        if g.is_road(i) && g.water[i] {
            bridge += 1;
        }
        if p.x > 80 && g.land_use[i] != sprawl::sim::grid::LandUse::Empty {
            east_built += 1;
        }
        assert!(
            !(g.water[i] && g.land_use[i] != sprawl::sim::grid::LandUse::Empty),
            "building on water"
        );
    }
    println!(
        "{bridge} bridge patches in {} bridges, {east_built} built patches beyond the river",
        bridges.len()
    );
    assert!(bridge > 0, "the river was bridged");
    assert!(east_built > 100, "the city crossed the river: {east_built}");
    assert_eq!(network_shape(g).components, 1);
}

#[test]
fn streets_bridge_a_diagonal_river_along_their_own_heading() {
    // A river 5 patches wide at 45 degrees: along x or y it is 7 patches
    // across, past `max_bridge_length` (6), so only a bridge at a slant
    // crosses it. No primaries carry the city over.
    for seed in [1, 2, 3, 4] {
        let (angled, far_built) = diagonal_river_town(seed, true);
        assert!(
            angled > 0,
            "seed {seed}: no bridge along the river's diagonal"
        );
        assert!(
            far_built > 50,
            "seed {seed}: the city crossed the river: {far_built}"
        );
    }
    // Without slanting street bridges (model version 11's streets) the
    // river stops the town.
    let (angled, far_built) = diagonal_river_town(1, false);
    assert_eq!(angled, 0, "no slanting bridge when they are off");
    assert!(
        far_built < 20,
        "the town stays on its bank: {far_built} built patches beyond"
    );
}

/// Grows the town of [`streets_bridge_a_diagonal_river_along_their_own_heading`]
/// for 3000 ticks, with or without slanting street bridges, and returns its
/// street bridges at 20 to 70 degrees (across 3 water patches or more) and
/// its built patches beyond the river.
fn diagonal_river_town(seed: u64, slanting: bool) -> (usize, usize) {
    use sprawl::sim::grid::LandUse;
    let river = sprawl::io::level::River {
        width: 5.0,
        diagonal: true,
        meander: 0.0,
        north_south: false,
    };
    let mut level = river_level(river, (54, 74));
    level.seed = seed;
    level.params.slanting_street_bridges = slanting;
    let max = level.params.max_bridge_length;
    let app = grow(&level, 3000);
    let g = grid(&app);
    let far_built = (0..g.len())
        .filter(|&i| {
            let p = g.position(i);
            p.y < p.x && g.land_use[i] != LandUse::Empty && !g.water[i]
        })
        .count();
    let found = street_bridges(g, max);
    let angled = found
        .iter()
        .filter(|b| b.wet >= 3 && (20.0..=70.0).contains(&b.angle))
        .count();
    println!(
        "seed {seed}, slanting {slanting}: {} street bridges, {angled} at 20 to 70 degrees; {far_built} built patches beyond the river",
        found.len()
    );
    (angled, far_built)
}

/// A street bridge as grown: a 4-connected run of street patches on water.
struct StreetBridge {
    /// Water patches in the run.
    wet: usize,
    /// Heading between the run's two patches farthest apart, degrees from
    /// the x axis (0 to 90).
    angle: f32,
}

/// Every street bridge of `g`, each patch checked: every street patch on
/// water lies on a straight crossing with land at both ends, along x or y
/// of at most `max` water patches (as before model version 12), or at a
/// slanting heading of `BRIDGE_HEADINGS` with its banks' centres at most
/// `max` + 2 patches apart (a slanting deck is a staircase, so a line drawn
/// from one of its patches rather than from its bank may meet the far bank
/// a patch off) and at least `MIN_SLANTING_SPAN` + 1 (so no street clips
/// the corner of a shore); and every run touches a street on land.
fn street_bridges(g: &sprawl::sim::grid::PatchGrid, max: u32) -> Vec<StreetBridge> {
    use bevy::math::IVec2;
    use sprawl::sim::grid::{BRIDGE_HEADINGS, ORTHOGONAL, RoadClass, is_slanting};
    let wet_street = |q: IVec2| {
        g.try_index(q)
            .is_some_and(|j| g.water[j] && g.road[j] == RoadClass::Tertiary)
    };
    let straight = |q: IVec2| {
        g.crossing_along(q, IVec2::X, max)
            || g.crossing_along(q, IVec2::Y, max)
            || BRIDGE_HEADINGS[..8]
                .iter()
                .filter(|h| is_slanting(**h))
                .any(|h| g.crossing_along(q, *h, max + 1))
    };
    let land_street = |q: IVec2| g.try_index(q).is_some_and(|j| g.is_road(j) && !g.water[j]);
    let mut seen = vec![false; g.len()];
    let mut out = Vec::new();
    for i in 0..g.len() {
        let p = g.position(i);
        if seen[i] || !wet_street(p) {
            continue;
        }
        let mut run = vec![p];
        seen[i] = true;
        let mut k = 0;
        while k < run.len() {
            for d in ORTHOGONAL {
                let q = run[k] + d;
                if wet_street(q) && !seen[g.index(q)] {
                    seen[g.index(q)] = true;
                    run.push(q);
                }
            }
            k += 1;
        }
        for q in &run {
            assert!(
                straight(*q),
                "street on water at {q} is on no straight crossing"
            );
        }
        assert!(
            run.iter()
                .any(|q| ORTHOGONAL.iter().any(|d| land_street(*q + *d))),
            "the bridge {run:?} touches no street on land"
        );
        let (mut ea, mut eb, mut far) = (p, p, -1);
        for x in &run {
            for y in &run {
                let d = (*x - *y).length_squared();
                if d > far {
                    (ea, eb, far) = (*x, *y, d);
                }
            }
        }
        let d = (eb - ea).as_vec2();
        out.push(StreetBridge {
            wet: run.len(),
            angle: d.y.abs().atan2(d.x.abs()).to_degrees(),
        });
    }
    out
}

/// Dead ends that end at most `spacing` patches past a street junction
/// (walking streets only; a street that reaches a primary's band is
/// joined there, not left as a stub of a street junction).
fn stubs(g: &sprawl::sim::grid::PatchGrid, spacing: usize) -> usize {
    use bevy::math::IVec2;
    use sprawl::sim::grid::ORTHOGONAL;
    let mut n = 0;
    for &i in &g.road_patches {
        let p = g.position(i as usize);
        if g.road[i as usize] != sprawl::sim::grid::RoadClass::Tertiary || g.road_neighbours(p) != 1
        {
            continue;
        }
        let (mut prev, mut cur) = (p, p);
        for _ in 0..spacing {
            let next: Vec<IVec2> = ORTHOGONAL
                .iter()
                .map(|d| cur + *d)
                .filter(|q| *q != prev && g.is_road_at(*q))
                .collect();
            if next.len() != 1 || g.is_primary_at(next[0]) {
                break;
            }
            (prev, cur) = (cur, next[0]);
            if g.is_intersection(cur) {
                n += 1;
                break;
            }
        }
    }
    n
}

#[test]
fn no_stub_is_left_past_a_junction() {
    for seed in [5, 6] {
        let mut level = small_level();
        level.seed = seed;
        let on = grow(&level, 1500);
        level.params.stubs_pruned = false;
        let off = grow(&level, 1500);
        let (a, b) = (stubs(grid(&on), 2), stubs(grid(&off), 2));
        let dead = |app: &bevy::prelude::App| network_shape(grid(app)).dead_ends;
        println!(
            "seed {seed}: stubs {a} with pruning, {b} without; dead ends {} and {}",
            dead(&on),
            dead(&off)
        );
        assert_eq!(a, 0, "seed {seed}");
        assert!(b >= 10, "seed {seed}: the rule has work to do ({b})");
    }
}
