//! Level files: every shipped level loads, and every kind of bad input gets
//! one clear error naming the file (with line:column for RON problems).

use std::path::{Path, PathBuf};

use sprawl::io::atomic::write_atomic;
use sprawl::io::level::{Level, LevelError};
use sprawl::sim::grid::MAX_GRID_SIDE;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sprawl-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn parse(text: &str) -> Result<Level, LevelError> {
    Level::parse(text, Path::new("levels/bad.ron"))
}

fn message(text: &str) -> String {
    let e = parse(text).expect_err("bad level is refused");
    let m = e.to_string();
    assert!(m.starts_with("levels/bad.ron"), "names the file: {m}");
    assert!(!m.contains('\n'), "one line: {m}");
    m
}

#[test]
fn shipped_levels_load_and_found_cities() {
    for name in ["default", "grid", "lax", "mixed", "heightmap"] {
        let path = PathBuf::from(format!("levels/{name}.ron"));
        let level = Level::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let mut app = sprawl::sim::headless_app(Some(1));
        sprawl::sim::setup::found_city(app.world_mut(), &level)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        sprawl::sim::step(&mut app, 50);
        let grid = app.world().resource::<sprawl::sim::grid::PatchGrid>();
        assert_eq!((grid.width(), grid.height()), level.size);
        assert!(grid.water.iter().any(|w| *w), "{name} has water");
    }
}

#[test]
fn a_level_may_give_only_a_terrain() {
    let level = parse("(terrain: Generated((seed: 2)))").unwrap();
    assert_eq!(level.size, (256, 256));
    assert_eq!(level.seeds(), vec![(128, 128)]);
    assert_eq!(level.params, sprawl::sim::params::SimParams::default());
}

#[test]
fn missing_file_is_reported() {
    let e = Level::load(Path::new("levels/does-not-exist.ron")).unwrap_err();
    let m = e.to_string();
    assert!(
        m.starts_with("levels/does-not-exist.ron: cannot read level file"),
        "{m}"
    );
}

#[test]
fn malformed_ron_gives_line_and_column() {
    let m = message("(\n  size: (64, 64),\n  seed: 3\n  name: \"x\",\n)");
    assert!(m.starts_with("levels/bad.ron:4:"), "{m}");
}

#[test]
fn unknown_field_is_named() {
    let m = message("(\n  sise: (64, 64),\n)");
    assert!(m.starts_with("levels/bad.ron:2:"), "{m}");
    assert!(m.contains("sise"), "{m}");
}

#[test]
fn unknown_parameter_is_named() {
    let m = message("(params: (extendors: 3))");
    assert!(m.contains("extendors"), "{m}");
}

#[test]
fn wrong_type_is_reported() {
    let m = message("(size: (\"wide\", 64))");
    assert!(m.starts_with("levels/bad.ron:1:"), "{m}");
}

#[test]
fn grid_size_zero_and_too_large_are_refused() {
    assert!(message("(size: (0, 64))").contains("out of range"));
    let big = format!("(size: ({}, 64))", MAX_GRID_SIDE + 1);
    assert!(message(&big).contains("out of range"));
}

#[test]
fn negative_radius_is_refused() {
    let m = message("(params: (road_stamp_radius: -4))");
    assert!(m.starts_with("levels/bad.ron:1:"), "{m}");
    let m = message("(zones: [(area: Circle(centre: (5, 5), radius: -2.0), zone: NoBuild)])");
    assert!(m.contains("radius"), "{m}");
}

#[test]
fn nan_is_refused() {
    let m = message("(params: (connector_k: NaN))");
    assert!(m.contains("connector_k"), "{m}");
    let m = message("(params: (value: (water: NaN)))");
    assert!(m.contains("water"), "{m}");
}

#[test]
fn seed_outside_the_map_is_refused() {
    let m = message("(size: (64, 64), city_seeds: [(10, 10), (64, 3)])");
    assert!(m.contains("city_seeds[1]"), "{m}");
}

#[test]
fn water_level_outside_the_terrain_is_refused() {
    let m = message("(terrain: Generated((water_level: 1.5)))");
    assert!(m.contains("water_level"), "{m}");
    let m = message("(terrain: Heightmap((path: \"x.png\", water_level: -0.1)))");
    assert!(m.contains("water_level"), "{m}");
}

#[test]
fn seed_on_water_is_refused_when_founding() {
    let mut level = Level::default();
    level.size = (64, 64);
    level.terrain =
        sprawl::io::level::TerrainSource::Generated(sprawl::io::level::GeneratedTerrain {
            water_level: 1.0,
            ..Default::default()
        });
    let mut app = sprawl::sim::headless_app(Some(1));
    let e = sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap_err();
    assert!(e.contains("on water"), "{e}");
    // Levels made in code are validated too: no panic on a seed off the map.
    level.city_seeds = vec![(200, 5)];
    let e = sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap_err();
    assert!(e.contains("outside"), "{e}");
}

#[test]
fn heightmap_that_is_not_an_image_is_refused() {
    let dir = temp_dir("not-image");
    std::fs::write(dir.join("fake.png"), b"this is not a png").unwrap();
    let level_path = dir.join("level.ron");
    std::fs::write(
        &level_path,
        "(terrain: Heightmap((path: \"fake.png\", water_level: 0.3)))",
    )
    .unwrap();
    // Refused when the level is read, before any city is founded.
    let e = Level::load(&level_path).unwrap_err().to_string();
    assert!(
        e.contains("level.ron") && e.contains("fake.png") && e.contains("not a readable image"),
        "{e}"
    );
    assert!(!e.contains('\n'), "{e}");
}

