//! Bad input never panics: hundreds of randomly damaged level files and
//! world saves are all either read or refused with an error.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sprawl::io::level::Level;
use sprawl::io::save::{capture, load_into, parse_save, to_ron};
use sprawl::sim::setup::found_city;
use sprawl::sim::{headless_app, step};

use crate::common::{grow, small_level};

/// `text` with a few random cuts, duplications and character swaps.
fn damage(text: &str, rng: &mut ChaCha8Rng) -> String {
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

#[test]
fn damaged_levels_are_read_or_refused_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let text = std::fs::read_to_string("levels/mixed.ron").unwrap();
    let (mut read, mut refused) = (0, 0);
    for _ in 0..400 {
        let bad = damage(&text, &mut rng);
        match Level::parse(&bad, Path::new("bad.ron")) {
            Ok(mut level) => {
                read += 1;
                // Keep founding cheap: the damage may have asked for a huge map.
                level.size = (level.size.0.min(96), level.size.1.min(96));
                level.city_seeds.retain(|&(x, y)| x < 96 && y < 96);
                let mut app = headless_app(Some(1));
                if found_city(app.world_mut(), &level).is_ok() {
                    step(&mut app, 5);
                }
            }
            Err(e) => {
                refused += 1;
                assert!(!e.to_string().contains('\n'));
            }
        }
    }
    println!("damaged levels: {read} read, {refused} refused");
    assert!(refused > 100);
}

#[test]
fn damaged_saves_are_loaded_or_refused_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let text = to_ron(&capture(grow(&small_level(), 60).world()).unwrap());
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..120 {
        let bad = damage(&text, &mut rng);
        let mut app = headless_app(Some(1));
        match parse_save(&bad, Path::new("bad.ron")) {
            Ok(save) => match load_into(app.world_mut(), save, Path::new("bad.ron")) {
                Ok(()) => {
                    loaded += 1;
                    step(&mut app, 5);
                }
                Err(_) => refused += 1,
            },
            Err(e) => {
                refused += 1;
                assert!(!e.to_string().contains('\n'));
            }
        }
    }
    println!("damaged saves: {loaded} loaded, {refused} refused");
    assert!(refused > 60);
}
