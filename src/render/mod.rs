//! The 3D view of the city: terrain mesh, water, road strips and extruded
//! building blocks, rebuilt chunk by chunk as the simulation changes them.
//!
//! [`geometry`] is plain data and always compiled (tests and the benchmark
//! use it); everything that touches the GPU needs the `gui` feature.

pub mod geometry;

#[cfg(feature = "gui")]
pub mod camera;
#[cfg(feature = "gui")]
pub mod city;
#[cfg(feature = "gui")]
pub mod screenshot;

#[cfg(feature = "gui")]
pub use plugin::CityViewPlugin;

#[cfg(feature = "gui")]
mod plugin {
    use bevy::prelude::*;

    /// Draws whatever city the world holds: terrain, water, roads, buildings, sun.
    pub struct CityViewPlugin;

    impl Plugin for CityViewPlugin {
        fn build(&self, app: &mut App) {
            app.add_plugins(super::city::plugin);
        }
    }
}
