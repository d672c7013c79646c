//! Same level, seed and parameters give a bit-identical world, whatever the thread count.

use sprawl::sim::stats::CityStats;

use crate::common::{grid, grow_with_threads, small_level};

#[test]
fn same_seed_gives_identical_world_on_one_or_many_threads() {
    let level = small_level();
    let one = grow_with_threads(&level, 800, 1);
    let many = grow_with_threads(&level, 800, 4);
    let again = grow_with_threads(&level, 800, 4);
    let d1 = grid(&one).digest();
    assert_eq!(d1, grid(&many).digest(), "1 thread vs 4 threads");
    assert_eq!(d1, grid(&again).digest(), "two runs on 4 threads");
    assert_eq!(
        one.world().resource::<CityStats>(),
        many.world().resource::<CityStats>()
    );
}

#[test]
fn a_different_seed_gives_a_different_city() {
    let level = small_level();
    let mut other = level.clone();
    other.seed += 1;
    let a = grow_with_threads(&level, 400, 2);
    let b = grow_with_threads(&other, 400, 2);
    assert_ne!(grid(&a).digest(), grid(&b).digest());
}

#[test]
fn parallel_planning_gives_the_world_of_one_agent_after_another() {
    // Every rule set plans in parallel on the grid as its phase began and
    // re-plans only when an earlier commit wrote what a plan read. Planning
    // every agent again at commit time is the sequential tick: both must
    // give the same world, on many threads and on one, with every rule set
    // busy.
    let mut level = small_level();
    level.params.extenders = 160;
    level.params.connectors = 160;
    level.params.residential_developers = 1200;
    level.params.commercial_developers = 600;
    let mut digests = Vec::new();
    for (threads, replan) in [(1, true), (1, false), (4, false), (2, true)] {
        let mut app = sprawl::sim::headless_app(Some(threads));
        sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
        app.world_mut()
            .resource_mut::<sprawl::sim::parallel::TickOptions>()
            .replan_every_agent = replan;
        sprawl::sim::step(&mut app, 600);
        digests.push(sprawl::sim::world_digest(app.world_mut()));
    }
    println!("digests {digests:x?}");
    assert!(digests.iter().all(|d| *d == digests[0]), "{digests:x?}");
}
