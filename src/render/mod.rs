//! The 3D view of the city: terrain mesh, water, road strips and extruded
//! building blocks, rebuilt chunk by chunk as the simulation changes them,
//! and the street graph drawn over them on demand.
//!
//! The vertex data comes from [`crate::scene`] (plain data, always
//! compiled); everything here touches the GPU and needs the `gui` feature.

#[cfg(feature = "gui")]
pub mod camera;
#[cfg(feature = "gui")]
pub mod city;
#[cfg(feature = "gui")]
pub mod screenshot;
#[cfg(feature = "gui")]
pub mod streets;

#[cfg(feature = "gui")]
pub use plugin::CityViewPlugin;

/// Why the game or an offscreen shot could not show the city; one line each.
#[cfg(feature = "gui")]
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The level could not be loaded or founded.
    #[error(transparent)]
    Level(#[from] crate::io::level::LevelError),
    /// An output file could not be written.
    #[error(transparent)]
    Write(#[from] crate::io::atomic::WriteError),
    /// The folder an output goes to does not exist.
    #[error("{path}: cannot write there: {source}")]
    OutDir {
        /// The folder.
        path: std::path::PathBuf,
        /// What is wrong.
        source: std::io::Error,
    },
    /// Rendering itself failed.
    #[error("rendering failed: {0}")]
    Failed(String),
}

#[cfg(feature = "gui")]
mod plugin {
    use bevy::prelude::*;

    /// Draws whatever city the world holds: terrain, water, roads, buildings, sun.
    pub struct CityViewPlugin;

    impl Plugin for CityViewPlugin {
        fn build(&self, app: &mut App) {
            app.add_plugins((super::city::plugin, super::streets::plugin));
        }
    }
}
