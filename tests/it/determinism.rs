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
