//! The simulation of the paper, as a Bevy plugin that runs the same under
//! `MinimalPlugins` (tests, CLI) and `DefaultPlugins` (the game).

pub mod access;
pub mod agents;
pub mod city_metrics;
pub mod developers;
pub mod grid;
pub mod journal;
pub mod land_use_metrics;
pub mod level;
pub mod lot_metrics;
pub mod lots;
pub mod metrics;
pub mod parallel;
pub mod params;
pub mod pathfind;
pub mod planners;
pub mod primaries;
pub mod roads;
pub mod schedule;
pub mod services;
pub mod setup;
pub mod stats;
pub mod streets;
pub mod terrain;
pub mod units;
pub mod value;
pub mod zoning;

use bevy::prelude::*;

pub use schedule::{SimClock, SimPaused, SimSystems};

/// Version of the model's rules: what a tick does. It changes whenever the
/// tick's semantics change, so that a world saved under other rules says so
/// when it is loaded, and the golden digests of the shipped levels
/// (`tests/it/golden.rs`) are bumped on purpose, never by accident.
///
/// 1. The rules of the first sessions (saves of format version 1).
/// 2. Roads keep the slope limit on the first step off a connector's road
///    and on the last step onto the network; values are computed when shown
///    (no value layer); the mean value is sampled; demolished plot ids are
///    reused; the rules the paper does not state are parameters.
/// 3. The intersection spacing holds at every junction a segment creates
///    (where it touches other roads too, and between its own junctions),
///    not only at its joins; a connector's detour counts its first step;
///    a connector's network search reaches far enough to judge every join
///    exactly (up to `connector_search_cap`).
/// 4. Developers plan in parallel and commit in id order; the elevation
///    term's reference (the city's mean elevation) is taken once per tick,
///    as the developers' phase begins, instead of after every building.
/// 5. Units: a road's grade is limited in percent (`max_road_grade`,
///    default 15 %), measured between each patch of its path and the patch
///    three steps back (30 m), with no single step rising more than that
///    run's allowance; before, any step of up to 3 m (a 30 % grade) passed.
///    A dead end left at most `min_intersection_spacing` patches past a
///    junction a new segment makes is taken up (`stubs_pruned`), and a
///    building left beyond `developer_roam_distance` of every road by that
///    is no longer raised.
/// 6. Primary roads: builder agents join the seeds, lead out to the map's
///    edge and follow the city's growth with arterials (`sim::primaries`);
///    a primary's band is never a street junction, and streets join it only
///    `primary_junction_spacing` apart.
/// 7. Land value steers siting: developers take the best of the hops they
///    sample by its value to their use, build only where the land is about
///    as good as the built land nearby (the going value) and, for commerce,
///    where it outbids housing; accessibility (travel time along the roads
///    to the seeds, `sim::access`) is a value term and sets the density
///    demand; the elevation term's reference is fixed at founding.
/// 8. Extenders read value: their walk is a Metropolis walk up the land's
///    own value (water, elevation: `extender_value_bias`), 12 steps a tick,
///    so streets reach prized land first; the disparity term's free band is
///    narrower (`disparity_tolerance`, `disparity_tolerance_share`), the
///    elevation weight 0.5 and the land's density demand 0.3.
/// 9. Every major land use: industrial developers (flat land by primaries
///    and water, away from housing, which values land near works less),
///    and planners that lay out parks (homes value them), the town hall,
///    schools and cemeteries (`sim::planners`).
/// 10. The disparity term is stronger and its free band narrower
///     (`disparity` 3, `disparity_tolerance` 0.25), and the planners weigh
///     the districts large enough to call for a park or a school (small
///     ones no longer hide them) and seek the town hall again at each look
///     when none fits at first, without holding back schools.
/// 11. Lots: developers build on lots cut from the blocks the streets
///     close (a recursive oriented-bounding-box split) and along the
///     frontier (street-side lots of a set depth), split or merged to their
///     use's sizes (`sim::lots`), instead of random squares of 1x1 to 3x3
///     patches; every lot keeps a street frontage (a stub that is a built
///     lot's only frontage is not taken up); a building raised past a step
///     of form (house, terrace, block, tower; shop) is replaced and its age
///     restarts; a building whose every patch lies beyond the roam
///     distance (not any one patch) is no longer raised.
/// 12. With `slanting_street_bridges` (off by default, on in
///     `levels/diagonal.ron`), streets bridge at a slant where they cannot
///     along x or y: from a bank patch with no crossing along x or y, a
///     street's search tries a straight bridge at each of the twelve
///     slanting headings of `grid::BRIDGE_HEADINGS` (as one move, tested
///     whole: every water patch open, the length, the grade over ramps and
///     deck), laid as a 4-connected staircase, its banks' centres
///     `grid::MIN_SLANTING_SPAN` to `max_bridge_length` apart less one; so
///     a diagonal river too wide along x and y is bridged by streets, not
///     only by primaries. Extenders walk such water; a connector standing
///     on a slanting deck builds nowhere. Off, every tick is model 11's.
pub const MODEL_VERSION: u32 = 12;

