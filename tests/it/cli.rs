//! The `sprawl` binary, driven as a user would.

use std::path::PathBuf;
use std::process::Command;

fn sprawl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sprawl"))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sprawl-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn run_writes_map_and_stats() {
    let out = out_dir("run");
    let level = out.with_extension("ron");
    std::fs::write(
        &level,
        "(size: (96, 80), seed: 4, city_seeds: [(48, 40)], terrain: Generated((water_level: 0.2)))",
    )
    .unwrap();
    let result = sprawl()
        .args(["run", "--level"])
        .arg(&level)
        .args([
            "--ticks",
            "300",
            "--stats-every",
            "50",
            "--scale",
            "2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{stderr}");
    assert!(
        stderr.contains("tick 300/300"),
        "progress on stderr: {stderr}"
    );
    let map = image::open(out.join("map.png")).expect("map.png is a PNG");
    assert_eq!((map.width(), map.height()), (192, 160));
    let csv = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("tick,road_patches,residential_buildings,commercial_buildings,residential_population,commercial_population"));
    let ticks: Vec<u32> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(ticks, vec![1, 50, 100, 150, 200, 250, 300]);
    let last: Vec<u64> = lines
        .last()
        .unwrap()
        .split(',')
        .filter_map(|v| v.parse().ok())
        .collect();
    assert!(
        last[1] > 17 && last[2] > 0,
        "roads and buildings grew: {last:?}"
    );
}

