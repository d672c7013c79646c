//! Level files (`levels/*.ron`): reading and checking them, and the
//! elevation images and water masks they name (through [`crate::io::dem`]),
//! into the model's [`Level`].
//!
//! Loading never panics: every problem becomes a [`LevelError`] whose
//! `Display` is one line naming the file (and line:column for RON syntax).

use std::path::{Path, PathBuf};

use bevy::prelude::World;
use thiserror::Error;

pub use crate::sim::level::*;

/// Why a level could not be loaded. Each message is a single line.
#[derive(Debug, Error)]
pub enum LevelError {
    /// The file could not be read.
    #[error("{path}: cannot read level file: {source}")]
    Read {
        /// The level file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The RON is malformed, has an unknown field or a wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The level file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// A value is outside its documented range.
    #[error("{path}: invalid level: {message}")]
    Invalid {
        /// The level file.
        path: PathBuf,
        /// Which field and why.
        message: String,
    },
}

impl Level {
    /// Reads and validates a level file, and the elevation image and water
    /// mask it names (relative paths resolve against the file's folder); a
    /// heightmap level that gives no size gets its image's extent.
    pub fn load(path: &Path) -> Result<Level, LevelError> {
        let text = std::fs::read_to_string(path).map_err(|source| LevelError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut level = Level::parse(&text, path)?;
        let invalid = |message: String| LevelError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if let TerrainSource::Heightmap(h) = &mut level.terrain {
            let base = path.parent().unwrap_or(Path::new("."));
            if h.path.is_relative() {
                h.path = base.join(&h.path);
            }
            let samples =
                crate::io::dem::read_elevation(&h.path, h.encoding, h.metres).map_err(invalid)?;
            level.notes.extend(samples.notes.iter().cloned());
            crate::sim::terrain::crop_rect(h, &samples).map_err(invalid)?;
            if let Some(t) = &h.tile
                && samples.width != t.pixels
            {
                let what = format!(
                    "heightmap {}: terrain.tile.pixels = {} but the image is {} pixels across",
                    h.path.display(),
                    t.pixels,
                    samples.width
                );
                if samples.width == 256 || samples.width == 512 {
                    return Err(invalid(format!("{what} (give pixels: {})", samples.width)));
                }
                level.notes.push(format!(
                    "{what}: its metres a pixel are those of a {}-pixel tile",
                    t.pixels
                ));
            }
            h.samples = Some(samples);
            if let Some(mask) = &mut h.water_mask {
                if mask.is_relative() {
                    *mask = base.join(&*mask);
                }
                h.mask = Some(crate::io::dem::read_mask(mask).map_err(invalid)?);
            }
            if level.size == SIZE_FROM_TERRAIN {
                let (size, notes) = crate::sim::terrain::heightmap_size(h).map_err(invalid)?;
                level.size = size;
                level.notes.extend(notes);
            } else {
                let (w, hgt) = level.size;
                let notes = crate::sim::terrain::stretch_notes(h, w, hgt);
                level.notes.extend(notes);
            }
            level.validate().map_err(invalid)?;
        }
        Ok(level)
    }

    /// Parses and validates level text; `path` is only used in error
    /// messages. A heightmap level that leaves its size to the image has
    /// its terrain checked now and the rest once [`Level::load`] has read
    /// the image.
    pub fn parse(text: &str, path: &Path) -> Result<Level, LevelError> {
        // `Some(x)` may be written as plain `x` (older levels give plain values).
        let options = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
        let mut level: Level = options.from_str(text).map_err(|e| LevelError::Syntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        level.notes = level.params.migrate();
        let invalid = |message: String| LevelError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if level.size == SIZE_FROM_TERRAIN {
            if let TerrainSource::Heightmap(_) = &level.terrain {
                let probe = Level {
                    size: DEFAULT_SIZE,
                    terrain: level.terrain.clone(),
                    params: level.params.clone(),
                    ..Level::default()
                };
                probe.validate().map_err(invalid)?;
                return Ok(level);
            }
            level.size = DEFAULT_SIZE;
        }
        level.validate().map_err(invalid)?;
        Ok(level)
    }
}

/// Founds `level`'s city in `world`; a refusal names the level file `path`.
pub fn found_level_city(world: &mut World, level: &Level, path: &Path) -> Result<(), LevelError> {
    crate::sim::setup::found_city(world, level).map_err(|message| LevelError::Invalid {
        path: path.to_path_buf(),
        message,
    })
}