/// A 64-bit digest of the whole world state that a tick can change: every
/// grid layer and the plot list, the clock, the running totals, and every
/// agent (id, kind, position, random stream). Same world, same digest, on
/// any platform.
pub fn world_digest(world: &mut World) -> u64 {
    use crate::sim::agents::{AgentId, AgentRng, Developer, Extender, Position, kind_of};
    use crate::sim::planners::Planner;
    use crate::sim::primaries::PrimaryBuilder;
    let mut h = grid::Fnv64::new();
    if let Some(g) = world.get_resource::<grid::PatchGrid>() {
        h.write_u64(g.digest());
    }
    if let Some(n) = world.get_resource::<primaries::PrimaryNetwork>() {
        h.write_u64(n.digest());
    }
    if let Some(c) = world.get_resource::<SimClock>() {
        h.write_u32(c.tick);
    }
    if let Some(s) = world.get_resource::<stats::CityStats>() {
        let text = format!("{s:?}");
        text.bytes().for_each(|b| h.write_u8(b));
    }
    let mut agents: Vec<(u64, u8, IVec2, u128, u64, String)> = world
        .query::<(
            &AgentId,
            &Position,
            &AgentRng,
            Option<&Developer>,
            Option<&Extender>,
            Option<&PrimaryBuilder>,
            Option<&Planner>,
        )>()
        .iter(world)
        .map(|(id, p, rng, d, e, b, planner)| {
            let (word, stream) = (rng.0.get_word_pos(), rng.0.get_stream());
            let mut job = b.map(|b| format!("{:?}", b.job)).unwrap_or_default();
            if let Some(planner) = planner {
                job = format!("{planner:?}");
            }
            (
                id.0,
                kind_of(d, e, b, planner) as u8,
                p.0,
                word,
                stream,
                job,
            )
        })
        .collect();
    agents.sort_by_key(|a| a.0);
    for (id, kind, p, word, stream, job) in agents {
        job.bytes().for_each(|b| h.write_u8(b));
        h.write_u64(id);
        h.write_u8(kind);
        h.write_u32(p.x as u32);
        h.write_u32(p.y as u32);
        h.write_u64(word as u64);
        h.write_u64((word >> 64) as u64);
        h.write_u64(stream);
    }
    h.finish()
}

/// Registers every rule set of the simulation in `FixedUpdate`.
///
/// The plugin adds no city: call [`setup::found_city`] (or load a save) to
/// create one. Until then the rule sets do not run.
pub struct SimPlugin;

impl Plugin for SimPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<SimPaused>();
        app.init_resource::<journal::CommitJournal>();
        app.init_resource::<parallel::TickOptions>();
        app.init_resource::<parallel::TickProfile>();
        app.init_resource::<streets::StreetGraph>();
        app.init_resource::<primaries::PrimaryNetwork>();
        app.configure_sets(
            FixedUpdate,
            (
                SimSystems::PatchUpdates,
                SimSystems::Primaries,
                SimSystems::Extenders,
                SimSystems::Connectors,
                SimSystems::Developers,
                SimSystems::Planners,
                SimSystems::Streets,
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
                primaries::run_primary_builders.in_set(SimSystems::Primaries),
                roads::run_extenders.in_set(SimSystems::Extenders),
                roads::run_connectors.in_set(SimSystems::Connectors),
                (access::update_access, developers::run_developers)
                    .chain()
                    .in_set(SimSystems::Developers),
                (planners::run_planners, services::update_walks)
                    .chain()
                    .in_set(SimSystems::Planners),
                streets::update_street_graph.in_set(SimSystems::Streets),
                stats::record_history.in_set(SimSystems::Statistics),
            ),
        );
    }
}

/// A headless app stepping the simulation: `MinimalPlugins` plus [`SimPlugin`].
///
/// `threads` is the number of threads the simulation's parallel work uses
/// (`None`: one per core); the world is the same for any number.
pub fn headless_app(threads: Option<usize>) -> App {
    let mut app = App::new();
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = n.max(1);
    let pool = bevy::app::TaskPoolPlugin {
        task_pool_options: bevy::app::TaskPoolOptions::with_num_threads(n),
    };
    app.add_plugins(MinimalPlugins.set(pool));
    app.insert_resource(parallel::SimThreads(n));
    app.add_plugins(SimPlugin);
    // The tick's systems run in their chained order on the caller's thread:
    // Bevy's compute pool is one per process, so apps stepped side by side
    // in one process (the tests) would otherwise queue on its threads.
    // The simulation spreads its own planning over `n` threads either way.
    app.edit_schedule(FixedUpdate, |schedule| {
        schedule.set_executor(bevy::ecs::schedule::SingleThreadedExecutor::new());
    });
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
