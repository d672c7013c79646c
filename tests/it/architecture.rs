//! Imports point one way: the model (`src/sim/`) reads no files and uses
//! nothing from the edges; the scene geometry (`src/scene/`) uses only the
//! model. Checked on the source text, file by file.

use std::path::Path;

/// Every `.rs` file under `dir`, with its text.
fn sources(dir: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![Path::new(dir).to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                out.push((path.display().to_string(), text));
            }
        }
    }
    out.sort();
    out
}

/// Lines of `files` that contain any of `forbidden` (comments included: a
/// doc may name another module only as prose, without its path).
fn offences(files: &[(String, String)], forbidden: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for (path, text) in files {
        for (n, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("//") {
                continue;
            }
            if let Some(f) = forbidden.iter().find(|f| line.contains(*f)) {
                found.push(format!("{path}:{}: uses {f}: {}", n + 1, line.trim()));
            }
        }
    }
    found
}

#[test]
fn the_model_reads_no_files_and_imports_nothing_from_the_edges() {
    let files = sources("src/sim");
    assert!(files.len() > 10, "the model's files are found");
    let bad = offences(
        &files,
        &[
            "crate::io",
            "crate::render",
            "crate::scene",
            "crate::ui",
            "crate::game",
            "crate::cli",
            "crate::bench",
            "std::fs",
            "File::",
            "image::",
            "std::env",
            "bevy::render",
            "bevy::pbr",
            "bevy_egui",
            "println!",
            "eprintln!",
        ],
    );
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_scene_geometry_uses_only_the_model() {
    let files = sources("src/scene");
    assert!(!files.is_empty());
    let bad = offences(
        &files,
        &[
            "crate::io",
            "crate::render",
            "crate::ui",
            "crate::game",
            "crate::cli",
            "crate::bench",
            "std::fs",
            "bevy::render",
            "bevy::pbr",
            "bevy_egui",
        ],
    );
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_model_calls_no_platform_dependent_float_functions() {
    // powf, exp, ln, sin and the like come from the platform's libm and may
    // differ between x86_64 and aarch64; the model uses the pinned `libm`
    // crate (or integer arithmetic). sqrt, floor, ceil, round and abs are
    // exactly rounded everywhere and allowed.
    let files = sources("src/sim");
    let bad = offences(
        &files,
        &[
            ".powf(",
            ".powi(",
            ".exp(",
            ".exp2(",
            ".exp_m1(",
            ".ln(",
            ".ln_1p(",
            ".log(",
            ".log2(",
            ".log10(",
            ".sin(",
            ".cos(",
            ".tan(",
            ".asin(",
            ".acos(",
            ".atan(",
            ".atan2(",
            ".sinh(",
            ".cosh(",
            ".tanh(",
            ".cbrt(",
            ".hypot(",
            ".sin_cos(",
        ],
    );
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
