//! Painting by hand steers the agents (the paper's "specify attributes
//! within a local context"), and every painting action can be undone.

use bevy::math::IVec2;
use sprawl::sim::grid::{LandUse, PatchGrid, Zone};
use sprawl::sim::params::{RoadStyle, SimParams};
use sprawl::sim::setup::{CityLayout, found_city};
use sprawl::sim::zoning::{PaintHistory, PaintTool, Stroke, inspect, plant_city_seed};
use sprawl::sim::{headless_app, step};

use crate::common::small_level;

/// The small test level, founded.
pub(crate) fn founded() -> bevy::prelude::App {
    let mut app = headless_app(Some(2));
    found_city(app.world_mut(), &small_level()).unwrap();
    app
}

/// Paints one dab of `tool` and returns the edit.
pub(crate) fn paint(
    app: &mut bevy::prelude::App,
    tool: PaintTool,
    centre: IVec2,
    radius: f32,
) -> sprawl::sim::zoning::PaintEdit {
    let world = app.world_mut();
    let mut layout = world.resource::<CityLayout>().clone();
    let mut stroke = Stroke::default();
    stroke.dab(
        &mut world.resource_mut::<PatchGrid>(),
        &mut layout,
        tool,
        centre,
        radius,
    );
    world.insert_resource(layout);
    stroke.finish()
}

#[test]
fn a_painted_no_build_area_stays_empty() {
    let mut app = founded();
    let centre = IVec2::new(80, 58);
    paint(&mut app, PaintTool::Zone(Zone::NoBuild), centre, 12.0);
    step(&mut app, 1500);
    let g = app.world().resource::<PatchGrid>();
    let (mut inside, mut built_around) = (0, 0);
    for i in 0..g.len() {
        let d = (g.position(i) - centre).as_vec2().length();
        if d <= 12.0 {
            inside += 1;
            assert_eq!(
                g.land_use[i],
                LandUse::Empty,
                "built in the no-build area at {}",
                g.position(i)
            );
            assert!(
                !g.is_road(i),
                "road in the no-build area at {}",
                g.position(i)
            );
        } else if d <= 24.0 && g.land_use[i] != LandUse::Empty {
            built_around += 1;
        }
    }
    assert!(inside > 400);
    assert!(
        built_around > 100,
        "the city grew right up to it: {built_around}"
    );
}

#[test]
fn a_painted_commercial_zone_ends_up_mostly_commercial() {
    let mut app = founded();
    let centre = IVec2::new(64, 64);
    paint(&mut app, PaintTool::Zone(Zone::Commercial), centre, 14.0);
    step(&mut app, 1500);
    let g = app.world().resource::<PatchGrid>();
    let (mut com, mut built) = (0u32, 0u32);
    for i in 0..g.len() {
        if g.zone[i] == Zone::Commercial && g.land_use[i] != LandUse::Empty {
            built += 1;
            com += (g.land_use[i] == LandUse::Commercial) as u32;
        }
    }
    println!("commercial zone: {com} of {built} built patches commercial");
    assert!(built > 200, "{built}");
    assert!(com as f32 >= 0.9 * built as f32, "{com} of {built}");
}

