//! Each constraint of the paper's section 3 (and the developers' rule of
//! section 4) checked on its own, over several seeds, against the commit
//! journal: every segment and building as it was committed, with the
//! figures measured at that moment.

use std::sync::OnceLock;

use sprawl::sim::agents::AgentKind;
use sprawl::sim::grid::UNSTAMPED;
use sprawl::sim::journal::{BuildingRecord, CommitJournal, SegmentRecord};
use sprawl::sim::params::SimParams;
use sprawl::sim::setup::found_city;
use sprawl::sim::{headless_app, step};

use crate::common::small_level;

/// One journaled city.
struct Journaled {
    seed: u64,
    params: SimParams,
    segments: Vec<SegmentRecord>,
    buildings: Vec<BuildingRecord>,
}

/// Agent seeds of the journaled cities (under model 7 seed 1's town
/// stalled on these hills at about 780 road patches and seeds 2 to 5 were
/// used; under model 8 it grew 1 588; under model 9 seeds 1 and 3 stall
/// again, at 902 and 1 060 road patches in 1 500 ticks against 1 443 to
/// 1 903 for seeds 2, 4, 5 and 6, seed 3's extenders laying too few
/// junctions to test, so seeds 2, 4, 5 and 6 are used).
const SEEDS: [u64; 4] = [2, 4, 5, 6];

/// Which rules the journaled cities grow under.
#[derive(Clone, Copy)]
enum Rules {
    /// The defaults (on steep hills, with short segments).
    Default,
    /// A constraint switched off through its parameter, to show that the
    /// test of that constraint would fail without it.
    NoSpacing,
    NoDensityLimit,
    NoSlopeLimit,
}

/// Cities grown once per test binary for every test here.
fn runs(rules: Rules) -> &'static [Journaled] {
    static CELLS: [OnceLock<Vec<Journaled>>; 4] = [
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
    ];
    let seeds: &[u64] = match rules {
        Rules::Default => &SEEDS,
        _ => &SEEDS[..2],
    };
    CELLS[rules as usize].get_or_init(|| {
        seeds
            .iter()
            .map(|&seed| {
                let mut level = small_level();
                level.seed = seed;
                if let sprawl::io::level::TerrainSource::Generated(t) = &mut level.terrain {
                    t.relief = 110.0;
                }
                level.params.max_segment_length = 12;
                match rules {
                    Rules::Default => {}
                    Rules::NoSpacing => level.params.min_intersection_spacing = 0,
                    Rules::NoDensityLimit => level.params.max_road_density = 1.0,
                    Rules::NoSlopeLimit => level.params.max_road_grade = 200.0,
                }
                let mut app = headless_app(Some(1));
                found_city(app.world_mut(), &level).unwrap();
                app.world_mut().resource_mut::<CommitJournal>().enabled = true;
                step(&mut app, 1500);
                let journal = app.world().resource::<CommitJournal>().clone();
                Journaled {
                    seed,
                    params: level.params.clone(),
                    segments: journal.segments,
                    buildings: journal.buildings,
                }
            })
            .collect()
    })
}

/// The cities under the default rules.
fn journaled() -> &'static [Journaled] {
    runs(Rules::Default)
}

/// Checks `limit` against the largest `figure` of each city, printing the margins.
fn worst_per_city(
    name: &str,
    figure: impl Fn(&Journaled) -> Vec<f32>,
    limit: impl Fn(&SimParams) -> f32,
) -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    for run in journaled() {
        let values = figure(run);
        assert!(
            values.len() > 20,
            "seed {}: only {} records for {name}",
            run.seed,
            values.len()
        );
        let worst = values.iter().copied().fold(f32::MIN, f32::max);
        let lim = limit(&run.params);
        println!(
            "{name}: seed {} worst {worst:.3} of {} records, limit {lim:.3}, margin {:.3}",
            run.seed,
            values.len(),
            lim - worst
        );
        out.push((worst, lim));
    }
    out
}

