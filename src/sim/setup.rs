//! Founding a city: turns a [`Level`] into the grid, the city-wide constants
//! and the empty agent registry. Agents themselves are spawned by the first
//! tick's population sync, so a founded world and a ticking world share one
//! code path.

use bevy::math::IVec2;
use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::agents::{AgentCounts, AgentId, AgentRegistry};
use crate::sim::grid::{PatchGrid, RoadClass};
use crate::sim::level::{Area, Level};
use crate::sim::primaries::{PrimaryJob, PrimaryNetwork, PrimaryRoad, PrimarySource};
use crate::sim::roads::{lay_road, style_at};
use crate::sim::schedule::SimClock;
use crate::sim::stats::{CityStats, StatsHistory};
use crate::sim::terrain::{self, mean_land_elevation};

/// Counts the cities founded (or loaded) in this world, so views know when
/// to throw their geometry away and start again.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CityEpoch(pub u64);

/// City-wide constants fixed when the city is founded.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CityLayout {
    /// Name of the level the city was founded from.
    pub level_name: String,
    /// Patch every road grid is aligned to.
    pub grid_origin: IVec2,
    /// Road styles of the level's road regions (patch style n > 0 is entry n - 1).
    pub region_styles: Vec<crate::sim::params::RoadStyle>,
    /// City seed points, the level's and those placed since: new agents are
    /// born at them, and idle extenders return to them.
    pub spawn_points: Vec<IVec2>,
    /// Radius of the road and development distance stamps.
    pub stamp_radius: i32,
    /// Half-size of the road density window.
    pub density_radius: i32,
    /// Metres of the terrain's full height range.
    pub relief: f32,
    /// Height the range starts from, metres: 0 for generated terrain and
    /// plain images (black is 0 m), the lowest point for elevation data in
    /// metres; worlds saved before it existed read 0.
    #[serde(default)]
    pub datum: f32,
    /// Water surface, metres.
    pub water_level: f32,
    /// The elevation term's fixed reference, metres: the mean elevation of
    /// the land within [`ELEVATION_REFERENCE_RADIUS`] of the level's seeds
    /// at founding (the land within the city's first reach). It never
    /// climbs with what is built, so the term steers instead of chasing
    /// itself. Saves of model version 6 and before keep the mean within
    /// 80 m of the first seed they were founded with.
    pub seed_elevation: f32,
}

/// What building the terrain found worth telling the player (a water
/// mask drawn, lakes filled), in words; empty for most levels.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct TerrainNotes(pub Vec<String>);

impl CityLayout {
    /// The top of the terrain's height range, metres: where the views'
    /// land colours reach their lightest.
    pub fn colour_top(&self) -> f32 {
        self.datum + self.relief
    }

    /// The bottom of the land colours, metres: the sea's surface, or the
    /// lowest ground where the land lies above it.
    pub fn colour_floor(&self) -> f32 {
        self.water_level.max(self.datum)
    }
}

/// Half-size, in patches (300 m), of the land around each seed whose mean
/// elevation is the elevation term's reference: half the primary spacing,
/// the land a young town reaches.
pub const ELEVATION_REFERENCE_RADIUS: i32 = 30;

/// Builds a new city from `level` into `world`, replacing any city there.
///
/// The error is a one-line reason (the caller adds the file name).
pub fn found_city(world: &mut World, level: &Level) -> Result<(), String> {
    // Levels built in code (tests, the UI) get the same checks as files.
    level.validate()?;
    let (w, h) = level.size;
    let field = terrain::heightfield(&level.terrain, w, h)?;
    let mut grid = PatchGrid::new(w, h);
    terrain::apply(&mut grid, &field);
    world.insert_resource(TerrainNotes(field.notes.clone()));

    let seeds: Vec<IVec2> = level
        .seeds()
        .iter()
        .map(|&(x, y)| IVec2::new(x, y))
        .collect();
    for (n, s) in seeds.iter().enumerate() {
        if grid.water[grid.index(*s)] {
            return Err(format!("city_seeds[{n}] = ({}, {}) is on water", s.x, s.y));
        }
    }
    paint_regions(&mut grid, level);

    let params = &level.params;
    let origin = params
        .grid_origin
        .map(|(x, y)| IVec2::new(x, y))
        .unwrap_or(seeds[0]);
    let seed_elevation = mean_land_elevation(&grid, &seeds, ELEVATION_REFERENCE_RADIUS);
    let layout = CityLayout {
        level_name: level.name.clone(),
        grid_origin: origin,
        region_styles: level.road_regions.iter().map(|r| r.style).collect(),
        spawn_points: seeds.clone(),
        stamp_radius: params.road_stamp_radius as i32,
        density_radius: params.road_density_radius as i32,
        relief: field.relief,
        datum: field.datum,
        water_level: field.sea_level,
        seed_elevation,
    };
    for &s in &seeds {
        lay_seed_roads(&mut grid, &layout, params, s);
        PatchGrid::stamp_distance(&mut grid.developed_distance, w, h, s, layout.stamp_radius);
    }
    let mut stats = CityStats {
        road_patches: grid.road_patches.len() as u32,
        ..Default::default()
    };
    let network = level_primaries(&mut grid, &layout, params, &mut stats, level)?;
    let every = world
        .get_resource::<StatsHistory>()
        .map_or(StatsHistory::default().every, |h| h.every);
    despawn_agents(world);
    world.insert_resource(AgentRegistry {
        seed: level.seed,
        next_id: 0,
    });
    world.insert_resource(AgentCounts::default());
    world.insert_resource(stats);
    world.insert_resource(StatsHistory::new(every));
    world.insert_resource(SimClock::default());
    world.insert_resource(params.clone());
    crate::sim::access::refresh(&mut grid, params, &layout);
    world.insert_resource(layout);
    grid.street_changes.clear();
    world.insert_resource(crate::sim::streets::StreetGraph::build_with(
        &grid, &network,
    ));
    world.insert_resource(network);
    world.insert_resource(grid);
    let epoch = world.get_resource::<CityEpoch>().map_or(0, |e| e.0);
    world.insert_resource(CityEpoch(epoch + 1));
    Ok(())
}

