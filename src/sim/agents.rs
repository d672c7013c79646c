//! Agent components and the system that keeps each agent population at the
//! size the parameters ask for.
//!
//! Every agent carries an [`AgentId`] (its birth order) and its own ChaCha8
//! stream. Systems visit agents sorted by id, so the world evolves the same
//! way whatever the thread count or archetype layout.

use bevy::math::IVec2;
use bevy::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use bevy::ecs::system::SystemState;

use crate::sim::grid::{LandUse, PatchGrid};
use crate::sim::params::SimParams;
use crate::sim::planners::{Planner, PlannerKind};
use crate::sim::primaries::PrimaryBuilder;
use crate::sim::setup::CityLayout;

/// A road extender: roams unserviced land and builds roads back to the network.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Extender;

/// A road connector: wanders the network and closes loops where it is too roundabout.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Connector {
    /// Proposals in a row that came to nothing; after a while it moves to the city's edge.
    pub misses: u32,
}

/// A building developer of one land use.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Developer {
    /// What this developer builds.
    pub kind: LandUse,
    /// Ticks in a row without building anything; after a while it moves elsewhere.
    pub idle_ticks: u32,
}

/// Birth order of an agent: the key of the stable order agents are visited in.
#[derive(
    Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct AgentId(pub u64);

/// The patch an agent stands on.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Position(pub IVec2);

/// The agent's own random stream (ChaCha8, stream number = agent id).
#[derive(Component, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentRng(pub ChaCha8Rng);

/// The agent kinds, for counting and spawning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum AgentKind {
    /// [`Extender`].
    Extender,
    /// [`Connector`].
    Connector,
    /// [`Developer`] of residential land.
    Residential,
    /// [`Developer`] of commercial land.
    Commercial,
    /// [`PrimaryBuilder`](crate::sim::primaries::PrimaryBuilder).
    Primary,
    /// [`Developer`] of industrial land.
    Industrial,
    /// [`Planner`] of parks.
    ParkPlanner,
    /// [`Planner`] of civic buildings (the town hall, schools).
    CivicPlanner,
    /// [`Planner`] of cemeteries.
    CemeteryPlanner,
}

/// Number of [`AgentKind`]s.
pub const AGENT_KINDS: usize = 9;

impl AgentKind {
    /// Every kind, in a stable order (new kinds are added at the end, so
    /// the agents of the older kinds keep their ids).
    pub const ALL: [AgentKind; AGENT_KINDS] = [
        AgentKind::Extender,
        AgentKind::Connector,
        AgentKind::Residential,
        AgentKind::Commercial,
        AgentKind::Primary,
        AgentKind::Industrial,
        AgentKind::ParkPlanner,
        AgentKind::CivicPlanner,
        AgentKind::CemeteryPlanner,
    ];

    /// Lower-case name for files and the UI.
    pub fn name(self) -> &'static str {
        match self {
            AgentKind::Extender => "extenders",
            AgentKind::Connector => "connectors",
            AgentKind::Residential => "residential_developers",
            AgentKind::Commercial => "commercial_developers",
            AgentKind::Primary => "primary_builders",
            AgentKind::Industrial => "industrial_developers",
            AgentKind::ParkPlanner => "park_planners",
            AgentKind::CivicPlanner => "civic_planners",
            AgentKind::CemeteryPlanner => "cemetery_planners",
        }
    }

    /// The planner kind of a planner agent.
    pub fn planner(self) -> Option<PlannerKind> {
        match self {
            AgentKind::ParkPlanner => Some(PlannerKind::Park),
            AgentKind::CivicPlanner => Some(PlannerKind::Civic),
            AgentKind::CemeteryPlanner => Some(PlannerKind::Cemetery),
            _ => None,
        }
    }

    /// The land use a developer agent builds.
    pub fn developer_use(self) -> Option<LandUse> {
        match self {
            AgentKind::Residential => Some(LandUse::Residential),
            AgentKind::Commercial => Some(LandUse::Commercial),
            AgentKind::Industrial => Some(LandUse::Industrial),
            _ => None,
        }
    }

    /// How many of this kind the parameters ask for.
    pub fn wanted(self, params: &SimParams) -> u32 {
        match self {
            AgentKind::Extender => params.extenders,
            AgentKind::Connector => params.connectors,
            AgentKind::Residential => params.residential_developers,
            AgentKind::Commercial => params.commercial_developers,
            AgentKind::Primary => params.primary_builders,
            AgentKind::Industrial => params.industrial_developers,
            AgentKind::ParkPlanner => params.park_planners,
            AgentKind::CivicPlanner => params.civic_planners,
            AgentKind::CemeteryPlanner => params.cemetery_planners,
        }
    }
}

