//! The simulation schedule: one `SystemSet` per rule set, chained in the
//! order of the paper's tick, all in `FixedUpdate`.

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

/// The rule sets of one simulation tick, run in this order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// Clock, agent populations and other patch-level bookkeeping.
    PatchUpdates,
    /// Primary road builders, ahead of the streets that join their roads.
    Primaries,
    /// Road extenders.
    Extenders,
    /// Road connectors.
    Connectors,
    /// Building developers.
    Developers,
    /// Planners of parks, civic buildings and cemeteries, after the homes
    /// of the tick are built.
    Planners,
    /// The street graph catches up with the roads laid this tick.
    Streets,
    /// Statistics sampling.
    Statistics,
}

/// Simulation time.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimClock {
    /// Ticks run so far; the first tick is 1.
    pub tick: u32,
}

/// Whether ticks run; the game pauses here, tests and the CLI never do.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimPaused(pub bool);

/// Advances the clock at the start of each tick.
pub fn advance_clock(mut clock: ResMut<SimClock>) {
    clock.tick += 1;
}

/// Run condition: a city exists and the simulation is not paused.
pub fn sim_should_run(
    grid: Option<Res<crate::sim::grid::PatchGrid>>,
    paused: Res<SimPaused>,
) -> bool {
    grid.is_some() && !paused.0
}
