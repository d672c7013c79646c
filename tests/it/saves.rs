//! World saves: continuing a loaded world gives exactly the world that
//! running on gives, and bad files are refused without touching the world.

use std::path::Path;

use sprawl::io::save::{capture, load_into, parse_save, to_ron};
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::stats::CityStats;
use sprawl::sim::{SimClock, headless_app, step};

use crate::common::{grid, grow, small_level};

fn saved_text(ticks: u32) -> String {
    let app = grow(&small_level(), ticks);
    to_ron(&capture(app.world()).unwrap())
}

#[test]
fn loading_and_continuing_equals_running_on() {
    let straight = grow(&small_level(), 600);
    let text = saved_text(300);
    let save = parse_save(&text, Path::new("world.ron")).unwrap();
    let mut resumed = headless_app(Some(3));
    load_into(resumed.world_mut(), save, Path::new("world.ron")).unwrap();
    assert_eq!(resumed.world().resource::<SimClock>().tick, 300);
    step(&mut resumed, 300);
    assert_eq!(grid(&straight).digest(), grid(&resumed).digest());
    assert_eq!(
        straight.world().resource::<CityStats>(),
        resumed.world().resource::<CityStats>()
    );
    assert_eq!(resumed.world().resource::<SimClock>().tick, 600);
}

#[test]
fn a_save_round_trips_exactly() {
    let text = saved_text(200);
    let save = parse_save(&text, Path::new("w.ron")).unwrap();
    assert_eq!(to_ron(&save), text);
}

fn refused(text: &str) -> String {
    let mut app = grow(&small_level(), 50);
    let before = grid(&app).digest();
    let err = match parse_save(text, Path::new("bad.ron")) {
        Err(e) => e,
        Ok(save) => load_into(app.world_mut(), save, Path::new("bad.ron")).unwrap_err(),
    };
    assert_eq!(
        grid(&app).digest(),
        before,
        "the running world is untouched"
    );
    assert!(app.world().get_resource::<PatchGrid>().is_some());
    let m = err.to_string();
    assert!(m.starts_with("bad.ron"), "names the file: {m}");
    assert!(!m.contains('\n'), "one line: {m}");
    m
}

#[test]
fn another_format_version_is_refused() {
    let text = saved_text(20).replacen("version: 1,", "version: 7,", 1);
    assert!(refused(&text).contains("version 7"));
}

#[test]
fn a_truncated_file_is_refused() {
    let text = saved_text(20);
    let m = refused(&text[..text.len() / 2]);
    assert!(m.contains("not a valid world file"), "{m}");
}

#[test]
fn an_absurd_grid_size_is_refused_before_allocating() {
    let text = saved_text(20).replacen("width: 128,", "width: 4000000000,", 1);
    let m = refused(&text);
    assert!(m.contains("width 4000000000 is out of range"), "{m}");
}

#[test]
fn a_corrupt_layer_is_refused() {
    let text = saved_text(20);
    let start = text.find("density: \"").unwrap() + "density: \"".len();
    let mut bad = text.clone();
    bad.replace_range(start..start + 8, "");
    assert!(refused(&bad).contains("layer density"));
    let huge_stamp = text.replacen(" stamp_radius: 16,", " stamp_radius: 2000000000,", 1);
    assert!(
        huge_stamp != text,
        "the layout's stamp radius is in the file"
    );
    assert!(refused(&huge_stamp).contains("stamp radius"));
    let not_a_world = "(format: \"something-else\", version: 1, width: 10, height: 10)";
    assert!(refused(not_a_world).contains("not a Sprawl world file"));
}

#[test]
fn cli_run_writes_a_world_that_continues_exactly() {
    let base = std::env::temp_dir().join(format!("sprawl-save-{}", std::process::id()));
    let level = base.with_extension("ron");
    std::fs::create_dir_all(&base).unwrap();
    std::fs::write(
        &level,
        "(size: (96, 96), seed: 8, city_seeds: [(48, 48)], terrain: Generated((water_level: 0.2)))",
    )
    .unwrap();
    let run = |args: &[&str], out: &str| {
        let result = std::process::Command::new(env!("CARGO_BIN_EXE_sprawl"))
            .arg("run")
            .args(args)
            .args(["--quiet", "--out"])
            .arg(base.join(out))
            .output()
            .unwrap();
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
    };
    let level_arg = level.to_str().unwrap();
    run(&["--level", level_arg, "--ticks", "400"], "straight");
    run(&["--level", level_arg, "--ticks", "200"], "first");
    let saved = base.join("first/world.ron");
    run(
        &["--load", saved.to_str().unwrap(), "--ticks", "200"],
        "second",
    );
    let read = |p: &str| std::fs::read(base.join(p)).unwrap();
    assert_eq!(read("straight/map.png"), read("second/map.png"));
    assert_eq!(read("straight/world.ron"), read("second/world.ron"));
}

#[test]
fn autosaves_rotate_and_keep_the_last_few() {
    let dir = std::env::temp_dir().join(format!("sprawl-autosave-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut app = grow(&small_level(), 10);
    let mut ticks_saved = Vec::new();
    for _ in 0..5 {
        sprawl::io::save::autosave(app.world(), &dir, 3).unwrap();
        ticks_saved.push(app.world().resource::<SimClock>().tick);
        step(&mut app, 7);
    }
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["autosave-1.ron", "autosave-2.ron", "autosave-3.ron"]
    );
    for (n, tick) in [
        (1, ticks_saved[4]),
        (2, ticks_saved[3]),
        (3, ticks_saved[2]),
    ] {
        let save = sprawl::io::save::read_save(&dir.join(format!("autosave-{n}.ron"))).unwrap();
        assert_eq!(save.tick, tick, "autosave-{n} holds tick {tick}");
    }
}