#[test]
fn honey_draws_its_developers() {
    let spot = IVec2::new(64, 44);
    let measure = |honey: bool| {
        let mut app = founded();
        if honey {
            let tool = PaintTool::Honey {
                kind: LandUse::Commercial,
                strength: 255,
            };
            paint(&mut app, tool, spot, 10.0);
        }
        step(&mut app, 1200);
        let g = app.world().resource::<PatchGrid>();
        let (mut patches, mut people, mut built) = (0u32, 0u32, 0u32);
        for p in g.window(spot, 8) {
            let i = g.index(p);
            built += g.land_use[i].is_developed() as u32;
            if g.land_use[i] == LandUse::Commercial {
                patches += 1;
                people += g.density[i] as u32;
            }
        }
        (patches as f32 / built.max(1) as f32, people, patches, built)
    };
    let (plain, honeyed) = (measure(false), measure(true));
    println!(
        "commercial share, jobs, commercial and developed patches near the spot: {plain:?} without honey, {honeyed:?} with"
    );
    // Honey calls commerce to the spot: more commercial patches there, and
    // a larger share of what is built, than without it. Under model
    // version 10 the town built round the spot either way (120 and 199
    // developed patches by tick 1200) and commerce held 58 % of it without
    // honey, so the patches (70 and 106) and their jobs (104 and 2 302)
    // told the two apart. Since lots (model 11) both towns build 178
    // patches there, and honey takes commerce from 88 patches (49 %) to
    // 121 (68 %) on lots of its own; the jobs stay level (741 and 739),
    // the honeyed lots being lower.
    assert!(
        honeyed.2 as f32 > 1.3 * plain.2 as f32,
        "commercial patches {plain:?} vs {honeyed:?}"
    );
    assert!(
        honeyed.0 > plain.0 + 0.1,
        "commercial share {plain:?} vs {honeyed:?}"
    );
}

#[test]
fn undo_and_redo_restore_every_painted_layer() {
    let mut app = founded();
    let mut history = PaintHistory::default();
    let original = app.world().resource::<PatchGrid>().digest();
    let tools = [
        PaintTool::Zone(Zone::Residential),
        PaintTool::Honey {
            kind: LandUse::Residential,
            strength: 200,
        },
        PaintTool::RoadStyle(RoadStyle {
            grid_spacing: 5,
            grid_deviation: 0.0,
        }),
        PaintTool::Eraser,
    ];
    let mut digests = vec![original];
    for (n, tool) in tools.into_iter().enumerate() {
        let edit = paint(&mut app, tool, IVec2::new(40 + 6 * n as i32, 50), 8.0);
        assert!(!edit.is_empty());
        history.push(edit);
        digests.push(app.world().resource::<PatchGrid>().digest());
    }
    for k in (0..tools.len()).rev() {
        assert!(history.undo(&mut app.world_mut().resource_mut::<PatchGrid>()));
        assert_eq!(app.world().resource::<PatchGrid>().digest(), digests[k]);
    }
    assert!(!history.undo(&mut app.world_mut().resource_mut::<PatchGrid>()));
    for expected in &digests[1..] {
        assert!(history.redo(&mut app.world_mut().resource_mut::<PatchGrid>()));
        assert_eq!(app.world().resource::<PatchGrid>().digest(), *expected);
    }
}

#[test]
fn a_painted_grid_region_lays_grid_roads() {
    let mut app = founded();
    let style = RoadStyle {
        grid_spacing: 6,
        grid_deviation: 0.0,
    };
    paint(
        &mut app,
        PaintTool::RoadStyle(style),
        IVec2::new(64, 64),
        60.0,
    );
    step(&mut app, 1200);
    let g = app.world().resource::<PatchGrid>();
    let origin = app.world().resource::<CityLayout>().grid_origin;
    let (mut on, mut total) = (0, 0);
    for &i in &g.road_patches {
        let p = g.position(i as usize);
        // Streets: a primary's band runs beside its grid line, by design.
        let street = g.road[i as usize] == sprawl::sim::grid::RoadClass::Tertiary;
        if street && (p - IVec2::new(64, 64)).as_vec2().length() < 50.0 {
            total += 1;
            let r = p - origin;
            on += (style.grid_offset(r.x, r.y) == 0) as u32;
        }
    }
    assert!(total > 100);
    assert_eq!(
        on, total,
        "every road in the painted grid region is on the grid"
    );
}

