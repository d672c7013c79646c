//! Bad input never panics or hangs: hundreds of damaged level files and
//! world saves are either read and run, or refused with a one-line error.
//!
//! Two kinds of damage, from a fixed corpus seed: broken syntax (cuts,
//! duplications, stray characters), and well-formed files whose values are
//! wrong (a number made zero, negative, huge or off the map; a list entry
//! duplicated; a byte of a grid layer changed). Every case that is read runs
//! 50 ticks on a map of at most 128x128 in its own thread; one that has not
//! finished within 10 s counts as a hang.

use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sprawl::io::level::{Area, Level, RoadRegion, ZoneRegion};
use sprawl::io::save::{capture, load_into, parse_save, to_ron};
use sprawl::sim::grid::Zone;
use sprawl::sim::params::RoadStyle;
use sprawl::sim::setup::found_city;
use sprawl::sim::{headless_app, step};

use crate::common::{grow, small_level};

/// Ticks every case that is read runs.
const TICKS: u32 = 50;
/// A case still running after this long counts as a hang.
const HANG_LIMIT: Duration = Duration::from_secs(10);

/// `text` with a few random cuts, duplications and character swaps.
fn damage_syntax(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..4) {
        if chars.is_empty() {
            break;
        }
        let at = rng.random_range(0..chars.len());
        match rng.random_range(0..4) {
            0 => {
                let end = (at + rng.random_range(1..40)).min(chars.len());
                chars.drain(at..end);
            }
            1 => {
                let end = (at + rng.random_range(1..20)).min(chars.len());
                let copy: Vec<char> = chars[at..end].to_vec();
                chars.splice(at..at, copy);
            }
            2 => {
                chars[at] =
                    ['(', ')', ',', '"', '-', '9', 'e', ':', ' ', '0'][rng.random_range(0..10)]
            }
            _ => {
                let digit = char::from(b'0' + rng.random_range(0..10u8));
                chars.insert(at, digit);
            }
        }
    }
    chars.into_iter().collect()
}

/// Byte ranges of the numbers in `text`, outside quoted strings.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut found = Vec::new();
    let (mut i, mut quoted) = (0, false);
    while i < b.len() {
        let c = b[i];
        if c == b'"' {
            quoted = !quoted;
            i += 1;
            continue;
        }
        let starts =
            c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if quoted || !starts || after_word {
            i += 1;
            continue;
        }
        let start = i;
        i += 1;
        while i < b.len()
            && (b[i].is_ascii_digit()
                || b[i] == b'.'
                || b[i] == b'e'
                || (matches!(b[i], b'-' | b'+') && b[i - 1] == b'e'))
        {
            i += 1;
        }
        found.push((start, i));
    }
    found
}

/// One number of `text` replaced by zero, a negative, a huge value, an
/// off-map coordinate or a neighbour of the old value.
fn mutate_number(text: &str, rng: &mut ChaCha8Rng) -> (String, String) {
    let spans = numbers(text);
    let (a, b) = spans[rng.random_range(0..spans.len())];
    let old = &text[a..b];
    let value: f64 = old.parse().unwrap_or(1.0);
    let new = match rng.random_range(0..11) {
        0 => "0".to_string(),
        1 => "-1".to_string(),
        2 => format!("-{}", old.trim_start_matches('-')),
        3 => format!("{old}000"),
        4 => "4294967295".to_string(),
        5 => "1e30".to_string(),
        6 => "128".to_string(),
        7 => "133".to_string(),
        8 => "65535".to_string(),
        9 => format!("{}", (value * 2.0).round()),
        _ => format!("{}", (value + 1.0).round()),
    };
    let desc = format!("number `{old}` at byte {a} -> `{new}`");
    (format!("{}{new}{}", &text[..a], &text[b..]), desc)
}

/// The field name a number at byte `at` of `text` belongs to: the last
/// `name:` before it.
fn field_of(text: &str, at: usize) -> &str {
    let colon = text[..at].rfind(':').unwrap_or(0);
    let before = &text[..colon];
    let start = before
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .map_or(0, |k| k + 1);
    &before[start..]
}