/// Seed and id counter shared by all agents. New agents start at the city
/// seeds of [`CityLayout::spawn_points`], the one list of seeds.
#[derive(Resource, Clone, Debug, Serialize, Deserialize)]
pub struct AgentRegistry {
    /// The world seed every agent stream derives from.
    pub seed: u64,
    /// Id the next agent will get.
    pub next_id: u64,
}

/// Highest agent id a world may reach (far beyond any run; keeps the
/// id counter clear of overflow whatever a file says).
pub const MAX_AGENT_ID: u64 = 1 << 48;

impl AgentRegistry {
    /// The random stream of agent `id`: ChaCha8 keyed by the world seed, on stream `id`.
    pub fn stream(&self, id: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(id);
        rng
    }
}

/// Current count of agents per kind, refreshed every tick.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AgentCounts(pub [u32; AGENT_KINDS]);

impl AgentCounts {
    /// Count of one kind.
    pub fn get(&self, kind: AgentKind) -> u32 {
        self.0[kind as usize]
    }
}

/// Spawns or despawns agents so each population matches the parameters.
///
/// New agents start at a city seed (spread round-robin over seeds by id).
/// Surplus agents are removed newest first, so the survivors keep their history.
pub fn sync_agent_population(
    mut commands: Commands,
    params: Res<SimParams>,
    grid: Res<PatchGrid>,
    layout: Res<CityLayout>,
    mut registry: ResMut<AgentRegistry>,
    mut counts: ResMut<AgentCounts>,
    agents: Query<(Entity, &AgentId, AgentKindQuery)>,
) {
    let mut by_kind = agents_by_kind(&agents);
    for kind in AgentKind::ALL {
        let list = &mut by_kind[kind as usize];
        let wanted = kind.wanted(&params) as usize;
        if list.len() > wanted {
            for (_, e) in list.drain(wanted..) {
                commands.entity(e).despawn();
            }
        }
        while list.len() < wanted {
            let id = registry.next_id;
            let spawn = layout.spawn_points[(id as usize) % layout.spawn_points.len()];
            spawn_agent(&mut commands, &mut registry, &grid, kind, spawn);
            list.push((AgentId(id), Entity::PLACEHOLDER));
        }
        counts.0[kind as usize] = wanted as u32;
    }
}

/// What tells the agent kinds apart, for queries over every agent.
pub type AgentKindQuery = (
    Option<&'static Developer>,
    Option<&'static Extender>,
    Option<&'static PrimaryBuilder>,
    Option<&'static Planner>,
);

/// The kind of an agent from its components.
pub fn kind_of(
    dev: Option<&Developer>,
    ext: Option<&Extender>,
    primary: Option<&PrimaryBuilder>,
    planner: Option<&Planner>,
) -> AgentKind {
    match (dev, ext, primary, planner) {
        (_, _, Some(_), _) => AgentKind::Primary,
        (_, _, _, Some(p)) => match p.kind {
            PlannerKind::Park => AgentKind::ParkPlanner,
            PlannerKind::Civic => AgentKind::CivicPlanner,
            PlannerKind::Cemetery => AgentKind::CemeteryPlanner,
        },
        (Some(d), _, _, _) => match d.kind {
            LandUse::Commercial => AgentKind::Commercial,
            LandUse::Industrial => AgentKind::Industrial,
            _ => AgentKind::Residential,
        },
        (None, Some(_), _, _) => AgentKind::Extender,
        (None, None, None, None) => AgentKind::Connector,
    }
}