#[test]
fn a_seed_placed_in_a_grown_city_gets_agents_and_grows_a_town() {
    // Over several agent seeds: grow a town, then place a seed on empty land
    // far from it, as the Place-city-seed tool does.
    for seed in [5, 6, 7] {
        let mut level = small_level();
        level.seed = seed;
        level.city_seeds = vec![(90, 40)];
        let mut app = headless_app(Some(1));
        found_city(app.world_mut(), &level).unwrap();
        // (200 ticks: a town on lots spreads faster than one on single
        // patches, and by 300 one seed's reached the site.)
        step(&mut app, 200);
        let site = IVec2::new(28, 100);
        {
            let g = app.world().resource::<PatchGrid>();
            let i = g.index(site);
            assert!(!g.water[i] && g.land_use[i] == LandUse::Empty && !g.is_road(i));
            let built = g
                .window(site, 16)
                .filter(|p| g.land_use[g.index(*p)] != LandUse::Empty)
                .count();
            let roads = g.window(site, 16).filter(|p| g.is_road_at(*p)).count();
            assert!(
                built == 0 && roads == 0,
                "seed {seed}: the site is far from the first town ({built} built, {roads} road patches within 16)"
            );
        }
        let before_id = app
            .world()
            .resource::<sprawl::sim::agents::AgentRegistry>()
            .next_id;
        assert!(plant_city_seed(app.world_mut(), IVec2::new(-3, 4)).is_err());
        let born = plant_city_seed(app.world_mut(), site).unwrap();
        let mut q = app.world_mut().query::<(
            &sprawl::sim::agents::AgentId,
            &sprawl::sim::agents::Position,
        )>();
        let newcomers: Vec<IVec2> = q
            .iter(app.world())
            .filter(|(id, _)| id.0 >= before_id)
            .map(|(_, p)| p.0)
            .collect();
        assert_eq!(newcomers.len() as u32, born);
        assert!(born >= 4, "every kind sends agents: {born}");
        assert!(
            newcomers
                .iter()
                .all(|p| (*p - site).abs().max_element() <= 1),
            "they are born at the new seed"
        );
        let wanted = app.world().resource::<SimParams>().clone();
        step(&mut app, 600);
        let counts = app.world().resource::<sprawl::sim::agents::AgentCounts>().0;
        assert_eq!(
            counts,
            [
                wanted.extenders,
                wanted.connectors,
                wanted.residential_developers,
                wanted.commercial_developers,
                wanted.primary_builders,
                wanted.industrial_developers,
                wanted.park_planners,
                wanted.civic_planners,
                wanted.cemetery_planners,
            ],
            "the populations keep their sizes"
        );
        let g = app.world().resource::<PatchGrid>();
        let cross = 1 + 4 * wanted.seed_road_length as usize;
        let (roads, built) = g.window(site, 15).fold((0, 0), |(r, b), p| {
            let i = g.index(p);
            (
                r + g.is_road(i) as usize,
                b + (g.land_use[i] != LandUse::Empty) as usize,
            )
        });
        println!(
            "seed {seed}: {born} agents born; near the new seed {roads} road patches (cross {cross}), {built} built patches"
        );
        assert!(roads > 2 * cross, "roads grow at the new seed: {roads}");
        assert!(built > 60, "buildings grow at the new seed: {built}");
    }
}

#[test]
fn the_inspector_explains_the_value() {
    let mut app = founded();
    step(&mut app, 600);
    let world = app.world();
    let g = world.resource::<PatchGrid>();
    let i = (0..g.len())
        .find(|&i| g.land_use[i] == LandUse::Commercial)
        .unwrap();
    let report = inspect(
        g,
        world.resource::<SimParams>(),
        world.resource::<CityLayout>(),
        g.position(i),
    )
    .unwrap();
    assert_eq!(report.land_use, LandUse::Commercial);
    assert!(report.density >= 1);
    let t = report.commercial;
    let sum = t.water
        + t.elevation
        + t.road_density
        + t.road_proximity
        + t.access
        + t.cluster
        + t.disparity
        + t.demand
        + t.zone
        + t.honey
        + t.nuisance
        + t.amenity
        + t.primary
        + t.flat;
    assert!((sum - t.total()).abs() < 1e-5);
    assert_eq!(
        report.value,
        t.total(),
        "the value shown is the value of what stands there now"
    );
    assert!(
        t.road_proximity > 0.0 && t.land() > 0.0,
        "the terms say why: {t:?}"
    );
}
