//! World saves: the whole world (grid, agents with their state and random
//! streams, parameters, layout, statistics, clock, level reference) in one
//! RON file, written atomically.
//!
//! Loading checks the format version and the claimed grid size before
//! anything of that size is allocated, then checks every value (the agents
//! and their ids, the seeds, every layer's values and the running totals)
//! and only then touches the running world: a bad file leaves it exactly as
//! it was. Layers derived from others (distance to water, road distances and
//! counts, developed distances) are not stored but recomputed on load.
//!
//! Version 2 files store, instead of the developed-distance stamps, the
//! patches they were stamped from (city seeds and every patch ever built).
//! Version 1 files (which stored every layer) still load: the stamp centres
//! are read off their developed-distance layer (distance 0), so they
//! continue exactly.

use std::path::{Path, PathBuf};

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use bevy::math::IVec2;
use bevy::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::io::atomic::{WriteError, write_atomic};
use crate::sim::agents::{
    AgentCounts, AgentId, AgentKind, AgentRegistry, AgentRng, Connector, Developer, Extender,
    MAX_AGENT_ID, Position, kind_of,
};
use crate::sim::grid::{LAND_USES, LandUse, MAX_GRID_SIDE, PatchGrid, Plot, RoadClass, Zone};
use crate::sim::lots::{FULL, LOT_SIDE, Shape, rect_mask};
use crate::sim::params::{MAX_DENSITY_CAP, SimParams, check_coordinate};
use crate::sim::planners::{Planner, PlannerKind};
use crate::sim::primaries::{PrimaryBuilder, PrimaryNetwork};
use crate::sim::schedule::SimClock;
use crate::sim::setup::{CityEpoch, CityLayout};
use crate::sim::stats::HISTORY_CAP;
use crate::sim::stats::{CityStats, StatsHistory};
use crate::sim::zoning::MAX_SPAWN_POINTS;

/// Version of the save format this build writes.
/// Version 3 adds each plot's patch mask, lot and building ticks
/// (`plot_shapes`) and the lots (`lot_id`, `lots`).
pub const FORMAT_VERSION: u32 = 3;
/// Oldest version this build still reads.
pub const OLDEST_VERSION: u32 = 1;
/// Tag at the top of every save.
pub const FORMAT_TAG: &str = "sprawl-world";

/// Why a save could not be read or written. Each message is one line.
#[derive(Debug, Error)]
pub enum SaveError {
    /// The file could not be read.
    #[error("{path}: cannot read world file: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The RON is malformed or truncated.
    #[error("{path}:{line}:{column}: not a valid world file: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// The file is from another format version or not a world at all.
    #[error("{path}: {message}")]
    Version {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The content is inconsistent (corrupt or tampered with).
    #[error("{path}: corrupt world file: {message}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// There is no city to save.
    #[error("there is no city to save")]
    NoCity,
}

/// The first fields of a save, read (and checked) before the rest.
#[derive(Deserialize)]
struct SaveHeader {
    format: String,
    version: u32,
    width: u32,
    height: u32,
}

/// One agent in a save.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentSave {
    /// Birth order.
    pub id: u64,
    /// Kind of agent.
    pub kind: AgentKind,
    /// Patch it stands on.
    pub position: (i32, i32),
    /// Its random stream, mid-sequence.
    pub rng: rand_chacha::ChaCha8Rng,
    /// Developer idle ticks, or connector misses (0 for extenders).
    pub idle_ticks: u32,
    /// A primary builder's route in progress.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub job: Option<crate::sim::primaries::PrimaryJob>,
    /// A planner's memory (what it lays out, the homes it waits on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<Planner>,
}

/// A whole world as stored in a file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorldSave {
    /// Always [`FORMAT_TAG`].
    pub format: String,
    /// Always [`FORMAT_VERSION`] for files this build writes.
    pub version: u32,
    /// Grid width.
    pub width: u32,
    /// Grid height.
    pub height: u32,
    /// Version of the model's rules the world grew under
    /// ([`crate::sim::MODEL_VERSION`]); files without it grew under version 1.
    #[serde(default = "model_version_one")]
    pub model_version: u32,
    /// Level file the city was founded from, if known.
    pub level_path: Option<PathBuf>,
    /// Simulation clock.
    pub tick: u32,
    /// Model parameters in force.
    pub params: SimParams,
    /// City-wide constants.
    pub layout: CityLayout,
    /// Seed and id counter of the agents.
    pub registry: AgentRegistry,
    /// Running totals.
    pub stats: CityStats,
    /// Sampled statistics.
    pub history: StatsHistory,
    /// Every agent, in id order.
    pub agents: Vec<AgentSave>,
    /// Grid layers, base64 of little-endian values, by name.
    pub layers: Layers,
    /// Primary roads and their builders' plan (none in files from before
    /// model version 6).
    #[serde(default)]
    pub primaries: PrimaryNetwork,
    /// Plot id of the town hall (0: none; none in files from before model
    /// version 9).
    #[serde(default)]
    pub town_hall: u32,
    /// What loading found worth saying (an old version, recomputed layers); not stored.
    #[serde(skip)]
    pub notes: Vec<String>,
}

