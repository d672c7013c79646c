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
    let notes = load_into(resumed.world_mut(), save, Path::new("world.ron")).unwrap();
    assert!(
        notes.is_empty(),
        "a current file loads without notes: {notes:?}"
    );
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
    let text = saved_text(20).replacen("version: 3,", "version: 7,", 1);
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
    assert!(refused(&huge_stamp).contains("layout.stamp_radius"));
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

/// The save text with the number right after the first `key` set to `value`.
fn set_number(text: &str, key: &str, value: &str) -> String {
    let a = text
        .find(key)
        .unwrap_or_else(|| panic!("the file holds `{key}`"))
        + key.len();
    let len = text[a..]
        .find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '.'))
        .unwrap();
    format!("{}{value}{}", &text[..a], &text[a + len..])
}

/// The save text with one field's value replaced (the first occurrence of `from`).
fn edited(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the file holds `{from}`");
    text.replacen(from, to, 1)
}

#[test]
fn well_formed_files_with_wrong_values_are_refused_naming_the_field() {
    let text = saved_text(120);
    let save = parse_save(&text, Path::new("w.ron")).unwrap();
    let seed = save.layout.spawn_points[0];
    let seeds = format!(
        "spawn_points: [\n            ({}, {}),\n        ]",
        seed.x, seed.y
    );
    let seeds = if text.contains(&seeds) {
        seeds
    } else {
        format!("spawn_points: [({}, {})]", seed.x, seed.y)
    };
    let terrain = grow(&small_level(), 1);
    let g = grid(&terrain);
    let wet = g.position((0..g.len()).find(|&i| g.water[i]).unwrap());
    let cases = [
        (
            edited(&text, &seeds, "spawn_points: []"),
            "layout.spawn_points is empty",
        ),
        (
            edited(&text, &seeds, "spawn_points: [(500, 3)]"),
            "layout.spawn_points[0]",
        ),
        (
            edited(
                &text,
                &seeds,
                &format!("spawn_points: [({}, {})]", wet.x, wet.y),
            ),
            "is on water",
        ),
        (
            set_number(&text, "grid_origin: (", "900000"),
            "layout.grid_origin",
        ),
        (
            set_number(&text, "next_id: ", "9999999999999999"),
            "registry.next_id",
        ),
        (set_number(&text, "tick: ", "4000000000"), "tick 4000000000"),
        (
            edited(&text, "extender_steps: 12,", "extender_steps: 1000000000,"),
            "params.extender_steps",
        ),
        (
            edited(&text, "max_density: 24,", "max_density: 0,"),
            "params.max_density",
        ),
    ];
    for (bad, field) in cases {
        println!("expecting a refusal naming {field}");
        let m = refused(&bad);
        assert!(m.contains(field), "names {field}: {m}");
    }
}

#[test]
fn agents_off_the_map_or_sharing_an_id_are_refused() {
    let text = saved_text(120);
    let save = parse_save(&text, Path::new("w.ron")).unwrap();
    let mut off = save.clone();
    off.agents[3].position = (-4, 10);
    assert!(refused(&to_ron(&off)).contains("agents[3].position (-4, 10) is off the 128x128 map"));
    let mut twice = save.clone();
    let copy = twice.agents[0].clone();
    twice.agents.push(copy);
    let m = refused(&to_ron(&twice));
    assert!(m.contains("used twice"), "{m}");
    let mut unborn = save.clone();
    unborn.registry.next_id = 2;
    assert!(refused(&to_ron(&unborn)).contains("registry.next_id"));
}

