//! The commit journal: a record, taken at commit time, of every road segment
//! and every building the agents commit, with the figures the paper's
//! constraints speak of, so tests can check each constraint on its own.
//!
//! Off by default (nothing is recorded and nothing is measured); tests and
//! tools switch it on with [`CommitJournal::enabled`]. The figures are
//! measured here from the grid as it stands just before the commit, by code
//! of their own, not read back from the checks that let the commit through.

use bevy::math::IVec2;
use bevy::prelude::Resource;

use crate::sim::agents::AgentKind;
use crate::sim::grid::{LandUse, PatchGrid, UNSTAMPED};
use crate::sim::value::ValueTerms;

/// How far (patches) the journal looks for the nearest other intersection.
pub const JUNCTION_LOOKOUT: i32 = 12;

/// One committed road segment.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentRecord {
    /// Tick it was laid.
    pub tick: u32,
    /// [`AgentKind::Extender`] or [`AgentKind::Connector`].
    pub builder: AgentKind,
    /// Where the agent stood when it proposed the segment.
    pub agent_at: IVec2,
    /// Road-distance stamp of that patch (extenders start on unserviced land).
    pub start_road_distance: u16,
    /// Developed-distance stamp of that patch (extenders stay near development).
    pub start_developed_distance: u16,
    /// The new road patches, in order.
    pub patches: Vec<IVec2>,
    /// The existing road patches the segment joins (a connector's own patch first).
    pub joins: Vec<IVec2>,
    /// Fraction of road patches in the road-density window around the
    /// segment's middle patch, counted from the road layer.
    pub road_density: f32,
    /// New patches over the Manhattan distance between the segment's ends.
    pub detour: f32,
    /// Steepest elevation change (metres, water at its surface) between two
    /// consecutive patches of the road: join, new patches, join.
    pub steepest_step: f32,
    /// Per join: Chebyshev distance to the nearest other intersection within
    /// [`JUNCTION_LOOKOUT`], if any.
    pub nearest_junction: Vec<Option<i32>>,
}

/// One committed building or densification.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildingRecord {
    /// Tick it was committed.
    pub tick: u32,
    /// Plot id.
    pub plot: u32,
    /// Land use.
    pub land_use: LandUse,
    /// Density after the commit (1 for a new building).
    pub density: u16,
    /// Patches of the plot.
    pub area: u32,
    /// Largest road-distance stamp among the plot's patches.
    pub farthest_road: u16,
    /// Summed value of the plot's patches before (bare land or the old density).
    pub value_before: f32,
    /// Summed value after.
    pub value_after: f32,
    /// Value terms of the plot's first patch after the commit.
    pub terms: ValueTerms,
}

/// The journal resource.
#[derive(Resource, Clone, Debug, Default)]
pub struct CommitJournal {
    /// Whether commits are recorded (off by default).
    pub enabled: bool,
    /// Every committed road segment, in commit order.
    pub segments: Vec<SegmentRecord>,
    /// Every committed building or densification, in commit order.
    pub buildings: Vec<BuildingRecord>,
}

/// What the journal needs to know about a segment about to be laid.
pub struct SegmentDraft<'a> {
    /// Tick.
    pub tick: u32,
    /// Builder kind.
    pub builder: AgentKind,
    /// Where the agent stands.
    pub agent_at: IVec2,
    /// New road patches.
    pub patches: &'a [IVec2],
    /// Joined road patches.
    pub joins: &'a [IVec2],
    /// Half-size of the road-density window.
    pub density_radius: i32,
    /// Water surface, metres.
    pub water_level: f32,
}

/// Measures a segment on the grid as it stands before the segment is laid.
pub fn measure_segment(grid: &PatchGrid, d: &SegmentDraft) -> SegmentRecord {
    let at = grid.index(d.agent_at);
    let mid = d.patches[d.patches.len() / 2];
    let roads = grid
        .window(mid, d.density_radius)
        .filter(|q| grid.is_road_at(*q))
        .count() as u32;
    // The density window is a full square: cells off the map count as not road.
    let side = (2 * d.density_radius + 1) as u32;
    let road_density = roads as f32 / (side * side) as f32;
    let from = match d.builder {
        AgentKind::Connector => d.joins[0],
        _ => d.patches[0],
    };
    let last = *d.joins.last().expect("a segment joins the network");
    let span = (last - from).abs();
    let detour = d.patches.len() as f32 / (span.x + span.y).max(1) as f32;
    let surface = |p: IVec2| grid.elevation[grid.index(p)].max(d.water_level);
    let mut chain: Vec<IVec2> = Vec::with_capacity(d.patches.len() + 2);
    if d.builder == AgentKind::Connector {
        chain.push(d.joins[0]);
    }
    chain.extend_from_slice(d.patches);
    chain.push(last);
    let steepest_step = chain
        .windows(2)
        .map(|w| (surface(w[1]) - surface(w[0])).abs())
        .fold(0.0, f32::max);
    let nearest_junction = d
        .joins
        .iter()
        .map(|&j| {
            grid.window(j, JUNCTION_LOOKOUT)
                .filter(|&q| q != j && grid.is_intersection(q))
                .map(|q| (q - j).abs().max_element())
                .min()
        })
        .collect();
    SegmentRecord {
        tick: d.tick,
        builder: d.builder,
        agent_at: d.agent_at,
        start_road_distance: grid.road_distance[at],
        start_developed_distance: grid.developed_distance[at],
        patches: d.patches.to_vec(),
        joins: d.joins.to_vec(),
        road_density,
        detour,
        steepest_step,
        nearest_junction,
    }
}

/// The largest road-distance stamp among `patches` ([`UNSTAMPED`] if any is unstamped).
pub fn farthest_road(grid: &PatchGrid, patches: impl Iterator<Item = IVec2>) -> u16 {
    patches
        .map(|q| grid.road_distance[grid.index(q)])
        .max()
        .unwrap_or(UNSTAMPED)
}
