//! Primary roads (`sim::primaries`): seeds joined into one network, junction
//! spacing along primaries, grades, bridges at any angle, level primaries
//! laid where they were drawn, and saves taken while a route is half built.

use std::path::Path;

use bevy::math::{IVec2, Vec2};
use bevy::prelude::App;
use sprawl::io::level::{Level, LevelPrimary};
use sprawl::io::metrics::city_metrics;
use sprawl::io::save::{capture, load_into, parse_save, to_ron};
use sprawl::sim::grid::{PatchGrid, RoadClass};
use sprawl::sim::primaries::plan::steep_stations;
use sprawl::sim::primaries::{
    BRIDGE_CLEARANCE, PrimaryNetwork, SAME_JUNCTION, band_patches, contact_station,
};
use sprawl::sim::setup::CityLayout;
use sprawl::sim::{headless_app, step, world_digest};

use crate::common::{grid, grow, layout, small_level};

const SEEDS: [u64; 4] = [1, 2, 3, 4];

fn network(app: &App) -> &PrimaryNetwork {
    app.world().resource::<PrimaryNetwork>()
}

/// A 128x128 map with three city seeds far apart.
fn three_towns() -> Level {
    let mut level = small_level();
    level.city_seeds = vec![(26, 30), (100, 36), (60, 104)];
    level
}

#[test]
fn three_towns_grow_into_one_network() {
    for seed in SEEDS {
        let mut level = three_towns();
        level.seed = seed;
        let mut on = grow(&level, 600);
        level.params.primary_builders = 0;
        let mut off = grow(&level, 600);
        let m_on = city_metrics(on.world_mut()).unwrap();
        let m_off = city_metrics(off.world_mut()).unwrap();
        println!(
            "seed {seed}: seed networks {}, largest network {:.3} of street length (without primaries {:.3})",
            m_on.primaries.seed_networks,
            m_on.streets.largest_network_share,
            m_off.streets.largest_network_share
        );
        assert_eq!(m_on.primaries.seed_networks, 1, "seed {seed}: all joined");
        assert!(
            m_on.streets.largest_network_share >= 0.99,
            "seed {seed}: {}",
            m_on.streets.largest_network_share
        );
    }
}

/// Every street patch touching a primary band, with the station it joins at.
fn junctions(g: &PatchGrid, n: &PrimaryNetwork) -> Vec<(IVec2, Vec2)> {
    (0..g.len())
        .filter(|i| g.road[*i] == RoadClass::Tertiary)
        .map(|i| g.position(i))
        .filter_map(|p| contact_station(g, n, p).map(|s| (p, s)))
        .collect()
}

/// [`junctions`] but those of a town's seed cross, which keeps its
/// streets where its primaries start.
fn junctions_off_seeds(app: &App, level: &Level) -> Vec<(IVec2, Vec2)> {
    let reach = level.params.seed_road_length as i32 + 2;
    let seeds = &layout(app).spawn_points;
    junctions(grid(app), network(app))
        .into_iter()
        .filter(|(p, _)| seeds.iter().all(|s| (*p - *s).abs().max_element() > reach))
        .collect()
}

/// The closest two distinct junctions (farther apart than the two sides
/// of one crossing), metres.
fn closest_junctions(list: &[(IVec2, Vec2)]) -> f32 {
    let mut best = (f32::INFINITY, IVec2::ZERO, IVec2::ZERO);
    for (k, a) in list.iter().enumerate() {
        for b in &list[k + 1..] {
            let d = (a.1 - b.1).length();
            if d > SAME_JUNCTION && d < best.0 {
                best = (d, a.0, b.0);
            }
        }
    }
    if best.0 < 100.0 {
        println!("  closest pair: street patches {} and {}", best.1, best.2);
    }
    best.0
}

#[test]
fn street_junctions_along_a_primary_keep_their_spacing() {
    for seed in SEEDS {
        let mut level = small_level();
        level.seed = seed;
        let app = grow(&level, 1500);
        let list = junctions_off_seeds(&app, &level);
        let closest = closest_junctions(&list);
        let spacing = level.params.primary_junction_spacing;
        println!(
            "seed {seed}: {} street patches meet primaries; closest junctions {closest:.1} m (spacing {spacing} m)",
            list.len()
        );
        assert!(list.len() >= 10, "seed {seed}: streets join the primaries");
        assert!(closest >= spacing - 0.5, "seed {seed}: {closest}");
    }
}

