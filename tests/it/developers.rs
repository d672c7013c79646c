//! Section 4: developers, value and land use (Figure 3), and growth over time.

use bevy::prelude::*;
use sprawl::io::level::{Area, ZoneRegion};
use sprawl::sim::agents::Position;
use sprawl::sim::grid::{LandUse, Zone};
use sprawl::sim::metrics::siting;
use sprawl::sim::stats::{CityStats, StatsHistory};

use crate::common::{grid, grow, layout, small_level};

#[test]
fn nothing_is_built_on_water_or_roads() {
    let g = &crate::common::small_city().grid;
    let mut built = 0;
    let mut wet = 0;
    for i in 0..g.len() {
        wet += g.water[i] as u32;
        if g.land_use[i] != LandUse::Empty {
            built += 1;
            assert!(!g.water[i], "building on water at {}", g.position(i));
            assert!(!g.is_road(i), "building on a road at {}", g.position(i));
            assert!(g.density[i] >= 1);
        }
    }
    assert!(wet > 500, "the test map has water: {wet} patches");
    assert!(built > 1000, "the city grew: {built} built patches");
}

/// Commercial over residential mean road distance and mean road density, on one seed.
fn figure_3_ratios(seed: u64, road_terms: bool) -> (f32, f32) {
    let mut level = small_level();
    level.seed = seed;
    if !road_terms {
        let v = &mut level.params.value;
        v.commercial_road_density = 0.0;
        v.commercial_road_proximity = 0.0;
        v.residential_road_density = 0.0;
        v.residential_road_proximity = 0.0;
    }
    let app = grow(&level, 2000);
    let g = grid(&app);
    let r = layout(&app).density_radius;
    let res = siting(g, LandUse::Residential, r);
    let com = siting(g, LandUse::Commercial, r);
    assert!(
        res.patches > 500 && com.patches > 100,
        "seed {seed}: both uses grew: {res:?} {com:?}"
    );
    (
        com.mean_road_distance / res.mean_road_distance,
        com.mean_road_density / res.mean_road_density,
    )
}

#[test]
fn commercial_sits_nearer_roads_and_in_denser_networks_than_residential() {
    // Figure 3 of the paper, on four agent seeds: on every seed commercial
    // land is nearer the roads and in denser networks than residential land,
    // and the road terms of the value functions are what makes it so: with
    // them zeroed (a broken rule) the two uses sit alike.
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for seed in [1, 2, 3, 4] {
        let (d, n) = figure_3_ratios(seed, true);
        let (d0, n0) = figure_3_ratios(seed, false);
        println!(
            "seed {seed}: commercial/residential road distance {d:.3} (road terms off {d0:.3}), road density {n:.3} (off {n0:.3})"
        );
        with.push((d, n));
        without.push((d0, n0));
    }
    let worst_d = with.iter().map(|r| r.0).fold(f32::MIN, f32::max);
    let worst_n = with.iter().map(|r| r.1).fold(f32::MAX, f32::min);
    let off_d = without.iter().map(|r| r.0).fold(f32::MAX, f32::min);
    let off_n = without.iter().map(|r| r.1).fold(f32::MIN, f32::max);
    println!(
        "Figure 3 margins: distance ratio at most {worst_d:.3} (limit 0.93; road terms off: at least {off_d:.3}), density ratio at least {worst_n:.3} (limit 1.05; off: at most {off_n:.3})"
    );
    assert!(
        worst_d < 0.93,
        "commercial nearer the roads on every seed: {with:?}"
    );
    assert!(
        worst_n > 1.05,
        "commercial in denser networks on every seed: {with:?}"
    );
    // The ablation is paired: on each seed (same terrain, same agents), the
    // road terms move both ratios. Seeds differ more than the rule's effect,
    // so the worst seed with the rule is not compared with the best without.
    for (seed, ((d, n), (d0, n0))) in with.iter().zip(&without).enumerate() {
        assert!(
            *d0 > d + 0.05,
            "seed {}: the road terms make the distance difference: {d} vs {d0} off",
            seed + 1
        );
        assert!(
            *n0 < n - 0.03,
            "seed {}: the road terms make the density difference: {n} vs {n0} off",
            seed + 1
        );
    }
    println!(
        "(off - on) per seed: distance {:?}, density {:?}",
        with.iter()
            .zip(&without)
            .map(|(a, b)| b.0 - a.0)
            .collect::<Vec<_>>(),
        with.iter()
            .zip(&without)
            .map(|(a, b)| a.1 - b.1)
            .collect::<Vec<_>>()
    );
}

#[test]
fn the_city_keeps_growing_and_stays_on_the_map() {
    let level = small_level();
    let mut app = grow(&level, 1500);
    let history = app.world().resource::<StatsHistory>();
    let pop_at = |tick: u32| {
        let row = history
            .rows
            .iter()
            .find(|r| r.tick == tick)
            .expect("row sampled");
        row.residential_population + row.commercial_population
    };
    let (a, b, c) = (pop_at(300), pop_at(900), pop_at(1500));
    println!("population at 300/900/1500 ticks: {a} {b} {c}");
    assert!(a > 0 && b > a && c > b, "population rises: {a} {b} {c}");
    let stats = app.world().resource::<CityStats>().clone();
    assert!(stats.buildings[LandUse::Residential as usize] > 0);
    assert!(stats.buildings[LandUse::Commercial as usize] > 0);
    let mut q = app.world_mut().query::<&Position>();
    let positions: Vec<IVec2> = q.iter(app.world()).map(|p| p.0).collect();
    let g = grid(&app);
    assert!(
        positions.iter().all(|p| g.contains(*p)),
        "every agent is on the map"
    );
    for plot in &g.plots {
        assert!(
            plot.patches().all(|p| g.contains(p)),
            "plot {plot:?} on the map"
        );
    }
}

