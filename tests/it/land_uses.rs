//! Every major land use (issue 13): industry on flat land away from homes,
//! parks and schools within walking distance of the residents, cemeteries
//! beyond the median home, each use's zone. The figures come from the
//! land-value fixture's default cities (four seeds, 6000 ticks, as the
//! README's table); the fields the planners read are checked against a
//! rebuild.

use bevy::math::IVec2;
use sprawl::sim::grid::{LandUse, PatchGrid, Zone};
use sprawl::sim::land_use_metrics::LandUseFigures;
use sprawl::sim::services::{self, Service};
use sprawl::sim::step;
use sprawl::sim::zoning::PaintTool;

use crate::common::{grow, small_level};
use crate::value::{SEEDS, Variant, figures};
use crate::zoning::{founded, paint};

fn land(f: impl Fn(&LandUseFigures) -> f64) -> Vec<f64> {
    figures(Variant::Default, |m| f(&m.land_uses))
}

#[test]
fn industry_keeps_to_flat_land_away_from_homes() {
    let industry = land(|l| l.industry_slope_percent.unwrap_or(f64::NAN));
    let housing = land(|l| l.housing_slope_percent.unwrap_or(f64::NAN));
    let near_works = land(|l| l.residential_near_industry.unwrap_or(f64::NAN));
    let near_homes = land(|l| l.residential_near_housing.unwrap_or(f64::NAN));
    let share = land(|l| l.footprint_share[LandUse::Industrial as usize]);
    println!(
        "mean grade: industry {industry:.2?} %, housing {housing:.2?} %; residential share within 100 m of industry {near_works:.3?}, of homes {near_homes:.3?}; industry's share of the footprint {share:.3?}"
    );
    for k in 0..SEEDS.len() {
        assert!(
            industry[k] < housing[k],
            "seed {}: industry's grade {:.2} % is not below housing's {:.2} %",
            SEEDS[k],
            industry[k],
            housing[k]
        );
        assert!(
            near_works[k] < 0.5 * near_homes[k],
            "seed {}: {:.3} of the land near industry is homes, not under half of {:.3}",
            SEEDS[k],
            near_works[k],
            near_homes[k]
        );
        assert!(
            share[k] > 0.02,
            "seed {}: industry {:.3}",
            SEEDS[k],
            share[k]
        );
    }
}

#[test]
fn parks_are_green_enough_big_enough_and_near_the_homes() {
    let share = land(|l| l.footprint_share[LandUse::Park as usize]);
    let median = land(|l| l.park_median_ha.unwrap_or(0.0));
    let near = land(|l| l.residents_near_park);
    println!(
        "parks: {share:.3?} of the footprint, median park {median:.2?} ha, residents within 400 m {near:.3?}"
    );
    for k in 0..SEEDS.len() {
        assert!(
            (0.05..=0.15).contains(&share[k]),
            "seed {}: parks are {:.3} of the footprint",
            SEEDS[k],
            share[k]
        );
        assert!(
            median[k] >= 0.5,
            "seed {}: median park {:.2} ha",
            SEEDS[k],
            median[k]
        );
        assert!(
            near[k] >= 0.8,
            "seed {}: {:.3} within 400 m",
            SEEDS[k],
            near[k]
        );
    }
}

#[test]
fn schools_are_within_walk_of_the_homes_and_the_town_hall_stands() {
    let near = land(|l| l.residents_near_school);
    let schools = land(|l| l.schools as f64);
    let halls = land(|l| l.town_hall as u8 as f64);
    println!("schools {schools:?}, residents within 800 m {near:.3?}");
    for k in 0..SEEDS.len() {
        assert!(
            near[k] >= 0.9,
            "seed {}: {:.3} within 800 m",
            SEEDS[k],
            near[k]
        );
        assert_eq!(halls[k], 1.0, "seed {}: no town hall", SEEDS[k]);
    }
}

#[test]
fn cemeteries_lie_beyond_the_median_home() {
    let cemeteries = land(|l| l.cemeteries as f64);
    let distance = land(|l| l.cemetery_distance_m.unwrap_or(0.0));
    let homes = land(|l| l.home_median_distance_m.unwrap_or(f64::MAX));
    println!(
        "cemeteries {cemeteries:?}, their land's mean distance from the centre {distance:.0?} m, the median home's {homes:.0?} m"
    );
    for k in 0..SEEDS.len() {
        assert!(cemeteries[k] >= 1.0, "seed {}: no cemetery", SEEDS[k]);
        assert!(
            distance[k] > homes[k],
            "seed {}: cemeteries at {:.0} m, median home at {:.0} m",
            SEEDS[k],
            distance[k],
            homes[k]
        );
    }
}

#[test]
fn the_planners_fields_kept_up_to_date_equal_a_rebuild() {
    let mut app = grow(&small_level(), 1200);
    let world = app.world_mut();
    let params = world.resource::<sprawl::sim::params::SimParams>().clone();
    let mut grid = world.resource_mut::<PatchGrid>();
    services::refresh(&mut grid, &params);
    let parks = (0..grid.len())
        .filter(|&i| grid.land_use[i] == LandUse::Park)
        .count();
    let schools = (0..grid.len())
        .filter(|&i| grid.land_use[i] == LandUse::Civic)
        .count();
    assert!(parks > 0 && schools > 0, "parks {parks}, civic {schools}");
    for service in [Service::Park, Service::School] {
        let rebuilt = services::build(&grid, service, service.cap(&params));
        let kept = match service {
            Service::Park => &grid.park_walk.steps,
            Service::School => &grid.school_walk.steps,
        };
        assert!(
            *kept == rebuilt,
            "{service:?}: the running walks differ from a rebuild"
        );
    }
    grid.flush_use_counts();
    let (industry, housing, park) = (
        grid.industry_count.clone(),
        grid.housing_count.clone(),
        grid.park_count.clone(),
    );
    grid.rebuild_use_counts();
    assert!(
        industry == grid.industry_count && housing == grid.housing_count && park == grid.park_count
    );
}

#[test]
fn each_use_builds_in_its_painted_zone_and_nothing_else_does() {
    for (zone, kind) in [
        (Zone::Industrial, LandUse::Industrial),
        (Zone::Park, LandUse::Park),
    ] {
        let mut app = founded();
        paint(&mut app, PaintTool::Zone(zone), IVec2::new(64, 50), 10.0);
        step(&mut app, 1500);
        let g = app.world().resource::<PatchGrid>();
        let (mut own, mut other) = (0u32, 0u32);
        for i in (0..g.len()).filter(|&i| g.zone[i] == zone) {
            match g.land_use[i] {
                LandUse::Empty => {}
                k if k == kind => own += 1,
                _ => other += 1,
            }
        }
        println!("{zone:?} zone: {own} patches of {kind:?}, {other} of other uses");
        assert!(own >= 20, "{zone:?}: only {own} patches of {kind:?}");
        assert_eq!(other, 0, "{zone:?}: {other} patches of other uses");
    }
}