#[test]
fn map_uses_the_papers_palette() {
    let out = out_dir("palette");
    let result = sprawl()
        .args([
            "run",
            "--level",
            "levels/default.ron",
            "--ticks",
            "800",
            "--scale",
            "1",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let map = image::open(out.join("map.png")).unwrap().to_rgb8();
    let (mut red, mut blue_building, mut gray) = (0, 0, 0);
    for p in map.pixels() {
        let [r, g, b] = p.0;
        if r > 150 && g < 120 && b < 120 {
            red += 1;
        }
        if b > 180 && r < 150 && g < 170 && b > r + 60 {
            blue_building += 1;
        }
        if r == g && g == b && (100..=140).contains(&r) {
            gray += 1;
        }
    }
    assert!(
        red > 200 && blue_building > 30 && gray > 200,
        "red {red}, blue {blue_building}, gray {gray}"
    );
}

#[test]
fn bad_level_fails_with_one_line_and_keeps_old_outputs() {
    let out = out_dir("bad");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("map.png"), b"previous good map").unwrap();
    let level = out.join("bad.ron");
    std::fs::write(
        &level,
        "(size: (64, 64),\n params: (service_distance: \"far\"))",
    )
    .unwrap();
    let result = sprawl()
        .args(["run", "--level"])
        .arg(&level)
        .args(["--ticks", "10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!result.status.success());
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(
        stderr.starts_with(&format!("error: {}:2:", level.display())),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(out.join("map.png")).unwrap(),
        b"previous good map"
    );
}

#[test]
fn missing_level_fails_cleanly() {
    let result = sprawl()
        .args([
            "run",
            "--level",
            "nope.ron",
            "--ticks",
            "1",
            "--out",
            "/tmp/sprawl-never",
        ])
        .output()
        .unwrap();
    assert_eq!(result.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        stderr.starts_with("error: nope.ron: cannot read level file"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
}

#[test]
fn help_documents_every_command_and_flag() {
    let top = sprawl().arg("--help").output().unwrap();
    let top = String::from_utf8_lossy(&top.stdout);
    assert!(
        top.contains("run") && top.contains("--level") && top.contains("--quit-after-secs"),
        "{top}"
    );
    let run = sprawl().args(["run", "--help"]).output().unwrap();
    let run = String::from_utf8_lossy(&run.stdout);
    for flag in [
        "--level",
        "--ticks",
        "--out",
        "--seed",
        "--stats-every",
        "--scale",
        "--threads",
        "--quiet",
    ] {
        assert!(run.contains(flag), "run --help documents {flag}: {run}");
    }
}

#[test]
fn stats_csv_keeps_every_row_while_the_saved_history_is_thinned() {
    let out = out_dir("long-stats");
    let level = out.with_extension("ron");
    std::fs::write(
        &level,
        "(size: (64, 64), seed: 4, city_seeds: [(32, 32)], terrain: Generated((water_level: 0.1)), params: (residential_developers: 6, commercial_developers: 3))",
    )
    .unwrap();
    let result = sprawl()
        .args(["run", "--quiet", "--level"])
        .arg(&level)
        .args(["--ticks", "2600", "--stats-every", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let csv = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let ticks: Vec<u32> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(
        ticks,
        (1..=2600).collect::<Vec<u32>>(),
        "a row for every tick"
    );
    let save = sprawl::io::save::read_save(&out.join("world.ron")).unwrap();
    let kept = save.history.rows.len();
    println!(
        "stats.csv: {} rows; world.ron history: {kept} rows (stride {})",
        ticks.len(),
        save.history.stride
    );
    assert!(
        (1000..=sprawl::sim::stats::HISTORY_CAP).contains(&kept),
        "{kept}"
    );
}

#[test]
fn batch_grows_one_city_per_seed_and_shards_merge_into_the_same_summary() {
    let out = out_dir("batch");
    let level = out.with_extension("ron");
    std::fs::write(
        &level,
        "(size: (64, 64), city_seeds: [(32, 32)], terrain: Generated((water_level: 0.15)))",
    )
    .unwrap();
    let run = |args: &[&str]| {
        let result = sprawl().arg("batch").args(args).output().unwrap();
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
    };
    let l = level.to_str().unwrap();
    let whole = out.join("whole");
    let common = [
        "--level",
        l,
        "--seeds",
        "3..6",
        "--ticks",
        "300",
        "--terrain-seeds",
    ];
    run(&[
        &common[..],
        &["--jobs", "2", "--out", whole.to_str().unwrap()],
    ]
    .concat());
    let summary = std::fs::read_to_string(whole.join("summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    assert!(lines[0].starts_with("seed,terrain_seed,tick,road_patches,"));
    let seeds: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(seeds, ["3", "4", "5", "6", "mean", "sd", "p10", "p90"]);
    // metrics.json's figures follow the stats columns.
    assert!(
        lines[0].contains(",streets.nodes,streets.edges,streets.streets_per_node_mean,"),
        "{}",
        lines[0]
    );
    let header: Vec<&str> = lines[0].split(',').collect();
    let nodes = header.iter().position(|h| *h == "streets.nodes").unwrap();
    let metrics: sprawl::sim::city_metrics::CityMetrics =
        serde_json::from_str(&std::fs::read_to_string(whole.join("seed-4/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(
        lines[2].split(',').nth(nodes).unwrap(),
        metrics.streets.nodes.to_string()
    );
    // Each city is exactly the one `sprawl run` grows with that seed.
    let single = out.join("single");
    let result = sprawl()
        .args([
            "run",
            "--quiet",
            "--level",
            l,
            "--seed",
            "5",
            "--terrain-seed",
            "5",
        ])
        .args(["--ticks", "300", "--stats-every", "100", "--out"])
        .arg(&single)
        .output()
        .unwrap();
    assert!(result.status.success());
    assert_eq!(
        std::fs::read(single.join("world.ron")).unwrap(),
        std::fs::read(whole.join("seed-5/world.ron")).unwrap()
    );
    // The figures' mean matches the seed rows.
    let column = |k: usize| -> Vec<f64> {
        lines[1..5]
            .iter()
            .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
            .collect()
    };
    let roads = column(3);
    let mean: f64 = lines[5].split(',').nth(3).unwrap().parse().unwrap();
    assert!(
        (mean - roads.iter().sum::<f64>() / 4.0).abs() < 1e-3,
        "{mean} vs {roads:?}"
    );
    // Two shards, merged, give the same summary.
    for i in 0..2 {
        let shard = format!("{i}/2");
        let dir = out.join(format!("shard-{i}"));
        run(&[
            &common[..],
            &["--shard", &shard, "--out", dir.to_str().unwrap()],
        ]
        .concat());
    }
    let merged = out.join("merged");
    run(&[
        "--merge",
        out.join("shard-0").to_str().unwrap(),
        out.join("shard-1").to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(
        std::fs::read_to_string(merged.join("summary.csv")).unwrap(),
        summary,
        "merged shards equal the whole batch"
    );
    assert!(out.join("shard-0/seed-3").is_dir() && out.join("shard-1/seed-4").is_dir());
    assert!(
        !out.join("shard-0/seed-4").exists(),
        "a shard runs only its own seeds"
    );
}

#[test]
fn batch_refuses_bad_input_in_one_line() {
    for (args, expect) in [
        (
            vec![
                "--level",
                "levels/default.ron",
                "--seeds",
                "5..1",
                "--ticks",
                "10",
            ],
            "must run upwards",
        ),
        (
            vec![
                "--level",
                "levels/default.ron",
                "--seeds",
                "1..2",
                "--ticks",
                "10",
                "--shard",
                "2/2",
            ],
            "0 <= I < N",
        ),
        (
            vec![
                "--level",
                "levels/heightmap.ron",
                "--seeds",
                "1..2",
                "--ticks",
                "10",
                "--terrain-seeds",
            ],
            "needs a level with generated terrain",
        ),
        (
            vec!["--merge", "/nonexistent/sprawl-dir"],
            "cannot read folder",
        ),
    ] {
        let out = out_dir("batch-bad");
        let result = sprawl()
            .arg("batch")
            .args(&args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success(), "{args:?}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}

#[test]
fn run_writes_metrics_json_and_metrics_prints_the_same_figures() {
    let out = out_dir("metrics");
    let level = out.with_extension("ron");
    std::fs::write(
        &level,
        "(size: (96, 96), seed: 2, city_seeds: [(48, 48)], terrain: Generated((water_level: 0.15)))",
    )
    .unwrap();
    let result = sprawl()
        .args(["run", "--quiet", "--level"])
        .arg(&level)
        .args(["--ticks", "600", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    let written: sprawl::sim::city_metrics::CityMetrics = serde_json::from_str(&text).unwrap();
    assert_eq!(written.model_version, sprawl::sim::MODEL_VERSION);
    assert_eq!(written.tick, 600);
    assert!(written.streets.nodes > 10, "{written:?}");
    // `sprawl metrics` on the saved world measures the very same city.
    let printed = sprawl()
        .args(["metrics", "--json", "--load"])
        .arg(out.join("world.ron"))
        .output()
        .unwrap();
    assert!(
        printed.status.success(),
        "{}",
        String::from_utf8_lossy(&printed.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&printed.stdout), text);
    let table = sprawl()
        .args(["metrics", "--load"])
        .arg(out.join("world.ron"))
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&table.stdout);
    assert!(
        table.contains("streets per node (mean)") && table.contains("trip circuity"),
        "{table}"
    );
    // A file that is not a world: one line naming it, non-zero exit.
    let bad = out.join("bad.ron");
    std::fs::write(&bad, "(format: \"nope\")").unwrap();
    let result = sprawl()
        .args(["metrics", "--load"])
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(!result.status.success());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("bad.ron") && !stderr.contains("panicked"),
        "{stderr}"
    );
}