/// The grid layers of a save, each a base64 string.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Layers {
    elevation: String,
    water: String,
    road: String,
    land_use: String,
    density: String,
    plot_id: String,
    zone: String,
    road_style: String,
    tick_built: String,
    honey_residential: String,
    honey_commercial: String,
    plots: String,
    /// Version 3: per plot, its patch mask (u64), lot id, first-built and
    /// rebuilt ticks (u32 each).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    plot_shapes: Option<String>,
    /// Version 3: lot id of each patch (u32).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    lot_id: Option<String>,
    /// Version 3: every lot, as lowest corner and size (i32 each) and patch
    /// mask (u64); a zero size is a dissolved lot.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    lots: Option<String>,
    road_patches: String,
    /// Version 2: one bit per patch, set where a developed-distance stamp
    /// was centred (city seeds and every patch ever built).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    developed: Option<String>,
    /// Written where lakes or rivers stand at their own heights (a water
    /// mask, filled basins): each patch's water surface, f32 metres.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    water_surface: Option<String>,
    /// Version 1 only: the value each patch had when last built (values are
    /// now computed when shown, never stored); read and dropped.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    value: Option<String>,
    /// Version 1 only: derived layers, read and recomputed.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    water_distance: Option<String>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    road_distance: Option<String>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    road_count: Option<String>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "plain",
        deserialize_with = "some"
    )]
    developed_distance: Option<String>,
}

/// Writes a present optional layer as a plain string.
fn plain<S: serde::Serializer>(v: &Option<String>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(v.as_deref().unwrap_or_default())
}

fn model_version_one() -> u32 {
    1
}

/// Reads a plain string into `Some` (layer fields are optional by version).
fn some<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    String::deserialize(d).map(Some)
}

/// Version 1 kept the city seeds in the agent registry too.
#[derive(Deserialize)]
struct V1Seeds {
    registry: V1Registry,
}

#[derive(Deserialize)]
struct V1Registry {
    spawn_points: Vec<IVec2>,
}

/// The level a world came from, for saves.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct LevelSource(pub Option<PathBuf>);

fn encode<T: Copy>(values: &[T], to_bytes: impl Fn(T) -> Vec<u8>) -> String {
    let mut bytes = Vec::with_capacity(std::mem::size_of_val(values));
    for v in values {
        bytes.extend(to_bytes(*v));
    }
    BASE64.encode(bytes)
}

/// Captures the world's city as a save.
pub fn capture(world: &World) -> Result<WorldSave, SaveError> {
    let grid = world.get_resource::<PatchGrid>().ok_or(SaveError::NoCity)?;
    let layers = Layers {
        elevation: encode(&grid.elevation, |v| v.to_le_bytes().to_vec()),
        water: encode(&grid.water, |v| vec![v as u8]),
        road: encode(&grid.road, |v| vec![v as u8]),
        land_use: encode(&grid.land_use, |v| vec![v as u8]),
        density: encode(&grid.density, |v| v.to_le_bytes().to_vec()),
        plot_id: encode(&grid.plot_id, |v| v.to_le_bytes().to_vec()),
        zone: encode(&grid.zone, |v| vec![v as u8]),
        road_style: encode(&grid.road_style, |v| vec![v]),
        tick_built: encode(&grid.tick_built, |v| v.to_le_bytes().to_vec()),
        honey_residential: encode(&grid.honey[0], |v| vec![v]),
        honey_commercial: encode(&grid.honey[1], |v| vec![v]),
        plots: encode(&grid.plots, |p| {
            let mut b = Vec::with_capacity(17);
            for v in [p.min.x, p.min.y, p.size.x, p.size.y] {
                b.extend(v.to_le_bytes());
            }
            b.push(p.land_use as u8);
            b
        }),
        plot_shapes: Some(encode(&grid.plots, |p| {
            let mut b = Vec::with_capacity(20);
            b.extend(p.mask.to_le_bytes());
            for v in [p.lot, p.built, p.rebuilt] {
                b.extend(v.to_le_bytes());
            }
            b
        })),
        lot_id: Some(encode(&grid.lot_id, |v| v.to_le_bytes().to_vec())),
        lots: Some(encode(&grid.lots, |s| {
            let mut b = Vec::with_capacity(24);
            for v in [s.min.x, s.min.y, s.size.x, s.size.y] {
                b.extend(v.to_le_bytes());
            }
            b.extend(s.mask.to_le_bytes());
            b
        })),
        road_patches: encode(&grid.road_patches, |v| v.to_le_bytes().to_vec()),
        developed: Some(BASE64.encode(pack_bits(grid.len(), grid.developed_centres()))),
        water_surface: (!grid.water_surface.is_empty())
            .then(|| encode(&grid.water_surface, |v| v.to_le_bytes().to_vec())),
        value: None,
        water_distance: None,
        road_distance: None,
        road_count: None,
        developed_distance: None,
    };
    let mut agents = Vec::new();
    let mut world_agents = world
        .try_query::<(
            &AgentId,
            &Position,
            &AgentRng,
            Option<&Developer>,
            Option<&Extender>,
            Option<&Connector>,
            Option<&PrimaryBuilder>,
            Option<&Planner>,
        )>()
        .ok_or(SaveError::NoCity)?;
    for (id, pos, rng, dev, ext, con, builder, planner) in world_agents.iter(world) {
        let kind = kind_of(dev, ext, builder, planner);
        agents.push(AgentSave {
            id: id.0,
            kind,
            position: (pos.0.x, pos.0.y),
            rng: rng.0.clone(),
            idle_ticks: dev.map_or(con.map_or(0, |c| c.misses), |d| d.idle_ticks),
            job: builder.and_then(|b| b.job.clone()),
            planner: planner.cloned(),
        });
    }
    agents.sort_by_key(|a| a.id);
    let res = |name: &str| SaveError::Corrupt {
        path: PathBuf::from("<world>"),
        message: format!("the world has no {name}"),
    };
    Ok(WorldSave {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        width: grid.width(),
        height: grid.height(),
        model_version: crate::sim::MODEL_VERSION,
        level_path: world
            .get_resource::<LevelSource>()
            .and_then(|l| l.0.clone()),
        tick: world.get_resource::<SimClock>().map_or(0, |c| c.tick),
        params: world
            .get_resource::<SimParams>()
            .ok_or_else(|| res("parameters"))?
            .clone(),
        layout: world
            .get_resource::<CityLayout>()
            .ok_or_else(|| res("layout"))?
            .clone(),
        registry: world
            .get_resource::<AgentRegistry>()
            .ok_or_else(|| res("agent registry"))?
            .clone(),
        stats: world
            .get_resource::<CityStats>()
            .cloned()
            .unwrap_or_default(),
        history: world
            .get_resource::<StatsHistory>()
            .cloned()
            .unwrap_or_default(),
        agents,
        layers,
        primaries: world
            .get_resource::<PrimaryNetwork>()
            .cloned()
            .unwrap_or_default(),
        town_hall: grid.town_hall,
        notes: Vec::new(),
    })
}

