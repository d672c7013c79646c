//! Level files (`levels/*.ron`): reading and checking them, and the
//! heightmap images they name, into the model's [`Level`].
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
    /// Reads and validates a level file. Relative heightmap paths resolve against the file's folder.
    pub fn load(path: &Path) -> Result<Level, LevelError> {
        let text = std::fs::read_to_string(path).map_err(|source| LevelError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut level = Level::parse(&text, path)?;
        if let TerrainSource::Heightmap(h) = &mut level.terrain {
            if h.path.is_relative() {
                let base = path.parent().unwrap_or(Path::new("."));
                h.path = base.join(&h.path);
            }
            let samples = read_heightmap(&h.path).map_err(|message| LevelError::Invalid {
                path: path.to_path_buf(),
                message,
            })?;
            h.samples = Some(samples);
        }
        Ok(level)
    }

    /// Parses and validates level text; `path` is only used in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<Level, LevelError> {
        let mut level: Level = ron::from_str(text).map_err(|e| LevelError::Syntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        level.notes = level.params.migrate();
        level.validate().map_err(|message| LevelError::Invalid {
            path: path.to_path_buf(),
            message,
        })?;
        Ok(level)
    }
}

/// Reads a heightmap image (8- or 16-bit grayscale PNG, or any image by
/// luminance) into heights; the error is one line naming the image.
pub fn read_heightmap(path: &Path) -> Result<HeightSamples, String> {
    let name = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("heightmap {name}: cannot read: {e}"))?;
    let image = image::load_from_memory(&bytes)
        .map_err(|e| format!("heightmap {name}: not a readable image: {e}"))?;
    if image.width() == 0 || image.height() == 0 {
        return Err(format!("heightmap {name}: image has no pixels"));
    }
    let gray = image.to_luma16();
    Ok(HeightSamples {
        width: gray.width(),
        height: gray.height(),
        pixels: gray.into_raw(),
    })
}

/// Founds `level`'s city in `world`; a refusal names the level file `path`.
pub fn found_level_city(world: &mut World, level: &Level, path: &Path) -> Result<(), LevelError> {
    crate::sim::setup::found_city(world, level).map_err(|message| LevelError::Invalid {
        path: path.to_path_buf(),
        message,
    })
}