#[test]
fn layer_values_out_of_range_are_refused() {
    let text = saved_text(300);
    let save = parse_save(&text, Path::new("w.ron")).unwrap();
    let n = 128 * 128;
    // A building far above the hard density cap.
    let grid_text = |name: &str| {
        let key = format!("{name}: \"");
        let a = text.find(&key).unwrap() + key.len();
        let b = a + text[a..].find('"').unwrap();
        (a, b)
    };
    use base64::Engine;
    let b64 = base64::engine::general_purpose::STANDARD;
    let change = |name: &str, width: usize, f: &dyn Fn(&mut Vec<u8>)| {
        let (a, b) = grid_text(name);
        let mut bytes = b64.decode(&text[a..b]).unwrap();
        assert_eq!(bytes.len(), n * width);
        f(&mut bytes);
        format!("{}{}{}", &text[..a], b64.encode(bytes), &text[b..])
    };
    let built = (0..n)
        .find(|&i| {
            let (a, b) = grid_text("density");
            let d = b64.decode(&text[a..b]).unwrap();
            d[2 * i] > 0
        })
        .unwrap();
    let too_dense = change("density", 2, &|d| {
        d[2 * built] = 0xff;
        d[2 * built + 1] = 0x00;
    });
    assert!(refused(&too_dense).contains("layer density"));
    let far_plot = change("plot_id", 4, &|d| {
        d[4 * built..4 * built + 4].copy_from_slice(&900_000u32.to_le_bytes());
    });
    let m = refused(&far_plot);
    assert!(m.contains("layers.plot_id") && m.contains("900000"), "{m}");
    let unbuilt = change("land_use", 1, &|d| d[built] = 0);
    assert!(refused(&unbuilt).contains("layers.land_use"));
    let future = change("tick_built", 4, &|d| {
        d[4 * built..4 * built + 4].copy_from_slice(&5_000u32.to_le_bytes());
    });
    assert!(refused(&future).contains("layer tick_built"));
    assert!(save.stats.total_built_patches() > 0);
}

#[test]
fn derived_layers_are_recomputed_not_stored() {
    let app = grow(&small_level(), 300);
    let text = to_ron(&capture(app.world()).unwrap());
    for derived in [
        "road_distance",
        "road_count",
        "water_distance",
        "developed_distance",
    ] {
        assert!(
            !text.contains(&format!("{derived}:")),
            "{derived} is not stored"
        );
    }
    let mut loaded = headless_app(Some(1));
    load_into(
        loaded.world_mut(),
        parse_save(&text, Path::new("w.ron")).unwrap(),
        Path::new("w.ron"),
    )
    .unwrap();
    let (a, b) = (grid(&app), grid(&loaded));
    assert_eq!(a.road_distance, b.road_distance);
    assert_eq!(a.road_count, b.road_count);
    assert_eq!(a.water_distance, b.water_distance);
    assert_eq!(a.developed_distance, b.developed_distance);
    assert_eq!(a.digest(), b.digest());
}

/// A version 1 file as that version wrote it: every derived layer stored,
/// no `developed` record, and the seeds also in the agent registry.
fn as_version_1(app: &bevy::prelude::App) -> String {
    use base64::Engine;
    let b64 = base64::engine::general_purpose::STANDARD;
    let g = grid(app);
    // (The lot layers of version 3 stay: a version 1 file of a city grown
    // under lots, read through version 1's derived layers.)
    let text = to_ron(&capture(app.world()).unwrap()).replacen("version: 3,", "version: 1,", 1);
    let a = text.find("developed: \"").unwrap();
    let b = a + text[a..].find('\n').unwrap() + 1;
    let line_start = text[..a].rfind('\n').unwrap() + 1;
    let indent = &text[line_start..a];
    let u16s = |v: &[u16]| b64.encode(v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
    let mut derived = String::new();
    for (name, layer) in [
        ("water_distance", &g.water_distance),
        ("road_distance", &g.road_distance),
        ("road_count", &g.road_count),
        ("developed_distance", &g.developed_distance),
    ] {
        derived.push_str(&format!("{name}: \"{}\",\n{indent}", u16s(layer)));
    }
    let text = format!(
        "{}{}{}",
        &text[..a],
        derived.trim_end_matches(indent),
        &text[b..]
    );
    let seeds: Vec<String> = app
        .world()
        .resource::<sprawl::sim::setup::CityLayout>()
        .spawn_points
        .iter()
        .map(|p| format!("({}, {})", p.x, p.y))
        .collect();
    let r = text.find("registry: (").unwrap() + "registry: (".len();
    format!(
        "{}spawn_points: [{}], {}",
        &text[..r],
        seeds.join(", "),
        &text[r..]
    )
}

#[test]
fn a_version_1_file_loads_says_so_and_continues_exactly() {
    let straight = grow(&small_level(), 600);
    let half = grow(&small_level(), 300);
    let v1 = as_version_1(&half);
    assert!(
        v1.contains("version: 1,")
            && v1.contains("road_distance: \"")
            && !v1.contains("developed: \"")
    );
    let save = parse_save(&v1, Path::new("old.ron")).unwrap();
    let mut resumed = headless_app(Some(1));
    let notes = load_into(resumed.world_mut(), save, Path::new("old.ron")).unwrap();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].contains("version 1"), "{notes:?}");
    step(&mut resumed, 300);
    assert_eq!(grid(&straight).digest(), grid(&resumed).digest());
    // Saved again, it is a version 3 file.
    let again = to_ron(&capture(resumed.world()).unwrap());
    assert!(again.contains("version: 3,"));
}