/// Like [`mutate_number`], but the field is drawn first (each field name
/// equally likely, then one of its numbers), so that the few numbers of the
/// registry, layout, history and totals are hit as often as the many of
/// the agents' random streams.
fn mutate_field(text: &str, rng: &mut ChaCha8Rng) -> (String, String) {
    let mut fields: std::collections::BTreeMap<&str, Vec<(usize, usize)>> = Default::default();
    for (a, b) in numbers(text) {
        fields.entry(field_of(text, a)).or_default().push((a, b));
    }
    let names: Vec<&str> = fields.keys().copied().collect();
    let name = names[rng.random_range(0..names.len())];
    let spans = &fields[name];
    let (a, b) = spans[rng.random_range(0..spans.len())];
    let old = &text[a..b];
    let value: f64 = old.parse().unwrap_or(1.0);
    let new = match rng.random_range(0..9) {
        0 => "0".to_string(),
        1 => "-1".to_string(),
        2 => format!("{old}000"),
        3 => "4294967295".to_string(),
        4 => "18446744073709551615".to_string(),
        5 => "128".to_string(),
        6 => "1e30".to_string(),
        7 => format!("{}", (value * 2.0).round()),
        _ => format!("{}", (value + 1.0).round()),
    };
    let desc = format!("field {name}: `{old}` -> `{new}`");
    (format!("{}{new}{}", &text[..a], &text[b..]), desc)
}

/// One entry of a list in `text` written twice.
fn duplicate_entry(text: &str, rng: &mut ChaCha8Rng) -> Option<(String, String)> {
    let b = text.as_bytes();
    let mut entries = Vec::new();
    let mut stack: Vec<(u8, usize)> = Vec::new();
    let mut quoted = false;
    for (i, &c) in b.iter().enumerate() {
        if c == b'"' {
            quoted = !quoted;
        }
        if quoted {
            continue;
        }
        match c {
            b'[' | b'(' => stack.push((c, i)),
            b']' | b')' => {
                if let Some((open, at)) = stack.pop()
                    && open == b'('
                    && stack.last().is_some_and(|(o, _)| *o == b'[')
                {
                    entries.push((at, i + 1));
                }
            }
            _ => {}
        }
    }
    if entries.is_empty() {
        return None;
    }
    let (a, e) = entries[rng.random_range(0..entries.len())];
    let entry = &text[a..e];
    let desc = format!("list entry at byte {a} duplicated");
    Some((format!("{}{entry}, {}", &text[..a], &text[a..]), desc))
}

/// One grid layer of a save text with a few bytes changed (still valid base64).
fn mutate_layer(text: &str, rng: &mut ChaCha8Rng) -> (String, String) {
    let names = [
        "elevation",
        "water",
        "road",
        "land_use",
        "density",
        "plot_id",
        "zone",
        "road_style",
        "tick_built",
        "plots",
        "road_patches",
        "developed",
    ];
    let name = names[rng.random_range(0..names.len())];
    let key = format!("{name}: \"");
    let start = text
        .find(&key)
        .unwrap_or_else(|| panic!("no layer {name} in the save"))
        + key.len();
    let end = start + text[start..].find('"').unwrap();
    let mut bytes = BASE64.decode(&text[start..end]).unwrap();
    if bytes.is_empty() {
        return (text.to_string(), format!("layer {name} (empty) unchanged"));
    }
    for _ in 0..rng.random_range(1..4) {
        let at = rng.random_range(0..bytes.len());
        bytes[at] = [0u8, 1, 2, 3, 0x7f, 0x80, 0xff][rng.random_range(0..7)];
    }
    let desc = format!("layer {name}: bytes changed");
    (
        format!("{}{}{}", &text[..start], BASE64.encode(bytes), &text[end..]),
        desc,
    )
}

