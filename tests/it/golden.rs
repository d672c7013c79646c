//! Golden digests: the whole world after a few hundred ticks of each shipped
//! level, pinned. Any change to what a tick does changes them; such a change
//! must be deliberate: bump `sprawl::sim::MODEL_VERSION`, re-measure the
//! README's figures, and paste the new digests printed below.

use std::path::Path;

use sprawl::io::level::{Level, found_level_city};
use sprawl::sim::{MODEL_VERSION, headless_app, step, world_digest};

/// Ticks each level runs before its digest is taken.
const TICKS: u32 = 400;

/// (level, digest after [`TICKS`] ticks) under [`MODEL_VERSION`] 10.
const GOLDEN: [(&str, u64); 7] = [
    ("levels/default.ron", 0x200ab1e7bef3d00e),
    ("levels/diagonal.ron", 0xcc4117bf360e0d66),
    ("levels/grid.ron", 0x462511d27a7b1593),
    ("levels/heightmap.ron", 0xc141c47dbf8cd1d1),
    ("levels/jacksboro.ron", 0x0f8cd92f1768043c),
    ("levels/lax.ron", 0x5cda161c9adf5683),
    ("levels/mixed.ron", 0xfc21c25684f61a1c),
];

#[test]
fn shipped_levels_grow_exactly_the_pinned_worlds() {
    assert_eq!(
        MODEL_VERSION, 10,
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