/// The save as RON text.
pub fn to_ron(save: &WorldSave) -> String {
    ron::ser::to_string_pretty(save, ron::ser::PrettyConfig::new().depth_limit(3))
        .expect("a world save always serialises")
}

/// Writes the world's city to `path` atomically.
pub fn save_world(world: &World, path: &Path) -> Result<(), SaveError> {
    let save = capture(world)?;
    write_atomic(path, to_ron(&save).as_bytes())?;
    Ok(())
}

/// Reads a save file and checks everything but its layers, without touching
/// any world ([`load_into`] checks the layers and totals before it loads).
pub fn read_save(path: &Path) -> Result<WorldSave, SaveError> {
    let text = std::fs::read_to_string(path).map_err(|source| SaveError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_save(&text, path)
}

/// Parses and checks save text; `path` only names it in errors.
pub fn parse_save(text: &str, path: &Path) -> Result<WorldSave, SaveError> {
    let syntax = |e: ron::error::SpannedError| SaveError::Syntax {
        path: path.to_path_buf(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
    };
    let header: SaveHeader = ron::from_str(text).map_err(syntax)?;
    let version_error = |message: String| SaveError::Version {
        path: path.to_path_buf(),
        message,
    };
    if header.format != FORMAT_TAG {
        return Err(version_error(format!(
            "not a Sprawl world file (format `{}`)",
            header.format
        )));
    }
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&header.version) {
        return Err(version_error(format!(
            "world file format version {} cannot be read by this Sprawl (it reads versions {OLDEST_VERSION} to {FORMAT_VERSION})",
            header.version
        )));
    }
    let corrupt = |message: String| SaveError::Corrupt {
        path: path.to_path_buf(),
        message,
    };
    for (name, side) in [("width", header.width), ("height", header.height)] {
        if !(8..=MAX_GRID_SIDE).contains(&side) {
            return Err(corrupt(format!(
                "grid {name} {side} is out of range (8 to {MAX_GRID_SIDE})"
            )));
        }
    }
    let mut save: WorldSave = ron::from_str(text).map_err(syntax)?;
    let migrated = save.params.migrate();
    save.notes.extend(migrated);
    check_save(&save).map_err(corrupt)?;
    if save.version == 1 {
        let v1: V1Seeds = ron::from_str(text).map_err(syntax)?;
        if v1.registry.spawn_points != save.layout.spawn_points {
            save.notes.push(
                "this version 1 file kept two lists of city seeds that differ (a seed was placed by hand); \
                 new agents are now born at every seed, so it does not continue exactly as it would have"
                    .into(),
            );
        }
    }
    Ok(save)
}

/// Decodes a layer, checking its size from the base64 length before decoding.
fn decode<T>(
    name: &str,
    text: &str,
    count: usize,
    width: usize,
    from: impl Fn(&[u8]) -> Option<T>,
) -> Result<Vec<T>, String> {
    let bytes_wanted = count * width;
    let max_text = bytes_wanted.div_ceil(3) * 4;
    if text.len() != max_text {
        return Err(format!(
            "layer {name} holds {} characters where {count} values need {max_text}",
            text.len()
        ));
    }
    let bytes = BASE64
        .decode(text)
        .map_err(|e| format!("layer {name} is not valid base64: {e}"))?;
    if bytes.len() != bytes_wanted {
        return Err(format!(
            "layer {name} has {} bytes, expected {bytes_wanted}",
            bytes.len()
        ));
    }
    bytes
        .chunks_exact(width)
        .map(|c| from(c).ok_or_else(|| format!("layer {name} holds an invalid value")))
        .collect()
}

fn le_u16(c: &[u8]) -> Option<u16> {
    Some(u16::from_le_bytes([c[0], c[1]]))
}
fn le_u32(c: &[u8]) -> Option<u32> {
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}
fn le_f32(c: &[u8]) -> Option<f32> {
    le_u32(c).map(f32::from_bits).filter(|v| v.is_finite())
}

/// One bit per patch, set for the patches `set` lists.
fn pack_bits(n: usize, set: impl Iterator<Item = usize>) -> Vec<u8> {
    let mut bytes = vec![0u8; n.div_ceil(8)];
    for i in set {
        bytes[i / 8] |= 1 << (i % 8);
    }
    bytes
}

/// Rebuilds the grid from a save's layers, checking every value, and
/// recomputes the derived layers. Returns notes for the player.
fn grid_from(save: &WorldSave) -> Result<(PatchGrid, Vec<String>), String> {
    let n = save.width as usize * save.height as usize;
    let l = &save.layers;
    let mut notes = Vec::new();
    let mut grid = PatchGrid::new(save.width, save.height);
    grid.elevation = decode("elevation", &l.elevation, n, 4, |c| {
        le_f32(c).filter(|v| v.abs() <= MAX_ELEVATION)
    })?;
    grid.water = decode("water", &l.water, n, 1, |c| {
        (c[0] <= 1).then_some(c[0] == 1)
    })?;
    if let Some(text) = &l.water_surface {
        grid.water_surface = decode("water_surface", text, n, 4, |c| {
            le_f32(c).filter(|v| v.abs() <= MAX_ELEVATION)
        })?;
    }
    grid.road = decode("road", &l.road, n, 1, |c| RoadClass::from_byte(c[0]))?;
    grid.land_use = decode("land_use", &l.land_use, n, 1, |c| LandUse::from_byte(c[0]))?;
    grid.density = decode("density", &l.density, n, 2, |c| {
        le_u16(c).filter(|d| *d <= MAX_DENSITY_CAP)
    })?;
    grid.plot_id = decode("plot_id", &l.plot_id, n, 4, le_u32)?;
    if let Some(values) = &l.value {
        decode("value", values, n, 4, le_f32)?;
    }
    grid.zone = decode("zone", &l.zone, n, 1, |c| Zone::from_byte(c[0]))?;
    let styles = save.layout.region_styles.len();
    grid.road_style = decode("road_style", &l.road_style, n, 1, |c| {
        (c[0] as usize <= styles).then_some(c[0])
    })?;
    grid.tick_built = decode("tick_built", &l.tick_built, n, 4, |c| {
        le_u32(c).filter(|t| *t <= save.tick)
    })?;
    grid.honey[0] = decode("honey_residential", &l.honey_residential, n, 1, |c| {
        Some(c[0])
    })?;
    grid.honey[1] = decode("honey_commercial", &l.honey_commercial, n, 1, |c| {
        Some(c[0])
    })?;
    let plot_count = l.plots.len() / 4 * 3 / 17;
    if plot_count > n {
        return Err(format!(
            "layers.plots lists {plot_count} plots on a map of {n} patches"
        ));
    }
    grid.plots = decode("plots", &l.plots, plot_count, 17, |c| {
        let i = |k: usize| i32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
        Some(Plot::rect(
            IVec2::new(i(0), i(4)),
            IVec2::new(i(8), i(12)),
            LandUse::from_byte(c[16])?,
            0,
        ))
    })?;
    if let Some(text) = &l.plot_shapes {
        let shapes = decode("plot_shapes", text, plot_count, 20, |c| {
            let u = |k: usize| u32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            let mask = u64::from_le_bytes(c[0..8].try_into().ok()?);
            Some((mask, u(8), u(12), u(16)))
        })?;
        for (k, (plot, (mask, lot, built, rebuilt))) in
            grid.plots.iter_mut().zip(shapes).enumerate()
        {
            if built > save.tick || rebuilt > save.tick || rebuilt < built {
                return Err(format!(
                    "layers.plot_shapes[{k}] has ticks {built} and {rebuilt} past the clock ({}) or out of order",
                    save.tick
                ));
            }
            if mask != FULL
                && (plot.size.max_element() > LOT_SIDE
                    || mask & !rect_mask(plot.size) != 0
                    || mask == 0)
            {
                return Err(format!(
                    "layers.plot_shapes[{k}] has a patch mask outside its {}x{} box",
                    plot.size.x, plot.size.y
                ));
            }
            plot.mask = mask;
            plot.lot = lot;
            plot.built = built;
            plot.rebuilt = rebuilt;
        }
    } else {
        // Files from before lots: a plot's building dates from its first patch.
        let ticks: Vec<u32> = grid
            .plots
            .iter()
            .map(|p| {
                let live = p.land_use != LandUse::Empty && grid.contains(p.min);
                if live {
                    grid.tick_built[grid.index(p.min)]
                } else {
                    0
                }
            })
            .collect();
        for (plot, t) in grid.plots.iter_mut().zip(ticks) {
            plot.built = t;
            plot.rebuilt = t;
        }
    }
    if let Some(text) = &l.lot_id {
        grid.lot_id = decode("lot_id", text, n, 4, le_u32)?;
    }
    if let Some(text) = &l.lots {
        let count = text.len() / 4 * 3 / 24;
        if count > n {
            return Err(format!(
                "layers.lots lists {count} lots on a map of {n} patches"
            ));
        }
        grid.lots = decode("lots", text, count, 24, |c| {
            let i = |k: usize| i32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            Some(Shape {
                min: IVec2::new(i(0), i(4)),
                size: IVec2::new(i(8), i(12)),
                mask: u64::from_le_bytes(c[16..24].try_into().ok()?),
            })
        })?;
    }
    grid.rebuild_free_lots();
    let road_count = l.road_patches.len() / 4 * 3 / 4;
    if road_count > n {
        return Err(format!(
            "layers.road_patches lists {road_count} road patches on a map of {n} patches"
        ));
    }
    grid.road_patches = decode("road_patches", &l.road_patches, road_count, 4, le_u32)?;
    check_grid(&grid)?;
    let developed: Vec<usize> = match (&l.developed, &l.developed_distance) {
        (Some(bits), _) => {
            let bytes = decode("developed", bits, n.div_ceil(8), 1, |c| Some(c[0]))?;
            (0..n)
                .filter(|i| bytes[i / 8] & (1 << (i % 8)) != 0)
                .collect()
        }
        (None, Some(stamps)) => decode("developed_distance", stamps, n, 2, le_u16)?
            .iter()
            .enumerate()
            .filter(|(_, d)| **d == 0)
            .map(|(i, _)| i)
            .collect(),
        (None, None) => return Err("layers.developed is missing".into()),
    };
    let mut centres: Vec<IVec2> = developed.iter().map(|&i| grid.position(i)).collect();
    for (k, s) in save.layout.spawn_points.iter().enumerate() {
        if grid.water[grid.index(*s)] {
            return Err(format!(
                "layout.spawn_points[{k}] = ({}, {}) is on water",
                s.x, s.y
            ));
        }
        centres.push(*s);
    }
    grid.rebuild_derived(
        save.layout.stamp_radius,
        save.layout.density_radius,
        centres,
    );
    if save.version == 1 {
        let stored = [
            ("water_distance", &l.water_distance, &grid.water_distance),
            ("road_distance", &l.road_distance, &grid.road_distance),
            ("road_count", &l.road_count, &grid.road_count),
            (
                "developed_distance",
                &l.developed_distance,
                &grid.developed_distance,
            ),
        ];
        for (name, text, derived) in stored {
            let Some(text) = text.as_deref() else {
                notes.push(format!("layers.{name} was missing; recomputed"));
                continue;
            };
            if decode(name, text, n, 2, le_u16)? != *derived {
                notes.push(format!(
                    "layers.{name} did not match the map it is derived from; recomputed"
                ));
            }
        }
    }
    Ok((grid, notes))
}

/// Largest elevation (metres, either sign) a world file may hold.
const MAX_ELEVATION: f32 = 1.0e6;
/// Largest plot side a world file may hold (the `max_plot_side` range is far below).
const MAX_PLOT_SIDE: i32 = 64;

fn check_grid(grid: &PatchGrid) -> Result<(), String> {
    let n = grid.len();
    let plots = grid.plots.len();
    for (k, plot) in grid.plots.iter().enumerate() {
        let sides = 1..=MAX_PLOT_SIDE;
        if !sides.contains(&plot.size.x)
            || !sides.contains(&plot.size.y)
            || !grid.contains(plot.min)
            || !grid.contains(plot.min + plot.size - IVec2::ONE)
        {
            return Err(format!(
                "layers.plots[{k}] at ({}, {}) size {}x{} lies outside the map",
                plot.min.x, plot.min.y, plot.size.x, plot.size.y
            ));
        }
    }
    for i in 0..n {
        let p = grid.position(i);
        let at = format!("({}, {})", p.x, p.y);
        let (id, usage, density) = (grid.plot_id[i], grid.land_use[i], grid.density[i]);
        if id as usize > plots {
            return Err(format!(
                "layers.plot_id at {at} is {id}, but there are only {plots} plots"
            ));
        }
        let plot = grid.plot_at(i);
        let plot_use = plot.map_or(LandUse::Empty, |p| p.land_use);
        if usage != plot_use || (id != 0 && usage == LandUse::Empty) {
            return Err(format!(
                "layers.land_use at {at} is {} but its plot is {}",
                usage.name(),
                plot_use.name()
            ));
        }
        if (usage == LandUse::Empty) != (density == 0) {
            return Err(format!(
                "layers.density at {at} is {density} on {} land",
                usage.name()
            ));
        }
        if let Some(plot) = plot {
            let inside = plot.patches().any(|q| q == p);
            // A building is raised as a whole: one density on every patch.
            let first = grid.density[grid.index(plot.first_patch())];
            if !inside || density != first {
                return Err(format!(
                    "layers.plot_id at {at} names plot {id}, which does not cover it at one density"
                ));
            }
        }
        if usage != LandUse::Empty && (grid.is_road(i) || grid.water[i]) {
            return Err(format!(
                "layers.land_use at {at}: a building stands on a road or on water"
            ));
        }
    }
    for (k, plot) in grid.plots.iter().enumerate() {
        if plot.land_use != LandUse::Empty
            && let Some(q) = plot
                .patches()
                .find(|q| grid.plot_id[grid.index(*q)] as usize != k + 1)
        {
            return Err(format!(
                "layers.plots[{k}] covers ({}, {}), which the plot_id layer gives to another plot",
                q.x, q.y
            ));
        }
    }
    check_lots(grid)?;
    let mut listed = vec![false; n];
    for (k, &i) in grid.road_patches.iter().enumerate() {
        let i = i as usize;
        if i >= n || !grid.is_road(i) || listed[i] {
            return Err(format!(
                "layers.road_patches[{k}] = {i} names no road patch, or one already listed"
            ));
        }
        listed[i] = true;
    }
    if let Some(i) = (0..n).find(|&i| grid.is_road(i) && !listed[i]) {
        let p = grid.position(i);
        return Err(format!(
            "layers.road at ({}, {}) is a road the road_patches list misses",
            p.x, p.y
        ));
    }
    Ok(())
}

/// Lots must lie on the map, within a lot's box, and agree with the lot
/// layer; a plot's lot must be a lot (or 0).
fn check_lots(grid: &PatchGrid) -> Result<(), String> {
    let lots = grid.lots.len();
    for (k, lot) in grid.lots.iter().enumerate() {
        if lot.size == IVec2::ZERO {
            continue;
        }
        let sides = 1..=LOT_SIDE;
        if !sides.contains(&lot.size.x)
            || !sides.contains(&lot.size.y)
            || !grid.contains(lot.min)
            || !grid.contains(lot.min + lot.size - IVec2::ONE)
            || (lot.mask != FULL && (lot.mask & !rect_mask(lot.size) != 0 || lot.mask == 0))
        {
            return Err(format!(
                "layers.lots[{k}] at ({}, {}) size {}x{} lies outside the map or its box",
                lot.min.x, lot.min.y, lot.size.x, lot.size.y
            ));
        }
        if let Some(q) = lot
            .patches()
            .find(|q| grid.lot_id[grid.index(*q)] as usize != k + 1)
        {
            return Err(format!(
                "layers.lots[{k}] covers ({}, {}), which the lot_id layer gives to another lot",
                q.x, q.y
            ));
        }
    }
    for (i, &id) in grid.lot_id.iter().enumerate() {
        let p = grid.position(i);
        if id as usize > lots || (id != 0 && !grid.lots[id as usize - 1].contains(p)) {
            return Err(format!(
                "layers.lot_id at ({}, {}) is {id}, which names no lot covering it",
                p.x, p.y
            ));
        }
        if id != 0 && (grid.is_road(i) || grid.water[i]) {
            return Err(format!(
                "layers.lot_id at ({}, {}): a lot lies on a road or on water",
                p.x, p.y
            ));
        }
    }
    for (k, plot) in grid.plots.iter().enumerate() {
        if plot.lot as usize > lots {
            return Err(format!(
                "layers.plot_shapes[{k}] names lot {}, but there are only {lots} lots",
                plot.lot
            ));
        }
    }
    Ok(())
}

/// The running totals must count what the layers hold (the agents keep
/// them up to date incrementally, so a mismatch means a damaged file).
fn check_totals(grid: &PatchGrid, stats: &CityStats) -> Result<(), String> {
    let mut patches = [0u32; LAND_USES];
    let mut population = [0u64; LAND_USES];
    let mut elevation = 0f64;
    for i in 0..grid.len() {
        let k = grid.land_use[i] as usize;
        if grid.land_use[i] != LandUse::Empty {
            patches[k] += 1;
            population[k] += grid.density[i] as u64;
            elevation += grid.elevation[i] as f64;
        }
    }
    let mut buildings = [0u32; LAND_USES];
    for plot in &grid.plots {
        if plot.land_use != LandUse::Empty {
            buildings[plot.land_use as usize] += 1;
        }
    }
    let checks = [
        ("stats.built_patches", patches != stats.built_patches),
        ("stats.population", population != stats.population),
        ("stats.buildings", buildings != stats.buildings),
        (
            "stats.road_patches",
            grid.road_patches.len() as u32 != stats.road_patches,
        ),
        (
            "stats.built_elevation_sum",
            !close(stats.built_elevation_sum, elevation, grid.len()),
        ),
    ];
    for (name, wrong) in checks {
        if wrong {
            return Err(format!("{name} does not match the map"));
        }
    }
    Ok(())
}

/// Whether a running sum of up to `terms` values (kept in another order)
/// matches its recount, allowing for rounding in each addition.
fn close(running: f64, recount: f64, terms: usize) -> bool {
    running.is_finite() && (running - recount).abs() <= 1e-9 * terms as f64 * (1.0 + recount.abs())
}

/// Latest tick a world file may be at (the clock counts on far past any run).
pub const MAX_TICK: u32 = 2_000_000_000;

/// Everything that must hold of a save besides its layers.
fn check_save(save: &WorldSave) -> Result<(), String> {
    save.params.validate()?;
    let (w, h) = (save.width as i32, save.height as i32);
    let inside = |(x, y): (i32, i32)| x >= 0 && y >= 0 && x < w && y < h;
    let map = format!("{w}x{h}");
    if save.tick > MAX_TICK {
        return Err(format!(
            "tick {} is out of range (0 to {MAX_TICK})",
            save.tick
        ));
    }
    if save.registry.next_id > MAX_AGENT_ID {
        return Err(format!(
            "registry.next_id {} is out of range (0 to {MAX_AGENT_ID})",
            save.registry.next_id
        ));
    }
    let mut per_kind = [0u32; crate::sim::agents::AGENT_KINDS];
    let mut ids: Vec<u64> = Vec::with_capacity(save.agents.len());
    let limit: u32 = AgentKind::ALL.iter().map(|k| kind_limit(*k)).sum();
    if save.agents.len() > limit as usize {
        return Err(format!(
            "agents lists {} agents (a world holds at most {limit})",
            save.agents.len()
        ));
    }
    for (k, a) in save.agents.iter().enumerate() {
        if !inside(a.position) {
            return Err(format!(
                "agents[{k}].position ({}, {}) is off the {map} map",
                a.position.0, a.position.1
            ));
        }
        if a.id >= save.registry.next_id {
            return Err(format!(
                "agents[{k}].id {} is not below registry.next_id {}",
                a.id, save.registry.next_id
            ));
        }
        per_kind[a.kind as usize] += 1;
        ids.push(a.id);
    }
    for kind in AgentKind::ALL {
        let (n, max) = (per_kind[kind as usize], kind_limit(kind));
        if n > max {
            return Err(format!(
                "agents holds {n} {} (expected at most {max})",
                kind.name()
            ));
        }
    }
    ids.sort_unstable();
    if let Some(pair) = ids.windows(2).find(|p| p[0] == p[1]) {
        return Err(format!("agents: id {} is used twice", pair[0]));
    }
    let layout = &save.layout;
    if layout.spawn_points.is_empty() {
        return Err("layout.spawn_points is empty (a city needs at least one seed)".into());
    }
    if layout.spawn_points.len() > MAX_SPAWN_POINTS {
        return Err(format!(
            "layout.spawn_points lists {} seeds (expected at most {MAX_SPAWN_POINTS})",
            layout.spawn_points.len()
        ));
    }
    for (k, p) in layout.spawn_points.iter().enumerate() {
        if !inside((p.x, p.y)) {
            return Err(format!(
                "layout.spawn_points[{k}] = ({}, {}) is off the {map} map",
                p.x, p.y
            ));
        }
    }
    check_coordinate(
        "layout.grid_origin",
        (layout.grid_origin.x, layout.grid_origin.y),
    )?;
    if layout.region_styles.len() > 255 {
        return Err(format!(
            "layout.region_styles lists {} styles (expected at most 255)",
            layout.region_styles.len()
        ));
    }
    for (k, style) in layout.region_styles.iter().enumerate() {
        style.validate(&format!("layout.region_styles[{k}]"))?;
    }
    for (name, param, v) in [
        (
            "layout.stamp_radius",
            "road_stamp_radius",
            layout.stamp_radius,
        ),
        (
            "layout.density_radius",
            "road_density_radius",
            layout.density_radius,
        ),
    ] {
        let (lo, hi, range) = SimParams::range_of(param).expect("radii have ranges");
        if (v as f32) < lo || (v as f32) > hi {
            return Err(format!("{name} = {v} is out of range (expected {range})"));
        }
    }
    if save.params.service_distance as i32 >= layout.stamp_radius {
        return Err(format!(
            "params.service_distance ({}) must be smaller than layout.stamp_radius ({})",
            save.params.service_distance, layout.stamp_radius
        ));
    }
    for (name, v) in [
        ("layout.relief", layout.relief),
        ("layout.water_level", layout.water_level),
        ("layout.datum", layout.datum),
        ("layout.seed_elevation", layout.seed_elevation),
    ] {
        if !v.is_finite() || v.abs() > MAX_ELEVATION {
            return Err(format!(
                "{name} = {v} is out of range (expected a number of metres within {MAX_ELEVATION})"
            ));
        }
    }
    if layout.relief <= 0.0 {
        return Err(format!(
            "layout.relief = {} is out of range (expected above 0)",
            layout.relief
        ));
    }
    let history = &save.history;
    if history.rows.len() > 4 * HISTORY_CAP {
        return Err(format!(
            "history.rows lists {} rows (expected at most {})",
            history.rows.len(),
            4 * HISTORY_CAP
        ));
    }
    if history.samples > MAX_TICK as u64 {
        return Err(format!(
            "history.samples = {} is out of range (0 to {MAX_TICK})",
            history.samples
        ));
    }
    if !history.stride.is_power_of_two() {
        return Err(format!(
            "history.stride = {} is not a power of two",
            history.stride
        ));
    }
    if let Some(k) = (0..history.rows.len()).find(|&k| {
        history.rows[k].tick > save.tick
            || (k > 0 && history.rows[k].tick <= history.rows[k - 1].tick)
    }) {
        return Err(format!(
            "history.rows[{k}].tick {} is out of order or after the world's tick {}",
            history.rows[k].tick, save.tick
        ));
    }
    Ok(())
}

/// Most agents of one kind a world holds: the top of its parameter's range.
fn kind_limit(kind: AgentKind) -> u32 {
    SimParams::range_of(kind.name()).map_or(0, |(_, max, _)| max as u32)
}

/// Replaces the world's city with a checked save (nothing is touched if the save is bad).
///
/// Returns notes for the player: an old version, layers recomputed.
pub fn load_into(
    world: &mut World,
    mut save: WorldSave,
    path: &Path,
) -> Result<Vec<String>, SaveError> {
    let (mut grid, notes) = check_save(&save)
        .and_then(|()| grid_from(&save))
        .and_then(|(grid, notes)| check_totals(&grid, &save.stats).map(|()| (grid, notes)))
        .map_err(|message| SaveError::Corrupt {
            path: path.to_path_buf(),
            message,
        })?;
    let mut network = std::mem::take(&mut save.primaries);
    network
        .rebuild(&mut grid, &save.params)
        .map_err(|message| SaveError::Corrupt {
            path: path.to_path_buf(),
            message,
        })?;
    if save.town_hall != 0
        && grid
            .plots
            .get(save.town_hall as usize - 1)
            .is_none_or(|p| p.land_use != LandUse::Civic)
    {
        return Err(SaveError::Corrupt {
            path: path.to_path_buf(),
            message: format!(
                "town_hall {} is not a civic plot (0, or the id of one)",
                save.town_hall
            ),
        });
    }
    grid.town_hall = save.town_hall;
    crate::sim::access::refresh(&mut grid, &save.params, &save.layout);
    crate::sim::services::refresh(&mut grid, &save.params);
    let mut notes = std::mem::take(&mut save.notes)
        .into_iter()
        .chain(notes)
        .collect::<Vec<_>>();
    if save.version < FORMAT_VERSION {
        notes.insert(
            0,
            format!(
                "{} is a version {} world file: it was read exactly and will be saved as version {FORMAT_VERSION}",
                path.display(),
                save.version
            ),
        );
    }
    if save.model_version != crate::sim::MODEL_VERSION {
        notes.push(format!(
            "this world grew under model version {}; this Sprawl runs model version {} (see MODEL_VERSION), so it continues under the current rules and does not continue exactly as it would have",
            save.model_version,
            crate::sim::MODEL_VERSION
        ));
    }
    // Version 1 histories kept no sample count: every row was kept.
    save.history.samples = save.history.samples.max(save.history.rows.len() as u64);
    save.history.thin();
    // Rows written before residents and jobs were counted get them from
    // their population, at the world's rates.
    for row in &mut save.history.rows {
        if row.residents == 0 && row.jobs == 0 {
            let mut population = [0; LAND_USES];
            population[LandUse::Residential as usize] = row.residential_population;
            population[LandUse::Commercial as usize] = row.commercial_population;
            (row.residents, row.jobs) =
                crate::sim::stats::residents_and_jobs(&population, &save.params);
        }
    }
    let old: Vec<Entity> = world
        .query_filtered::<Entity, With<AgentId>>()
        .iter(world)
        .collect();
    for e in old {
        world.despawn(e);
    }
    for a in save.agents {
        let mut e = world.spawn((
            AgentId(a.id),
            Position(IVec2::new(a.position.0, a.position.1)),
            AgentRng(a.rng),
        ));
        match a.kind {
            AgentKind::Extender => {
                e.insert(Extender);
            }
            AgentKind::Connector => {
                e.insert(Connector {
                    misses: a.idle_ticks,
                });
            }
            AgentKind::Primary => {
                e.insert(PrimaryBuilder { job: a.job });
            }
            AgentKind::Residential | AgentKind::Commercial | AgentKind::Industrial => {
                e.insert(Developer {
                    kind: a.kind.developer_use().unwrap_or(LandUse::Residential),
                    idle_ticks: a.idle_ticks,
                });
            }
            AgentKind::ParkPlanner | AgentKind::CivicPlanner | AgentKind::CemeteryPlanner => {
                let kind = a.kind.planner().unwrap_or(PlannerKind::Park);
                e.insert(
                    a.planner
                        .filter(|p| p.kind == kind)
                        .unwrap_or_else(|| Planner::new(kind)),
                );
            }
        }
    }
    world.insert_resource(crate::sim::streets::StreetGraph::build_with(
        &grid, &network,
    ));
    world.insert_resource(network);
    world.insert_resource(grid);
    world.insert_resource(save.params);
    world.insert_resource(save.layout);
    world.insert_resource(save.registry);
    world.insert_resource(save.stats);
    world.insert_resource(save.history);
    world.insert_resource(SimClock { tick: save.tick });
    world.insert_resource(AgentCounts::default());
    world.insert_resource(LevelSource(save.level_path));
    let epoch = world.get_resource::<CityEpoch>().map_or(0, |e| e.0);
    world.insert_resource(CityEpoch(epoch + 1));
    Ok(notes)
}

/// Reads `path` and loads it into `world`; on any error the world is unchanged.
pub fn load_world(world: &mut World, path: &Path) -> Result<Vec<String>, SaveError> {
    let save = read_save(path)?;
    load_into(world, save, path)
}

/// Saves the world as the newest of `keep` rotating autosaves in `dir`
/// (`autosave-1.ron` newest, `autosave-2.ron` older, ...). The new save is
/// written completely before any older one is shifted or dropped.
pub fn autosave(world: &World, dir: &Path, keep: u32) -> Result<PathBuf, SaveError> {
    let keep = keep.max(1);
    let name = |n: u32| dir.join(format!("autosave-{n}.ron"));
    let write_error = |path: &Path, source| {
        SaveError::Write(WriteError {
            path: path.to_path_buf(),
            source,
        })
    };
    std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
    let fresh = dir.join("autosave-new.ron");
    save_world(world, &fresh)?;
    let _ = std::fs::remove_file(name(keep));
    for n in (1..keep).rev() {
        if name(n).exists() {
            std::fs::rename(name(n), name(n + 1)).map_err(|e| write_error(&name(n), e))?;
        }
    }
    std::fs::rename(&fresh, name(1)).map_err(|e| write_error(&name(1), e))?;
    Ok(name(1))
}