/// Runs `case` in its own thread, waiting at most [`HANG_LIMIT`].
fn run_guarded(case: impl FnOnce() + Send + 'static) -> Result<Duration, &'static str> {
    let (send, receive) = mpsc::channel();
    let started = Instant::now();
    std::thread::spawn(move || {
        case();
        let _ = send.send(());
    });
    match receive.recv_timeout(HANG_LIMIT) {
        Ok(()) => Ok(started.elapsed()),
        Err(mpsc::RecvTimeoutError::Timeout) => Err("hang"),
        Err(mpsc::RecvTimeoutError::Disconnected) => Err("panic"),
    }
}

/// A 128x128 level that spells out every parameter, with two seeds, a
/// river, a road region and zones, so that value mutations reach them all.
fn corpus_level() -> String {
    let mut level = small_level();
    level.city_seeds = vec![(64, 64), (40, 90)];
    level.road_regions = vec![RoadRegion {
        area: Area::Rect {
            min: (50, 50),
            max: (80, 80),
        },
        style: RoadStyle {
            grid_spacing: 6,
            grid_deviation: 0.0,
        },
    }];
    level.zones = vec![ZoneRegion {
        area: Area::Circle {
            centre: (90, 40),
            radius: 8.0,
        },
        zone: Zone::NoBuild,
    }];
    level.params.grid_origin = Some((64, 64));
    ron::ser::to_string_pretty(&level, ron::ser::PrettyConfig::new()).unwrap()
}

#[derive(Default, Debug)]
struct Tally {
    read: u32,
    refused: u32,
    ran: u32,
    failures: Vec<String>,
    slowest: Duration,
}

impl Tally {
    fn record(&mut self, desc: &str, outcome: Result<Duration, &'static str>) {
        match outcome {
            Ok(t) => {
                self.ran += 1;
                self.slowest = self.slowest.max(t);
            }
            Err(what) => self.failures.push(format!("{what}: {desc}")),
        }
    }
}

#[test]
fn damaged_levels_are_run_or_refused_never_panic_or_hang() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let text = corpus_level();
    assert!(Level::parse(&text, Path::new("corpus.ron")).is_ok());
    let mut tally = Tally::default();
    for case in 0..220 {
        let (bad, desc) = match case % 4 {
            0 => (damage_syntax(&text, &mut rng), "syntax damage".to_string()),
            3 => duplicate_entry(&text, &mut rng).unwrap(),
            _ => mutate_number(&text, &mut rng),
        };
        match Level::parse(&bad, Path::new("bad.ron")) {
            Ok(mut level) => {
                tally.read += 1;
                // Keep every case on a map of at most 128x128.
                level.size = (level.size.0.min(128), level.size.1.min(128));
                let (w, h) = (level.size.0 as i32, level.size.1 as i32);
                level.city_seeds.retain(|&(x, y)| x < w && y < h);
                let (send, receive) = mpsc::channel();
                let outcome = run_guarded(move || {
                    let mut app = headless_app(Some(1));
                    let founded = found_city(app.world_mut(), &level);
                    let _ = send.send(founded.clone().err());
                    if founded.is_ok() {
                        step(&mut app, TICKS);
                    }
                });
                match receive.try_recv() {
                    Ok(None) => tally.record(&format!("case {case}: {desc}"), outcome),
                    Ok(Some(m)) => {
                        // Read, but its city could not be founded (a seed on water).
                        tally.refused += 1;
                        assert!(!m.contains('\n'), "one line: {m}");
                    }
                    Err(_) => tally.failures.push(format!(
                        "{} while founding: case {case}: {desc}",
                        outcome.err().unwrap_or("no answer")
                    )),
                }
            }
            Err(e) => {
                tally.refused += 1;
                let m = e.to_string();
                assert!(!m.contains('\n'), "one line: {m}");
                assert!(m.starts_with("bad.ron"), "names the file: {m}");
            }
        }
    }
    println!(
        "damaged levels: {} read, of which {} ran; {} refused; slowest run {:.2} s",
        tally.read,
        tally.ran,
        tally.refused,
        tally.slowest.as_secs_f32()
    );
    assert!(tally.failures.is_empty(), "{:#?}", tally.failures);
    assert!(tally.refused > 40 && tally.ran > 40, "{tally:?}");
}

#[test]
fn damaged_saves_are_run_or_refused_never_panic_or_hang() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let text = to_ron(&capture(grow(&small_level(), 200).world()).unwrap());
    let mut tally = Tally::default();
    for case in 0..240 {
        let (bad, desc) = match case % 6 {
            0 => (damage_syntax(&text, &mut rng), "syntax damage".to_string()),
            1 => mutate_layer(&text, &mut rng),
            2 => duplicate_entry(&text, &mut rng).unwrap(),
            _ => mutate_field(&text, &mut rng),
        };
        let desc = format!("case {case}: {desc}");
        let (send, receive) = mpsc::channel();
        let outcome = run_guarded(move || {
            let mut app = headless_app(Some(1));
            let result = parse_save(&bad, Path::new("bad.ron"))
                .and_then(|save| load_into(app.world_mut(), save, Path::new("bad.ron")));
            let loaded = result.is_ok();
            let _ = send.send(result.err().map(|e| e.to_string()));
            if loaded {
                step(&mut app, TICKS);
            }
        });
        match receive.try_recv() {
            Ok(None) => {
                tally.read += 1;
                tally.record(&desc, outcome);
            }
            Ok(Some(m)) => {
                tally.refused += 1;
                assert!(!m.contains('\n'), "one line: {m}");
                assert!(m.starts_with("bad.ron"), "names the file: {m}");
                if let Err(what) = outcome {
                    tally
                        .failures
                        .push(format!("{what} after refusing: {desc}"));
                }
            }
            Err(_) => tally.failures.push(format!(
                "{} while reading: {desc}",
                outcome.err().unwrap_or("no answer")
            )),
        }
    }
    println!(
        "damaged saves: {} loaded, of which {} ran; {} refused; slowest run {:.2} s",
        tally.read,
        tally.ran,
        tally.refused,
        tally.slowest.as_secs_f32()
    );
    assert!(tally.failures.is_empty(), "{:#?}", tally.failures);
    assert!(tally.refused > 40 && tally.ran > 20, "{tally:?}");
}
