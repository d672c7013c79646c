//! The real game window, under a virtual X server (xvfb-run) with software
//! Vulkan: it opens, grows the city, draws the status, saves a screenshot of
//! itself and exits cleanly.

use std::process::Command;

#[test]
fn the_game_window_runs_and_exits_cleanly() {
    let dir = std::env::temp_dir().join(format!("sprawl-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("window.png");
    let result = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_sprawl"))
        .args([
            "--level",
            "levels/default.ron",
            "--quit-after-secs",
            "8",
            "--screenshot-on-quit",
        ])
        .arg(&shot)
        .output()
        .expect("xvfb-run is installed (package xvfb)");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "game failed: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let img = image::open(&shot)
        .expect("the window saved a screenshot")
        .to_rgb8();
    assert_eq!(img.dimensions(), (1280, 800));
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        distinct.len() > 500,
        "a real scene, not a flat frame: {} colours",
        distinct.len()
    );
}
