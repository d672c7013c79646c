//! Sprawl: grow whole cities from agents, after Lechner, Watson, Wilensky and
//! Felsen, *Procedural City Modeling*.
//!
//! The simulation ([`sim`]) never depends on rendering; the `gui` feature adds
//! the game on top of the very same plugin.

#![warn(missing_docs)]

pub mod batch;
pub mod bench;
pub mod cli;
#[cfg(feature = "gui")]
pub mod game;
pub mod io;
pub mod render;
pub mod scene;
pub mod sim;
#[cfg(feature = "gui")]
pub mod ui;