#[test]
fn the_history_stays_bounded_and_thins_evenly() {
    use sprawl::sim::stats::{HISTORY_CAP, StatsHistory};
    let mut level = small_level();
    level.params.residential_developers = 4;
    level.params.commercial_developers = 2;
    let mut app = headless_app(Some(1));
    sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
    app.world_mut().resource_mut::<StatsHistory>().every = 1;
    step(&mut app, 3 * HISTORY_CAP as u32);
    let h = app.world().resource::<StatsHistory>();
    assert!(h.rows.len() <= HISTORY_CAP, "{} rows", h.rows.len());
    assert!(h.rows.len() >= HISTORY_CAP / 2, "{} rows", h.rows.len());
    assert_eq!(h.rows[0].tick, 1, "the first row is kept");
    assert_eq!(h.samples, 3 * HISTORY_CAP as u64);
    let gaps: Vec<u32> = h.rows.windows(2).map(|w| w[1].tick - w[0].tick).collect();
    assert!(
        gaps.iter().all(|g| *g <= h.stride),
        "no gap wider than the stride {}",
        h.stride
    );
    println!(
        "{} samples kept as {} rows, stride {}",
        h.samples,
        h.rows.len(),
        h.stride
    );
}

#[test]
fn a_version_1_file_written_by_the_old_build_loads_exactly_and_runs_on() {
    // tests/data/world-v1-*.ron were written by the version 1 build (see
    // tests/data/v1-level.ron), at 300 ticks and at 600.
    for name in ["world-v1-300.ron", "world-v1-600.ron"] {
        let path = Path::new("tests/data").join(name);
        let mut app = headless_app(Some(1));
        let notes = sprawl::io::save::load_world(app.world_mut(), &path).unwrap();
        assert_eq!(
            notes.len(),
            4,
            "the format, slope, plot-size and model notes only: {notes:?}"
        );
        assert!(
            notes
                .iter()
                .any(|n| n.contains("max_plot_side 3 is dropped"))
        );
        assert!(notes[0].contains("version 1 world file"), "{notes:?}");
        assert!(
            notes
                .iter()
                .any(|n| n.contains("model version 1") && n.contains("does not continue exactly")),
            "says the rules changed: {notes:?}"
        );
        // The old slope limit, 3 m a patch, is the same rise per run in percent.
        assert!(
            notes.iter().any(|n| n.contains("max_road_grade 30 %")),
            "{notes:?}"
        );
        let params = app.world().resource::<sprawl::sim::params::SimParams>();
        assert_eq!(params.max_road_grade, 30.0);
        // The derived layers recomputed on load matched the ones the old
        // build stored (no note says otherwise), and the totals matched.
        let before = app.world().resource::<CityStats>().clone();
        step(&mut app, 100);
        let after = app.world().resource::<CityStats>();
        assert!(after.road_patches >= before.road_patches);
        assert!(after.total_population() >= before.total_population());
    }
}