#[test]
fn no_road_is_steeper_than_the_grade_limit() {
    let worst = worst_per_city(
        "steepest grade over 30 m (%)",
        |r| r.segments.iter().map(|s| s.steepest_grade).collect(),
        |p| p.max_road_grade,
    );
    for (w, lim) in &worst {
        assert!(w <= lim, "a grade of {w} % under a limit of {lim} %");
    }
    // The hills are steep enough for the limit to matter.
    assert!(worst.iter().any(|(w, lim)| *w > 0.6 * lim), "{worst:?}");
    // No single step rises more than the whole three-step allowance.
    let steps = worst_per_city(
        "steepest single step (m)",
        |r| r.segments.iter().map(|s| s.steepest_step).collect(),
        |p| sprawl::sim::units::max_step_rise(p.max_road_grade),
    );
    for (w, lim) in &steps {
        assert!(w <= lim, "a step of {w} m under an allowance of {lim} m");
    }
    let loose = runs(Rules::NoSlopeLimit)
        .iter()
        .flat_map(|r| r.segments.iter().map(|s| s.steepest_grade))
        .fold(0.0, f32::max);
    println!("with max_road_grade 200: steepest grade {loose:.1} %");
    assert!(loose > 20.0, "{loose}");
}

/// Distances from every junction a segment created (found on the grid after
/// it was laid) to the nearest other junction, per city.
fn junction_gaps(runs: &[Journaled]) -> Vec<Vec<i32>> {
    runs.iter()
        .map(|r| {
            r.segments
                .iter()
                .flat_map(|s| s.new_junctions.iter().filter_map(|(_, d)| *d))
                .collect()
        })
        .collect()
}

#[test]
fn no_new_junction_lies_within_the_spacing_of_another() {
    let mut near = 0;
    for (run, gaps) in journaled().iter().zip(junction_gaps(journaled())) {
        let spacing = run.params.min_intersection_spacing as i32;
        assert!(
            spacing > 0 && gaps.len() > 10,
            "seed {}: {} junctions",
            run.seed,
            gaps.len()
        );
        let closest = *gaps.iter().min().unwrap();
        near += gaps.iter().filter(|d| **d <= spacing + 2).count();
        println!(
            "junction spacing: seed {} {} new junctions, closest {closest} to another, spacing {spacing}",
            run.seed,
            gaps.len()
        );
        assert!(
            closest > spacing,
            "seed {}: a new junction {closest} from another",
            run.seed
        );
    }
    assert!(near > 10, "junctions come close to the limit: {near}");
    // Without the rule, junctions do crowd: the test above would fail.
    let loose: Vec<i32> = junction_gaps(runs(Rules::NoSpacing)).concat();
    let crowded = loose.iter().filter(|d| **d <= 2).count();
    println!(
        "with min_intersection_spacing 0: {crowded} of {} new junctions within 2",
        loose.len()
    );
    assert!(crowded > 10, "{crowded}");
}

#[test]
fn road_density_around_a_new_segment_stays_under_the_maximum() {
    let worst = worst_per_city(
        "road density",
        |r| r.segments.iter().map(|s| s.road_density).collect(),
        |p| p.max_road_density,
    );
    for (w, lim) in &worst {
        assert!(w <= lim, "density {w} over {lim}");
    }
    assert!(worst.iter().any(|(w, lim)| *w > 0.7 * lim), "{worst:?}");
    // Without the limit, segments go where the network is denser.
    let loose = runs(Rules::NoDensityLimit)
        .iter()
        .flat_map(|r| r.segments.iter().map(|s| s.road_density))
        .fold(0.0, f32::max);
    println!("with max_road_density 1: densest {loose:.3}");
    assert!(loose > 0.3, "{loose}");
}

