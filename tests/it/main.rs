//! Integration tests: one binary (so Bevy links once), one module per area.
//! Each grows cities headless with the same plugin the game and CLI use and
//! checks the behaviour the paper describes, with numbers.

mod architecture;
mod cli;
mod common;
mod constraints;
mod dem;
mod determinism;
mod developers;
mod export;
mod fuzz;
mod geometry;
mod golden;
#[cfg(feature = "gui")]
mod input;
mod land_uses;
mod levels;
mod lots;
mod metrics;
mod primaries;
#[cfg(feature = "gui")]
mod render;
mod ribbons;
mod roads;
mod saves;
mod streets;
mod value;
#[cfg(feature = "gui")]
mod view;
#[cfg(feature = "gui")]
mod window;
mod zoning;
