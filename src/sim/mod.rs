//! The simulation of the paper, as a Bevy plugin that runs the same under
//! `MinimalPlugins` (tests, CLI) and `DefaultPlugins` (the game).

pub mod agents;
pub mod developers;
pub mod grid;
pub mod journal;
pub mod level;
pub mod metrics;
pub mod params;
pub mod pathfind;
pub mod roads;
pub mod schedule;
pub mod setup;
pub mod stats;
pub mod terrain;
pub mod value;
pub mod zoning;

use bevy::prelude::*;

pub use schedule::{SimClock, SimPaused, SimSystems};

/// Registers every rule set of the simulation in `FixedUpdate`.
///
/// The plugin adds no city: call [`setup::found_city`] (or load a save) to
/// create one. Until then the rule sets do not run.
pub struct SimPlugin;

impl Plugin for SimPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<SimPaused>();
        app.init_resource::<journal::CommitJournal>();
        app.configure_sets(
            FixedUpdate,
            (
                SimSystems::PatchUpdates,
                SimSystems::Extenders,
                SimSystems::Connectors,
                SimSystems::Developers,
                SimSystems::Statistics,
            )
                .chain()
                .run_if(schedule::sim_should_run),
        );
        app.add_systems(
            FixedUpdate,
            (
                (schedule::advance_clock, agents::sync_agent_population)
                    .chain()
                    .in_set(SimSystems::PatchUpdates),
                roads::run_extenders.in_set(SimSystems::Extenders),
                roads::run_connectors.in_set(SimSystems::Connectors),
                developers::run_developers.in_set(SimSystems::Developers),
                stats::record_history.in_set(SimSystems::Statistics),
            ),
        );
    }
}

/// A headless app stepping the simulation: `MinimalPlugins` plus [`SimPlugin`].
///
/// `threads` fixes the task pool size (`None`: one per core).
pub fn headless_app(threads: Option<usize>) -> App {
    let mut app = App::new();
    let mut pool = bevy::app::TaskPoolPlugin::default();
    if let Some(n) = threads {
        pool.task_pool_options = bevy::app::TaskPoolOptions::with_num_threads(n.max(1));
    }
    app.add_plugins(MinimalPlugins.set(pool));
    app.add_plugins(SimPlugin);
    app.finish();
    app.cleanup();
    app
}

/// Runs `n` simulation ticks right away (the CLI and the tests use this).
pub fn step(app: &mut App, n: u32) {
    for _ in 0..n {
        app.world_mut().run_schedule(FixedUpdate);
    }
}
