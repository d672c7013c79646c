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

/// The code of a file with comments removed and whitespace squeezed out,
/// and every `use a::{b, c::{d}}` group written out as `a::b`, `a::c::d`, so
/// that a check for `crate::io` also sees `use crate::{io, ..}` and
/// `crate :: io` spread over lines.
fn normalised(text: &str) -> String {
    let code: String = text
        .lines()
        .map(|l| match l.find("//") {
            Some(k) => &l[..k],
            None => l,
        })
        .collect::<Vec<_>>()
        .join(" ");
    let squeezed: String = code.chars().filter(|c| !c.is_whitespace()).collect();
    let mut out = squeezed.clone();
    // Expand brace groups in paths, innermost first.
    while let Some(open) = out.find("::{") {
        let start = out[..open]
            .rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .map_or(0, |k| k + 1);
        let prefix = out[start..open].to_string();
        let mut depth = 0;
        let mut close = open + 2;
        for (k, c) in out[open + 2..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = open + 2 + k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let inner = out[open + 3..close].to_string();
        let mut parts = Vec::new();
        let (mut level, mut last) = (0, 0);
        for (k, c) in inner.char_indices() {
            match c {
                '{' => level += 1,
                '}' => level -= 1,
                ',' if level == 0 => {
                    parts.push(inner[last..k].to_string());
                    last = k + 1;
                }
                _ => {}
            }
        }
        parts.push(inner[last..].to_string());
        let expanded: Vec<String> = parts
            .iter()
            .filter(|p| !p.is_empty())
            .map(|p| format!("{prefix}::{p}"))
            .collect();
        out = format!(
            "{}{};{}",
            &out[..start],
            expanded.join(";"),
            &out[close + 1..]
        );
    }
    out
}

/// Files of `files` whose code uses any of `forbidden` (after [`normalised`]).
fn offences(files: &[(String, String)], forbidden: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for (path, text) in files {
        let code = normalised(text);
        for f in forbidden {
            let f: String = f.chars().filter(|c| !c.is_whitespace()).collect();
            if code.contains(&f) {
                found.push(format!("{path}: uses {f}"));
            }
        }
    }
    found
}

#[test]
fn the_check_sees_grouped_and_spread_imports() {
    let files = vec![
        (
            "a.rs".to_string(),
            "use crate::{\n    io::level,\n    sim::grid,\n};".to_string(),
        ),
        (
            "b.rs".to_string(),
            "fn f() { crate :: io\n ::save::x(); }".to_string(),
        ),
        (
            "c.rs".to_string(),
            "use std::{collections::HashMap, fs};".to_string(),
        ),
        (
            "d.rs".to_string(),
            "// crate::io in a comment is prose\nuse crate::sim::grid;".to_string(),
        ),
    ];
    let bad = offences(&files, &["crate::io", "std::fs"]);
    assert_eq!(
        bad,
        [
            "a.rs: uses crate::io",
            "b.rs: uses crate::io",
            "c.rs: uses std::fs"
        ]
    );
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
