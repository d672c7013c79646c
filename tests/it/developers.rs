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
    let app = grow(&small_level(), 1500);
    let g = grid(&app);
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

#[test]
fn commercial_sits_nearer_roads_and_in_denser_networks_than_residential() {
    let app = grow(&small_level(), 2000);
    let g = grid(&app);
    let r = layout(&app).density_radius;
    let res = siting(g, LandUse::Residential, r);
    let com = siting(g, LandUse::Commercial, r);
    println!("residential {res:?}\ncommercial {com:?}");
    assert!(
        res.patches > 500 && com.patches > 100,
        "both uses grew: {res:?} {com:?}"
    );
    assert!(
        com.mean_road_distance < 0.9 * res.mean_road_distance,
        "commercial {:.2} vs residential {:.2} patches from a road",
        com.mean_road_distance,
        res.mean_road_distance
    );
    assert!(
        com.mean_road_density > 1.05 * res.mean_road_density,
        "commercial road density {:.3} vs residential {:.3}",
        com.mean_road_density,
        res.mean_road_density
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
    let app = grow(&small_level(), 1200);
    let g = grid(&app);
    let stats = app.world().resource::<CityStats>();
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