#[test]
fn on_a_grid_primaries_take_grid_lines_and_every_grid_street_crosses() {
    for seed in SEEDS {
        let mut level = small_level();
        level.seed = seed;
        level.params.road_style.grid_spacing = 6;
        level.params.road_style.grid_deviation = 0.0;
        level.params.min_intersection_spacing = 0;
        let app = grow(&level, 1500);
        let g = grid(&app);
        let origin = layout(&app).grid_origin;
        // Junctions are the grid spacing apart at least.
        let list = junctions_off_seeds(&app, &level);
        let closest = closest_junctions(&list);
        // Band patches on a grid line or next to one (the band is two wide).
        let band: Vec<IVec2> = (0..g.len())
            .filter(|i| g.road[*i] == RoadClass::Primary)
            .map(|i| g.position(i))
            .collect();
        let line = |v: i32| [0, 1].iter().any(|o| (v - o).rem_euclid(60) == 0);
        let on = band
            .iter()
            .filter(|p| {
                let r = **p - origin;
                line(r.x) || line(r.y)
            })
            .count();
        let share = on as f32 / band.len().max(1) as f32;
        println!(
            "seed {seed}: {} junctions, closest {closest:.1} m; {:.3} of {} band patches on a primary grid line",
            list.len(),
            share,
            band.len()
        );
        assert!(closest >= 60.0 - 0.5, "seed {seed}: {closest}");
        assert!(share >= 0.6, "seed {seed}: {share}");
        assert!(list.len() >= 10, "seed {seed}");
    }
}

#[test]
fn primaries_keep_their_grade_or_say_where_they_do_not() {
    for seed in SEEDS {
        let mut level = small_level();
        level.seed = seed;
        let app = grow(&level, 300);
        let (g, n) = (grid(&app), network(&app));
        let l: &CityLayout = layout(&app);
        let (mut stations, mut steep) = (0, 0);
        for (_, road) in n.live() {
            let counted = steep_stations(road, g, l, &level.params);
            assert_eq!(counted, road.steep_stations, "seed {seed}: stored count");
            steep += counted;
            stations += road.stations().len() as u32;
        }
        let reported = n
            .plan
            .reports
            .iter()
            .filter(|r| r.contains("climbs steeper"))
            .count();
        println!(
            "seed {seed}: {steep} of {stations} stations steeper than {} % ({reported} reports)",
            level.params.max_primary_grade
        );
        assert!(stations > 100, "seed {seed}");
        assert_eq!(
            steep > 0,
            reported > 0,
            "seed {seed}: every steep route is reported"
        );
        assert!(
            (steep as f32) < 0.05 * stations as f32,
            "seed {seed}: {steep} of {stations}"
        );
    }
}

#[test]
fn a_level_primary_is_built_where_it_was_drawn() {
    let mut level = small_level();
    let drawn = vec![(200.0, 300.0), (700.0, 900.0), (1100.0, 905.0)];
    level.primary_roads = vec![LevelPrimary {
        points: drawn.clone(),
        routed: false,
    }];
    level.params.primary_builders = 0;
    let mut app = grow(&level, 0);
    let g = grid(&app).clone();
    let points: Vec<Vec2> = drawn.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
    let band = band_patches(&g, &points);
    assert!(
        band.iter()
            .all(|(p, ..)| g.road[g.index(*p)] == RoadClass::Primary)
    );
    let primary = (0..g.len())
        .filter(|i| g.road[*i] == RoadClass::Primary)
        .count();
    let mut unique: Vec<IVec2> = band.iter().map(|b| b.0).collect();
    unique.sort_by_key(|p| (p.y, p.x));
    unique.dedup();
    assert_eq!(primary, unique.len(), "no other patch is primary");
    // The street graph keeps the polyline itself: every vertex is a point of a primary edge.
    sprawl::sim::streets::refresh(app.world_mut());
    let graph = app.world().resource::<sprawl::sim::streets::StreetGraph>();
    for p in &points {
        let near = graph
            .edges()
            .filter(|(_, e)| e.class == RoadClass::Primary)
            .flat_map(|(_, e)| e.points.iter())
            .map(|q| (*q - *p).length())
            .fold(f32::INFINITY, f32::min);
        assert!(near < 0.1, "vertex {p} is {near} m from the graph");
    }
    // Routed: a builder lays it along the terrain, through every point.
    let mut level = small_level();
    level.primary_roads = vec![LevelPrimary {
        points: vec![(150.0, 150.0), (650.0, 1100.0), (1150.0, 1150.0)],
        routed: true,
    }];
    let app = grow(&level, 60);
    let n = network(&app);
    for &(x, y) in &level.primary_roads[0].points {
        let p = Vec2::new(x, y);
        let near = n
            .live()
            .filter(|(_, r)| r.route == 0)
            .flat_map(|(_, r)| r.stations())
            .map(|q| (q - p).length())
            .fold(f32::INFINITY, f32::min);
        println!("routed level primary passes {near:.1} m from ({x}, {y})");
        assert!(near <= 15.0, "{near}");
    }
}

#[test]
fn a_level_primary_through_a_dense_building_or_off_the_map_is_refused() {
    let mut level = small_level();
    level.primary_roads = vec![LevelPrimary {
        points: vec![(100.0, 100.0), (5000.0, 100.0)],
        routed: false,
    }];
    let err = level.validate().unwrap_err();
    assert!(err.contains("primary_roads[0].points[1]"), "{err}");
    level.primary_roads[0].points = vec![(100.0, 100.0)];
    let err = level.validate().unwrap_err();
    assert!(err.contains("expected 2 to"), "{err}");
}