/// The level's primary roads: literal ones laid now, routed ones queued
/// for the builders, leg by leg, ahead of the routes they plan themselves.
fn level_primaries(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    params: &crate::sim::params::SimParams,
    stats: &mut CityStats,
    level: &Level,
) -> Result<PrimaryNetwork, String> {
    let mut network = PrimaryNetwork::default();
    for (n, road) in level.primary_roads.iter().enumerate() {
        let points: Vec<Vec2> = road.points.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        let route = network.new_route();
        if road.routed {
            let legs = PrimaryJob::legs(PrimarySource::Level, route, &points);
            network.plan.queue.extend(legs);
            continue;
        }
        PrimaryNetwork::check_literal(
            grid,
            &points,
            params.max_demolish_density,
            params.max_primary_bridge,
        )
        .map_err(|e| format!("primary_roads[{n}]: {e}"))?;
        let road = PrimaryRoad::new(points, route, PrimarySource::Level, false, 0);
        network.lay(grid, layout, stats, road, params);
    }
    Ok(network)
}

fn despawn_agents(world: &mut World) {
    let agents: Vec<Entity> = world
        .query_filtered::<Entity, With<AgentId>>()
        .iter(world)
        .collect();
    for e in agents {
        world.despawn(e);
    }
}

/// Writes the level's zones and road regions into their layers.
fn paint_regions(grid: &mut PatchGrid, level: &Level) {
    for (n, region) in level.road_regions.iter().enumerate() {
        let style = (n + 1).min(u8::MAX as usize) as u8;
        for i in area_patches(grid, &region.area) {
            grid.road_style[i] = style;
        }
    }
    for region in &level.zones {
        for i in area_patches(grid, &region.area) {
            grid.zone[i] = region.zone;
        }
    }
}

/// Flat indices of the on-grid patches of `area` (scans only its bounding box).
pub fn area_patches(grid: &PatchGrid, area: &Area) -> Vec<usize> {
    let (lo, hi) = match area {
        Area::Rect { min, max } => (IVec2::new(min.0, min.1), IVec2::new(max.0, max.1)),
        Area::Circle { centre, radius } => {
            let r = radius.ceil() as i32;
            let c = IVec2::new(centre.0, centre.1);
            (c - IVec2::splat(r), c + IVec2::splat(r))
        }
    };
    if hi.x < 0 || hi.y < 0 || lo.x >= grid.width() as i32 || lo.y >= grid.height() as i32 {
        return Vec::new();
    }
    let (lo, hi) = (grid.clamp(lo), grid.clamp(hi));
    (lo.y..=hi.y)
        .flat_map(|y| (lo.x..=hi.x).map(move |x| (x, y)))
        .filter(|&(x, y)| area.contains(x, y))
        .map(|(x, y)| grid.index(IVec2::new(x, y)))
        .collect()
}

/// Lays the cross of roads a city starts from, snapped to the local road grid.
fn lay_seed_roads(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    params: &crate::sim::params::SimParams,
    seed: IVec2,
) {
    let style = style_at(grid, layout, params, grid.index(seed));
    let centre = if style.is_organic() {
        seed
    } else {
        let s = style.grid_spacing as i32;
        let rel = seed - layout.grid_origin;
        let snapped = IVec2::new(
            (rel.x as f32 / s as f32).round() as i32 * s,
            (rel.y as f32 / s as f32).round() as i32 * s,
        );
        grid.clamp(layout.grid_origin + snapped)
    };
    if grid.water[grid.index(centre)] {
        return;
    }
    lay_road(grid, layout, centre, RoadClass::Tertiary, 0);
    let arm = params.seed_road_length as i32;
    for dir in crate::sim::grid::ORTHOGONAL {
        for step in 1..=arm {
            let p = centre + dir * step;
            match grid.try_index(p) {
                Some(i) if !grid.water[i] => lay_road(grid, layout, p, RoadClass::Tertiary, 0),
                _ => break,
            }
        }
    }
}
