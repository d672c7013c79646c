//! The real renderer, offscreen: `sprawl shot` draws a small grown city and
//! the picture must show a city in the land-use colours, not a blank frame.
//! Needs Vulkan (software lavapipe is enough: package mesa-vulkan-drivers).

use std::process::Command;

#[test]
fn shot_renders_a_city_in_land_use_colours() {
    let dir = std::env::temp_dir().join(format!("sprawl-shot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("city.png");
    // A dry map, so any saturated blue in the picture is a commercial block.
    let level = dir.join("dry.ron");
    std::fs::write(
        &level,
        "(size: (128, 128), seed: 2, terrain: Generated((seed: 4, water_level: 0.0, relief: 30.0)))",
    )
    .unwrap();
    let result = Command::new(env!("CARGO_BIN_EXE_sprawl"))
        .args(["shot", "--ticks", "1200", "--size", "480x300"])
        .args(["--view", "overview", "--level"])
        .arg(&level)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let img = image::open(&out).expect("a PNG").to_rgb8();
    assert_eq!(img.dimensions(), (480, 300));
    let (mut red, mut blue, mut green, mut dark) = (0u32, 0u32, 0u32, 0u32);
    for p in img.pixels() {
        let [r, g, b] = p.0.map(|v| v as i32);
        if r > g + 50 && r > b + 50 {
            red += 1;
        }
        if b > 150 && b > r + 70 && b > g + 45 {
            blue += 1;
        }
        if g > r + 20 && g > b + 10 {
            green += 1;
        }
        if r + g + b < 30 {
            dark += 1;
        }
    }
    let n = 480 * 300;
    println!("red {red} blue {blue} green {green} dark {dark} of {n}");
    assert!(dark < n / 2, "not a black frame");
    assert!(red > n / 50, "residential blocks visible: {red}");
    assert!(blue > n / 200, "commercial blocks visible: {blue}");
    assert!(green > n / 20, "terrain visible: {green}");
}

#[test]
fn shot_reports_bad_input_in_one_line() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_sprawl"))
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&[
        "shot",
        "--level",
        "nope.ron",
        "--ticks",
        "1",
        "--out",
        "/tmp/x.png",
    ]);
    assert_eq!(code, Some(1));
    assert!(
        err.starts_with("error: nope.ron: cannot read level file"),
        "{err}"
    );
    let (code, err) = run(&[
        "shot",
        "--level",
        "levels/default.ron",
        "--ticks",
        "1",
        "--size",
        "12x9000",
        "--out",
        "/tmp/x.png",
    ]);
    assert_eq!(code, Some(2), "clap refuses the size: {err}");
    assert!(err.contains("16 to 8192"), "{err}");
    let (code, err) = run(&[
        "shot",
        "--level",
        "levels/default.ron",
        "--ticks",
        "1",
        "--out",
        "/no/such/dir/x.png",
    ]);
    assert_eq!(code, Some(1));
    assert!(err.contains("/no/such/dir"), "{err}");
}