/// Every agent per kind, sorted by id.
fn agents_by_kind(
    agents: &Query<(Entity, &AgentId, AgentKindQuery)>,
) -> [Vec<(AgentId, Entity)>; AGENT_KINDS] {
    let mut by_kind: [Vec<(AgentId, Entity)>; AGENT_KINDS] = Default::default();
    for (e, id, (dev, ext, primary, planner)) in agents {
        by_kind[kind_of(dev, ext, primary, planner) as usize].push((*id, e));
    }
    for list in &mut by_kind {
        list.sort_unstable();
    }
    by_kind
}

/// Spawns one new agent of `kind` next to `spawn`, with the next id and its stream.
fn spawn_agent(
    commands: &mut Commands,
    registry: &mut AgentRegistry,
    grid: &PatchGrid,
    kind: AgentKind,
    spawn: IVec2,
) {
    let id = registry.next_id;
    registry.next_id += 1;
    let mut rng = registry.stream(id);
    let jitter = IVec2::new(rng.random_range(-1..=1), rng.random_range(-1..=1));
    let pos = grid.clamp(spawn + jitter);
    let pos = if kind == AgentKind::Extender || grid.is_road_at(pos) {
        pos
    } else {
        spawn
    };
    let mut entity = commands.spawn((AgentId(id), Position(pos), AgentRng(rng)));
    match kind {
        AgentKind::Extender => entity.insert(Extender),
        AgentKind::Connector => entity.insert(Connector::default()),
        AgentKind::Residential | AgentKind::Commercial | AgentKind::Industrial => {
            entity.insert(Developer {
                kind: kind.developer_use().unwrap_or(LandUse::Residential),
                idle_ticks: 0,
            })
        }
        AgentKind::Primary => entity.insert(PrimaryBuilder::default()),
        AgentKind::ParkPlanner | AgentKind::CivicPlanner | AgentKind::CemeteryPlanner => {
            entity.insert(Planner::new(kind.planner().unwrap_or(PlannerKind::Park)))
        }
    };
}

/// Gives a newly placed city seed its share of every agent population but
/// the primary builders (the builders' plan joins the seed): of each kind, the oldest `ceil(n / seeds)` agents retire and as many new
/// ones are born at the seed (so the populations keep the sizes the
/// parameters ask for). Returns how many agents were born.
pub fn settle_new_seed(world: &mut World, seed: IVec2) -> u32 {
    let mut state: SystemState<(
        Commands,
        Res<SimParams>,
        Res<PatchGrid>,
        Res<CityLayout>,
        ResMut<AgentRegistry>,
        Query<(Entity, &AgentId, AgentKindQuery)>,
    )> = SystemState::new(world);
    let Ok((mut commands, params, grid, layout, mut registry, agents)) = state.get_mut(world)
    else {
        return 0;
    };
    let seeds = layout.spawn_points.len().max(1) as u32;
    let by_kind = agents_by_kind(&agents);
    let mut born = 0;
    // Primary builders and planners serve the whole map (and may be
    // mid-route or mid-plan): none moves.
    for kind in AgentKind::ALL
        .into_iter()
        .filter(|k| *k != AgentKind::Primary && k.planner().is_none())
    {
        let list = &by_kind[kind as usize];
        let share = (kind.wanted(&params).div_ceil(seeds) as usize).min(list.len());
        for (_, e) in &list[..share] {
            commands.entity(*e).despawn();
        }
        for _ in 0..share {
            spawn_agent(&mut commands, &mut registry, &grid, kind, seed);
        }
        born += share as u32;
    }
    state.apply(world);
    born
}
