//! The plain geometry of the scene, built from the model alone: the terrain
//! surface, street ribbons, trees and building forms as vertex data, and the one
//! palette the map image and the 3D view share. No GPU types and no files:
//! it builds without the `gui` feature, so the 3D view, the benchmark and
//! later exports all build from the same code.

pub mod buildings;
pub mod cache;
pub mod camera;
pub mod geometry;
pub mod palette;
pub mod streets;