#[test]
fn heightmap_is_resampled_to_the_grid() {
    let mut level = Level::load(Path::new("levels/heightmap.ron")).unwrap();
    level.size = (100, 60);
    level.city_seeds = vec![(50, 30)];
    let mut app = sprawl::sim::headless_app(Some(1));
    sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
    let grid = app.world().resource::<sprawl::sim::grid::PatchGrid>();
    assert_eq!(grid.len(), 6000);
    let (lo, hi) = grid
        .elevation
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), e| (lo.min(*e), hi.max(*e)));
    assert!(
        lo < 5.0 && hi > 60.0,
        "the 16-bit range maps onto the relief: {lo}..{hi}"
    );
}

#[test]
fn atomic_write_keeps_the_old_file_when_it_fails() {
    let dir = temp_dir("atomic");
    let good = dir.join("map.png");
    write_atomic(&good, b"good").unwrap();
    assert_eq!(std::fs::read(&good).unwrap(), b"good");
    // A directory where the file should go: the rename fails, nothing is left behind.
    let blocked = dir.join("blocked");
    std::fs::create_dir_all(blocked.join("inner")).unwrap();
    assert!(write_atomic(&blocked, b"new").is_err());
    assert!(blocked.is_dir());
    write_atomic(&good, b"better").unwrap();
    assert_eq!(std::fs::read(&good).unwrap(), b"better");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temp files left: {leftovers:?}");
}

#[test]
fn coordinates_far_off_the_map_are_refused() {
    let m = message("(params: (grid_origin: Some((2147483647, 0))))");
    assert!(m.contains("grid_origin"), "{m}");
    let m = message("(zones: [(area: Circle(centre: (5, 5), radius: 1e30), zone: NoBuild)])");
    assert!(m.contains("radius"), "{m}");
    let m = message("(zones: [(area: Rect(min: (-2147483648, 0), max: (5, 5)), zone: NoBuild)])");
    assert!(m.contains("too far off the map"), "{m}");
}

#[test]
fn the_readme_lists_every_parameter_with_its_default_and_range() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let mut defaults = sprawl::sim::params::SimParams::default();
    let mut missing = Vec::new();
    for f in defaults.fields_mut() {
        let row = format!("| `{}` | {} | {} |", f.name, f.value_text(), f.range_text());
        if !readme.contains(&row) {
            missing.push(row);
        }
    }
    assert!(
        missing.is_empty(),
        "README rows missing or stale:\n{}",
        missing.join("\n")
    );
}

#[test]
fn every_parameter_out_of_range_is_refused_naming_it_and_its_range() {
    use sprawl::sim::params::{ParamSlot, SimParams};
    let mut probe = SimParams::default();
    let names: Vec<(&str, f32, f32, bool)> = probe
        .fields_mut()
        .iter()
        .filter(|f| !matches!(f.slot, ParamSlot::Bool(_)))
        .map(|f| (f.name, f.min, f.max, matches!(f.slot, ParamSlot::F32(_))))
        .collect();
    let mut checked = 0;
    for (name, min, max, real) in names {
        for bad in [max + 1.0, min - 1.0] {
            if !real && bad < 0.0 {
                continue;
            }
            let mut p = SimParams::default();
            for mut f in p.fields_mut() {
                if f.name == name {
                    match &mut f.slot {
                        ParamSlot::U32(v) => **v = bad as u32,
                        ParamSlot::U16(v) => **v = bad as u16,
                        ParamSlot::F32(v) => **v = bad,
                        ParamSlot::Bool(_) => {}
                    }
                }
            }
            let m = p.validate().unwrap_err();
            assert!(m.contains(&format!("params.{name} = ")), "{m}");
            assert!(m.contains("expected"), "{m}");
            let mut clamped = p.clone();
            let said = clamped.clamp_to_ranges();
            assert!(
                !said.is_empty() && clamped.validate().is_ok(),
                "{name}: {said:?}"
            );
            checked += 1;
        }
    }
    println!("{checked} out-of-range values refused and clamped");
    assert!(checked > 60);
}

#[test]
fn a_level_asking_for_a_billion_steps_is_refused() {
    let m = Level::parse(
        "(params: (extender_steps: 1000000000))",
        std::path::Path::new("steps.ron"),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        m,
        "steps.ron: invalid level: params.extender_steps = 1000000000 is out of range (expected 1 to 20)"
    );
}

#[test]
fn the_old_slope_field_is_migrated_to_a_grade_with_a_note() {
    let level = Level::parse(
        "(params: (max_road_slope: 2.0))",
        std::path::Path::new("old.ron"),
    )
    .unwrap();
    assert_eq!(level.params.max_road_grade, 20.0);
    assert_eq!(level.params.legacy_max_road_slope, None);
    assert_eq!(level.notes.len(), 1);
    assert!(
        level.notes[0].contains("max_road_grade 20 %"),
        "{:?}",
        level.notes
    );
    // Written back, only the new field appears.
    let text = ron::to_string(&level.params).unwrap();
    assert!(
        text.contains("max_road_grade:20") && !text.contains("max_road_slope"),
        "{text}"
    );
    // Today's field needs no note.
    let level = Level::parse(
        "(params: (max_road_grade: 12.0))",
        std::path::Path::new("new.ron"),
    )
    .unwrap();
    assert!(level.notes.is_empty());
}
