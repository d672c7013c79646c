//! Golden digests: the whole world after a few hundred ticks of each shipped
//! level, pinned. Any change to what a tick does changes them; such a change
//! must be deliberate: bump `sprawl::sim::MODEL_VERSION`, re-measure the
//! README's figures, and paste the new digests printed below.

use std::path::Path;

use sprawl::io::level::{Level, found_level_city};
use sprawl::sim::{MODEL_VERSION, headless_app, step, world_digest};

/// Ticks each level runs before its digest is taken.
const TICKS: u32 = 400;

/// (level, digest after [`TICKS`] ticks) under [`MODEL_VERSION`] 12.
const GOLDEN: [(&str, u64); 7] = [
    ("levels/default.ron", 0x8f588c9e193951a3),
    ("levels/diagonal.ron", 0x210736d3cbdfa2c2),
    ("levels/grid.ron", 0xd3438852ff3bf70e),
    ("levels/heightmap.ron", 0x9dc374c503f529c3),
    ("levels/jacksboro.ron", 0x40862ede39141516),
    ("levels/lax.ron", 0x17d635a02d8a398b),
    ("levels/mixed.ron", 0xc86edb7c69c68fc3),
];

#[test]
fn shipped_levels_grow_exactly_the_pinned_worlds() {
    assert_eq!(
        MODEL_VERSION, 12,
        "the model version changed: re-pin the digests below for the new version"
    );
    let mut wrong = Vec::new();
    for (path, pinned) in GOLDEN {
        let level = Level::load(Path::new(path)).unwrap();
        let mut app = headless_app(Some(1));
        found_level_city(app.world_mut(), &level, Path::new(path)).unwrap();
        step(&mut app, TICKS);
        let digest = world_digest(app.world_mut());
        println!("(\"{path}\", 0x{digest:016x}),");
        if digest != pinned {
            wrong.push(format!("{path}: 0x{digest:016x}, pinned 0x{pinned:016x}"));
        }
    }
    assert!(
        wrong.is_empty(),
        "the model's behaviour changed (bump MODEL_VERSION if deliberate):\n{}",
        wrong.join("\n")
    );
}

/// Ticks the diagonal river's level runs for [`DIAGONAL_SLANTING`]: by then
/// its streets have bridged the river at a slant once (at 31 degrees, 9
/// water patches; by 2000 ticks not yet).
const DIAGONAL_TICKS: u32 = 3000;

/// The diagonal river's level after [`DIAGONAL_TICKS`] under
/// [`MODEL_VERSION`] 12, with its `slanting_street_bridges` on.
const DIAGONAL_SLANTING: u64 = 0x8928b610b8da092c;

#[test]
fn the_diagonal_river_grows_exactly_the_pinned_world_with_slanting_bridges() {
    let path = "levels/diagonal.ron";
    let digest = |slanting: bool| {
        let mut level = Level::load(Path::new(path)).unwrap();
        assert!(
            level.params.slanting_street_bridges,
            "the level turns them on"
        );
        level.params.slanting_street_bridges = slanting;
        let mut app = headless_app(Some(1));
        found_level_city(app.world_mut(), &level, Path::new(path)).unwrap();
        step(&mut app, DIAGONAL_TICKS);
        world_digest(app.world_mut())
    };
    let (on, off) = (digest(true), digest(false));
    println!(
        "{path} after {DIAGONAL_TICKS} ticks: 0x{on:016x} (slanting bridges off: 0x{off:016x})"
    );
    assert_ne!(on, off, "the slanting bridges change the city");
    assert_eq!(
        on, DIAGONAL_SLANTING,
        "the model's behaviour changed (bump MODEL_VERSION if deliberate)"
    );
}

#[test]
fn the_digest_sees_agents_and_totals_not_only_the_grid() {
    let level = Level::load(Path::new("levels/default.ron")).unwrap();
    let mut app = headless_app(Some(1));
    found_level_city(app.world_mut(), &level, Path::new("x")).unwrap();
    step(&mut app, 50);
    let before = world_digest(app.world_mut());
    let mut q = app
        .world_mut()
        .query::<&mut sprawl::sim::agents::Position>();
    let first = q.iter_mut(app.world_mut()).next().unwrap().0;
    q.iter_mut(app.world_mut()).next().unwrap().0 = first + bevy::math::IVec2::ONE;
    assert_ne!(before, world_digest(app.world_mut()), "an agent moved");
}
