//! World saves: the whole world (grid, agents with their state and random
//! streams, parameters, layout, statistics, clock, level reference) in one
//! RON file, written atomically.
//!
//! Loading checks the format version and the claimed grid size before
//! anything of that size is allocated, then checks every layer's length and
//! every index, and only then touches the running world: a bad file leaves
//! it exactly as it was.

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
    Position,
};
use crate::sim::grid::{LandUse, MAX_GRID_SIDE, PatchGrid, Plot, RoadClass, Zone};
use crate::sim::params::{MAX_AGENTS_PER_KIND, SimParams};
use crate::sim::schedule::SimClock;
use crate::sim::setup::{CityEpoch, CityLayout};
use crate::sim::stats::{CityStats, StatsHistory};

/// Version of the save format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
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
}

/// The grid layers of a save, each a base64 string.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Layers {
    elevation: String,
    water: String,
    water_distance: String,
    road: String,
    road_distance: String,
    road_count: String,
    developed_distance: String,
    land_use: String,
    density: String,
    plot_id: String,
    value: String,
    zone: String,
    road_style: String,
    tick_built: String,
    honey_residential: String,
    honey_commercial: String,
    plots: String,
    road_patches: String,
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
        water_distance: encode(&grid.water_distance, |v| v.to_le_bytes().to_vec()),
        road: encode(&grid.road, |v| vec![v as u8]),
        road_distance: encode(&grid.road_distance, |v| v.to_le_bytes().to_vec()),
        road_count: encode(&grid.road_count, |v| v.to_le_bytes().to_vec()),
        developed_distance: encode(&grid.developed_distance, |v| v.to_le_bytes().to_vec()),
        land_use: encode(&grid.land_use, |v| vec![v as u8]),
        density: encode(&grid.density, |v| v.to_le_bytes().to_vec()),
        plot_id: encode(&grid.plot_id, |v| v.to_le_bytes().to_vec()),
        value: encode(&grid.value, |v| v.to_le_bytes().to_vec()),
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
        road_patches: encode(&grid.road_patches, |v| v.to_le_bytes().to_vec()),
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
        )>()
        .ok_or(SaveError::NoCity)?;
    for (id, pos, rng, dev, ext, con) in world_agents.iter(world) {
        let kind = match (dev, ext) {
            (Some(d), _) if d.kind == LandUse::Commercial => AgentKind::Commercial,
            (Some(_), _) => AgentKind::Residential,
            (None, Some(_)) => AgentKind::Extender,
            (None, None) => AgentKind::Connector,
        };
        agents.push(AgentSave {
            id: id.0,
            kind,
            position: (pos.0.x, pos.0.y),
            rng: rng.0.clone(),
            idle_ticks: dev.map_or(con.map_or(0, |c| c.misses), |d| d.idle_ticks),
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

/// Reads and fully checks a save file, without touching any world.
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
    if header.version != FORMAT_VERSION {
        return Err(version_error(format!(
            "world file format version {} cannot be read by this Sprawl (it reads version {FORMAT_VERSION})",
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
    let save: WorldSave = ron::from_str(text).map_err(syntax)?;
    check_save(&save).map_err(corrupt)?;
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

/// Rebuilds the grid from a checked save's layers.
fn grid_from(save: &WorldSave) -> Result<PatchGrid, String> {
    let n = save.width as usize * save.height as usize;
    let l = &save.layers;
    let mut grid = PatchGrid::new(save.width, save.height);
    grid.elevation = decode("elevation", &l.elevation, n, 4, le_f32)?;
    grid.water = decode("water", &l.water, n, 1, |c| {
        (c[0] <= 1).then_some(c[0] == 1)
    })?;
    grid.water_distance = decode("water_distance", &l.water_distance, n, 2, le_u16)?;
    grid.road = decode("road", &l.road, n, 1, |c| RoadClass::from_byte(c[0]))?;
    grid.road_distance = decode("road_distance", &l.road_distance, n, 2, le_u16)?;
    grid.road_count = decode("road_count", &l.road_count, n, 2, le_u16)?;
    grid.developed_distance = decode("developed_distance", &l.developed_distance, n, 2, le_u16)?;
    grid.land_use = decode("land_use", &l.land_use, n, 1, |c| LandUse::from_byte(c[0]))?;
    grid.density = decode("density", &l.density, n, 2, le_u16)?;
    grid.plot_id = decode("plot_id", &l.plot_id, n, 4, le_u32)?;
    grid.value = decode("value", &l.value, n, 4, le_f32)?;
    grid.zone = decode("zone", &l.zone, n, 1, |c| Zone::from_byte(c[0]))?;
    grid.road_style = decode("road_style", &l.road_style, n, 1, |c| Some(c[0]))?;
    grid.tick_built = decode("tick_built", &l.tick_built, n, 4, le_u32)?;
    grid.honey[0] = decode("honey_residential", &l.honey_residential, n, 1, |c| {
        Some(c[0])
    })?;
    grid.honey[1] = decode("honey_commercial", &l.honey_commercial, n, 1, |c| {
        Some(c[0])
    })?;
    let plot_count = l.plots.len() / 4 * 3 / 17;
    if plot_count > n {
        return Err(format!("{plot_count} plots on a map of {n} patches"));
    }
    grid.plots = decode("plots", &l.plots, plot_count, 17, |c| {
        let i = |k: usize| i32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
        Some(Plot {
            min: IVec2::new(i(0), i(4)),
            size: IVec2::new(i(8), i(12)),
            land_use: LandUse::from_byte(c[16])?,
        })
    })?;
    let road_count = l.road_patches.len() / 4 * 3 / 4;
    if road_count > n {
        return Err(format!("{road_count} road patches on a map of {n} patches"));
    }
    grid.road_patches = decode("road_patches", &l.road_patches, road_count, 4, le_u32)?;
    check_grid(&grid)?;
    Ok(grid)
}

fn check_grid(grid: &PatchGrid) -> Result<(), String> {
    let n = grid.len();
    for plot in &grid.plots {
        if plot.size.x < 1 || plot.size.y < 1 || !plot.patches().all(|p| grid.contains(p)) {
            return Err(format!("plot {plot:?} lies outside the map"));
        }
    }
    if let Some(bad) = grid
        .plot_id
        .iter()
        .find(|id| **id as usize > grid.plots.len())
    {
        return Err(format!("plot id {bad} refers to no plot"));
    }
    if let Some(bad) = grid
        .road_patches
        .iter()
        .find(|i| **i as usize >= n || !grid.is_road(**i as usize))
    {
        return Err(format!(
            "road list names patch {bad}, which carries no road"
        ));
    }
    Ok(())
}

/// The running totals must count what the layers hold (the agents keep
/// them up to date incrementally, so a mismatch means a damaged file).
fn check_totals(grid: &PatchGrid, stats: &CityStats) -> Result<(), String> {
    let mut patches = [0u32; 3];
    let mut population = [0u64; 3];
    for i in 0..grid.len() {
        let k = grid.land_use[i] as usize;
        if grid.land_use[i] != LandUse::Empty {
            patches[k] += 1;
            population[k] += grid.density[i] as u64;
        }
    }
    let mut buildings = [0u32; 3];
    for plot in &grid.plots {
        if plot.land_use != LandUse::Empty {
            buildings[plot.land_use as usize] += 1;
        }
    }
    if patches != stats.built_patches
        || population != stats.population
        || buildings != stats.buildings
        || grid.road_patches.len() as u32 != stats.road_patches
    {
        return Err("the city's totals do not match its map".into());
    }
    Ok(())
}

/// Everything that must hold of a save besides its layers.
fn check_save(save: &WorldSave) -> Result<(), String> {
    save.params.validate()?;
    let (w, h) = (save.width as i32, save.height as i32);
    let inside = |(x, y): (i32, i32)| x >= 0 && y >= 0 && x < w && y < h;
    if save.agents.len() as u64 > 4 * MAX_AGENTS_PER_KIND as u64 {
        return Err(format!(
            "{} agents is more than any world holds",
            save.agents.len()
        ));
    }
    for a in &save.agents {
        if !inside(a.position) {
            return Err(format!(
                "agent {} stands outside the map at {:?}",
                a.id, a.position
            ));
        }
        if a.id >= save.registry.next_id {
            return Err(format!(
                "agent {} was born after the registry's last id",
                a.id
            ));
        }
    }
    if save.layout.spawn_points.is_empty()
        || !save.layout.spawn_points.iter().all(|p| inside((p.x, p.y)))
    {
        return Err("city seeds missing or outside the map".into());
    }
    if save.layout.region_styles.len() > 255 {
        return Err("more than 255 road styles".into());
    }
    let max = crate::sim::params::MAX_RADIUS as i32;
    for (name, r) in [
        ("stamp radius", save.layout.stamp_radius),
        ("road density radius", save.layout.density_radius),
    ] {
        if !(1..=max).contains(&r) {
            return Err(format!("layout {name} {r} is out of range (1 to {max})"));
        }
    }
    let finite = [
        save.layout.relief,
        save.layout.water_level,
        save.layout.seed_elevation,
    ];
    if !finite.iter().all(|v| v.is_finite()) || save.layout.relief <= 0.0 {
        return Err("layout heights are not finite numbers".into());
    }
    for style in &save.layout.region_styles {
        if style.grid_spacing == 0
            || !style.grid_deviation.is_finite()
            || style.grid_deviation < 0.0
        {
            return Err(format!("road style {style:?} is invalid"));
        }
    }
    Ok(())
}

/// Replaces the world's city with a checked save (nothing is touched if the save is bad).
pub fn load_into(world: &mut World, save: WorldSave, path: &Path) -> Result<(), SaveError> {
    let grid = grid_from(&save)
        .and_then(|grid| check_totals(&grid, &save.stats).map(|()| grid))
        .map_err(|message| SaveError::Corrupt {
            path: path.to_path_buf(),
            message,
        })?;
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
            AgentKind::Residential | AgentKind::Commercial => {
                let kind = if a.kind == AgentKind::Commercial {
                    LandUse::Commercial
                } else {
                    LandUse::Residential
                };
                e.insert(Developer {
                    kind,
                    idle_ticks: a.idle_ticks,
                });
            }
        }
    }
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
    Ok(())
}

/// Reads `path` and loads it into `world`; on any error the world is unchanged.
pub fn load_world(world: &mut World, path: &Path) -> Result<(), SaveError> {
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
