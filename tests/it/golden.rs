//! Golden digests: the whole world after a few hundred ticks of each shipped
//! level, pinned. Any change to what a tick does changes them; such a change
//! must be deliberate: bump `sprawl::sim::MODEL_VERSION`, re-measure the
//! README's figures, and paste the new digests printed below.

use std::path::Path;

use sprawl::io::level::{Level, found_level_city};
use sprawl::sim::{MODEL_VERSION, headless_app, step, world_digest};

/// Ticks each level runs before its digest is taken.
const TICKS: u32 = 400;

/// (level, digest after [`TICKS`] ticks) under [`MODEL_VERSION`] 11.
const GOLDEN: [(&str, u64); 7] = [
    ("levels/default.ron", 0x8f588c9e193951a3),
    ("levels/diagonal.ron", 0x1288445f73c4a8b5),
    ("levels/grid.ron", 0xd3438852ff3bf70e),
    ("levels/heightmap.ron", 0x9dc374c503f529c3),
    ("levels/jacksboro.ron", 0x40862ede39141516),
    ("levels/lax.ron", 0x17d635a02d8a398b),
    ("levels/mixed.ron", 0xc86edb7c69c68fc3),
];

#[test]
fn shipped_levels_grow_exactly_the_pinned_worlds() {
    assert_eq!(
        MODEL_VERSION, 11,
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