#[test]
fn running_totals_match_the_map() {
    let city = crate::common::small_city();
    let (g, stats) = (&city.grid, &city.stats);
    for kind in LandUse::BUILT {
        let k = kind as usize;
        let patches = g.land_use.iter().filter(|u| **u == kind).count() as u32;
        let population: u64 = (0..g.len())
            .filter(|&i| g.land_use[i] == kind)
            .map(|i| g.density[i] as u64)
            .sum();
        assert_eq!(stats.built_patches[k], patches, "{kind:?} patches");
        assert_eq!(stats.population[k], population, "{kind:?} population");
    }
}

#[test]
fn densities_rise_and_stay_within_the_maximum() {
    let level = small_level();
    let app = grow(&level, 2000);
    let g = grid(&app);
    let max = g.density.iter().copied().max().unwrap_or(0);
    assert!(max > 3, "some buildings grew taller: max density {max}");
    assert!(max <= level.params.max_density);
}

#[test]
fn painted_zones_steer_developers() {
    let mut level = small_level();
    level.zones.push(ZoneRegion {
        area: Area::Rect {
            min: (50, 50),
            max: (78, 78),
        },
        zone: Zone::Commercial,
    });
    let app = grow(&level, 1500);
    let g = grid(&app);
    let (mut com, mut built) = (0, 0);
    for i in 0..g.len() {
        if g.zone[i] == Zone::Commercial && g.land_use[i] != LandUse::Empty {
            built += 1;
            com += (g.land_use[i] == LandUse::Commercial) as u32;
        }
    }
    assert!(built > 100, "the zone was built on: {built}");
    assert_eq!(com, built, "only commercial buildings in a commercial zone");
}

#[test]
fn values_shown_and_counted_are_current_not_stamped() {
    use sprawl::sim::agents::AgentRegistry;
    use sprawl::sim::params::SimParams;
    use sprawl::sim::stats::{StatsHistory, sampled_mean_value};
    use sprawl::sim::value::ValueContext;
    let level = sprawl::io::level::Level::load(std::path::Path::new("levels/default.ron")).unwrap();
    let mut app = grow(&level, 3600);
    let world = app.world();
    let (g, params, lay) = (grid(&app), world.resource::<SimParams>(), layout(&app));
    let stats = world.resource::<CityStats>();
    let ctx = ValueContext::new(g, params, lay);
    // The statistic: a seeded sample of plots against every built patch.
    let built: Vec<usize> = (0..g.len())
        .filter(|&i| g.land_use[i].is_developed())
        .collect();
    let exact = built
        .iter()
        .map(|&i| ctx.current_value(i) as f64)
        .sum::<f64>()
        / built.len() as f64;
    let seed = world.resource::<AgentRegistry>().seed;
    let sampled = sampled_mean_value(&ctx, stats.developed_patches(), seed) as f64;
    assert!(
        built.len() > 2 * sprawl::sim::stats::VALUE_SAMPLE as usize,
        "the city is big enough to be sampled, not counted whole: {}",
        built.len()
    );
    println!(
        "mean value of {} built patches {exact:.4}, sampled {sampled:.4} ({:+.2} %)",
        built.len(),
        100.0 * (sampled - exact) / exact
    );
    assert!(
        (sampled - exact).abs() < 0.05 * exact.abs(),
        "{sampled} vs {exact}"
    );
    assert_eq!(
        sampled as f32,
        sampled_mean_value(&ctx, stats.developed_patches(), seed),
        "the sample is seeded"
    );
    let row = world
        .resource::<StatsHistory>()
        .rows
        .last()
        .unwrap()
        .clone();
    assert_eq!(row.tick, 3600);
    assert_eq!(
        row.mean_value, sampled as f32,
        "the history records the sample"
    );
    // Shown values follow the rules as they stand: doubling the water
    // weight raises a waterside patch by exactly its water term (with the
    // land's terms kept out of the density demand, which they also raise).
    let i = built
        .iter()
        .copied()
        .min_by_key(|&i| g.water_distance[i])
        .unwrap();
    app.world_mut()
        .resource_mut::<SimParams>()
        .value
        .land_demand = 0.0;
    let world = app.world();
    let ctx = ValueContext::new(grid(&app), world.resource::<SimParams>(), layout(&app));
    let before = ctx.current_value(i);
    let water_term = ctx.land_terms(i).water;
    assert!(water_term > 0.05, "a waterside patch: {water_term}");
    app.world_mut().resource_mut::<SimParams>().value.water *= 2.0;
    let world = app.world();
    let ctx = ValueContext::new(grid(&app), world.resource::<SimParams>(), layout(&app));
    let after = ctx.current_value(i);
    assert!(
        (after - before - water_term).abs() < 1e-4,
        "{before} -> {after}, water {water_term}"
    );
}