#[test]
fn no_segment_detours_more_than_the_maximum() {
    let worst = worst_per_city(
        "detour",
        |r| r.segments.iter().map(|s| s.detour).collect(),
        |p| p.max_detour,
    );
    for (w, lim) in &worst {
        assert!(w <= lim, "detour {w} over {lim}");
    }
    assert!(
        worst.iter().any(|(w, lim)| *w > 0.8 * lim),
        "the limit bites: {worst:?}"
    );
}

#[test]
fn no_segment_is_longer_than_the_maximum() {
    let worst = worst_per_city(
        "segment length",
        |r| r.segments.iter().map(|s| s.patches.len() as f32).collect(),
        |p| p.max_segment_length as f32,
    );
    for (w, lim) in &worst {
        assert!(w <= lim, "a segment of {w} patches, limit {lim}");
    }
    assert!(
        worst.iter().any(|(w, lim)| w == lim),
        "the cap is reached: {worst:?}"
    );
}

#[test]
fn extenders_start_only_on_unserviced_land_within_their_roam_distance() {
    for run in journaled() {
        let ext: Vec<&SegmentRecord> = run
            .segments
            .iter()
            .filter(|s| s.builder == AgentKind::Extender)
            .collect();
        assert!(
            ext.len() > 10,
            "seed {}: {} extender segments",
            run.seed,
            ext.len()
        );
        let service = run.params.service_distance as u16;
        let roam = run.params.extender_roam_distance as u16;
        // Measured by scanning the road layer, not from the stamps the rule reads.
        let nearest = ext
            .iter()
            .map(|s| s.start_nearest_road.unwrap_or(f32::INFINITY))
            .fold(f32::INFINITY, f32::min);
        let farthest = ext
            .iter()
            .map(|s| s.start_developed_distance)
            .max()
            .unwrap();
        println!(
            "extenders: seed {} nearest start {nearest:.2} patches from a road (must exceed {service}), farthest {farthest} from development (at most {roam})",
            run.seed
        );
        for s in &ext {
            let d = s.start_nearest_road.unwrap_or(f32::INFINITY);
            // Unserviced: no street within the service distance, but a
            // street or a primary within the stamp radius.
            let near = s.start_road_distance != UNSTAMPED
                || s.start_primary_distance as u32 <= 10 * run.params.road_stamp_radius;
            assert!(
                d > service as f32 && near,
                "seed {}: an extender started {d} patches from a road at {}",
                run.seed,
                s.agent_at
            );
            assert!(
                s.start_developed_distance <= roam,
                "roamed {} from development",
                s.start_developed_distance
            );
        }
    }
}

#[test]
fn every_building_raises_the_value_of_its_plot_and_stands_near_a_road() {
    for run in journaled() {
        assert!(
            run.buildings.len() > 1000,
            "seed {}: {} buildings",
            run.seed,
            run.buildings.len()
        );
        let gain = run
            .buildings
            .iter()
            .map(|b| b.value_after - b.value_before)
            .fold(f32::MAX, f32::min);
        let farthest = run.buildings.iter().map(|b| b.farthest_road).max().unwrap();
        let nearest = run.buildings.iter().map(|b| b.nearest_road).max().unwrap();
        let fronted = run.buildings.iter().filter(|b| b.frontage > 0).count();
        println!(
            "buildings: seed {} {} commits, smallest value gain {gain:.4}; every lot within {nearest} patches of a street, its farthest patch {farthest} (roam {}); {fronted} with a frontage",
            run.seed,
            run.buildings.len(),
            run.params.developer_roam_distance
        );
        assert!(gain > 0.0, "a commit that did not raise value");
        // Every building stands on a lot that fronts a road (a street or a
        // primary), and the lot reaches no deeper than a lot's box.
        assert_eq!(
            fronted,
            run.buildings.len(),
            "a building on a lot with no frontage"
        );
        assert!(nearest as u32 <= run.params.developer_roam_distance);
        assert!(
            (farthest as i32)
                <= run.params.developer_roam_distance as i32 + sprawl::sim::lots::LOT_SIDE
        );
    }
}