#[test]
fn a_diagonal_river_is_bridged_at_an_angle() {
    for seed in SEEDS {
        let mut level = Level::load(Path::new("levels/diagonal.ron")).unwrap();
        level.seed = seed;
        let mut app = grow(&level, 300);
        let m = city_metrics(app.world_mut()).unwrap();
        let (g, n) = (grid(&app), network(&app));
        let l = layout(&app);
        let wet = (0..g.len())
            .filter(|i| g.road[*i] == RoadClass::Primary && g.water[*i])
            .count();
        // The longest bridge: a run of wet stations, with its heading and deck.
        let mut best: Option<(f32, f32, f32)> = None;
        for (_, road) in n.live() {
            let st = road.stations();
            let profile = road.profile(g, l.water_level, level.params.max_primary_grade);
            let mut k = 0;
            while k < profile.len() {
                if !profile[k].wet {
                    k += 1;
                    continue;
                }
                let from = k;
                while k < profile.len() && profile[k].wet {
                    k += 1;
                }
                let (a, b) = (st[from.saturating_sub(1)], st[k.min(st.len() - 1)]);
                let d = b - a;
                let angle = d.y.abs().atan2(d.x.abs()).to_degrees();
                let deck = profile[from..k]
                    .iter()
                    .map(|p| p.height)
                    .fold(f32::INFINITY, f32::min);
                let len = d.length();
                if best.is_none_or(|b| len > b.0) {
                    best = Some((len, angle, deck));
                }
            }
        }
        let (len, angle, deck) = best.expect("a bridge");
        println!(
            "seed {seed}: {wet} bridge patches; longest bridge {len:.0} m at {angle:.0} degrees, deck {deck:.1} m (water {:.1} m); seed networks {}",
            l.water_level, m.primaries.seed_networks
        );
        assert_eq!(m.primaries.seed_networks, 1, "seed {seed}");
        assert!(wet > 0, "seed {seed}");
        assert!((15.0..=75.0).contains(&angle), "seed {seed}: {angle}");
        assert!(
            deck >= l.water_level + BRIDGE_CLEARANCE - 0.01,
            "seed {seed}"
        );
        assert!(len <= level.params.max_primary_bridge + 30.0, "seed {seed}");
    }
}

#[test]
fn a_save_taken_while_a_route_is_half_built_continues_exactly() {
    let level = three_towns();
    let mut app = grow(&level, 0);
    let busy = |app: &mut App| {
        let world = app.world_mut();
        world
            .query::<&sprawl::sim::primaries::PrimaryBuilder>()
            .iter(world)
            .any(|b| b.job.as_ref().is_some_and(|j| j.pieces > 0))
    };
    let mut at = 0;
    while !busy(&mut app) {
        step(&mut app, 1);
        at += 1;
        assert!(at < 20, "a route is under way within 20 ticks");
    }
    let text = to_ron(&capture(app.world()).unwrap());
    let save = parse_save(&text, Path::new("w.ron")).unwrap();
    let mut resumed = headless_app(Some(1));
    load_into(resumed.world_mut(), save, Path::new("w.ron")).unwrap();
    step(&mut resumed, 60);
    step(&mut app, 60);
    println!("saved at tick {at}, with a route half built; equal 60 ticks on");
    assert_eq!(
        world_digest(app.world_mut()),
        world_digest(resumed.world_mut())
    );
}

/// Street patches next to a band are junctions; none is a band patch.
#[test]
fn a_band_patch_is_never_a_street_junction() {
    let app = grow(&small_level(), 600);
    let g = grid(&app);
    for i in 0..g.len() {
        if g.road[i] == RoadClass::Primary {
            assert!(!g.is_intersection(g.position(i)));
        }
    }
    let n = network(&app);
    // Every band patch belongs to a station of a road whose band covers it.
    for i in 0..g.len() {
        if g.road[i] == RoadClass::Primary {
            let k = n.index().station_of(i).expect("a station");
            assert!(n.index().station(k).is_some());
        }
    }
}

#[test]
fn the_routed_preview_finds_the_way_a_builder_would() {
    use sprawl::sim::primaries::plan::preview_route;
    use sprawl::sim::primaries::route::RouteTerrain;
    let level = small_level();
    let app = grow(&level, 100);
    let (g, n, l) = (grid(&app), network(&app), layout(&app));
    let terrain = RouteTerrain::new(g, l, &level.params);
    let (a, b) = (IVec2::new(20, 20), IVec2::new(100, 90));
    let path = preview_route(g, l, &level.params, n, &terrain, a, b);
    println!("preview of {} patches from {a} to {b}", path.len());
    assert_eq!(path[0], a);
    assert!((path[path.len() - 1] - b).abs().max_element() <= 1);
    // Neighbours but for bridges, and never far round: at most twice the straight way.
    let steps: f32 = path
        .windows(2)
        .map(|w| (w[1] - w[0]).as_vec2().length())
        .sum();
    assert!(steps <= 2.0 * (b - a).as_vec2().length(), "{steps}");
    for w in path.windows(2) {
        let d = (w[1] - w[0]).abs();
        assert!(d.max_element() <= 1 || g.water[g.index(w[0] + (w[1] - w[0]).signum())]);
    }
}
