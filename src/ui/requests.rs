//! Actions the panels ask for that need the whole world (found a city,
//! save, load, place a seed), carried out by one exclusive system.

use std::path::PathBuf;

use bevy::math::IVec2;
use bevy::prelude::*;

use crate::io::level::Level;
use crate::io::save::{LevelSource, load_world, save_world};
use crate::sim::setup::found_city;
use crate::sim::zoning::plant_city_seed;
use crate::ui::UiState;

/// A request from the panels.
#[derive(Clone, Debug)]
pub enum WorldRequest {
    /// Found a new city from a level (and remember where it came from).
    Found(Box<Level>, Option<PathBuf>),
    /// Save the world to a file.
    Save(PathBuf),
    /// Replace the world with a saved one.
    Load(PathBuf),
    /// Place an extra city seed.
    Seed(IVec2),
    /// Write the city as GeoJSON (buildings, streets, water) to a file,
    /// with the map's south-west corner at (longitude, latitude).
    ExportGeoJson(PathBuf, (f64, f64)),
    /// Write the city as a glTF binary (`.glb`) to a file.
    ExportGltf(PathBuf),
    /// Lay a primary road through these points (metres): as drawn, or
    /// routed along the terrain by a builder.
    LayPrimary(Vec<Vec2>, bool),
    /// Take up the primary road laid last, if the simulation has not run since.
    UndoPrimary,
    /// Remove the primary route whose band covers this patch.
    RemovePrimary(IVec2),
}

/// The world as it stood before the overseer's last primary road, for one
/// undo until the simulation runs on.
#[derive(Resource)]
pub struct PrimaryUndo {
    tick: u32,
    grid: crate::sim::grid::PatchGrid,
    network: crate::sim::primaries::PrimaryNetwork,
    stats: crate::sim::stats::CityStats,
}

impl PrimaryUndo {
    /// Whether it can still be undone at `tick` (the simulation has not run on).
    pub fn fresh(&self, tick: u32) -> bool {
        self.tick == tick
    }
}

/// Requests waiting for the next frame.
#[derive(Resource, Default)]
pub struct WorldRequests(pub Vec<WorldRequest>);

pub(super) fn plugin(app: &mut App) {
    app.init_resource::<WorldRequests>();
    app.add_systems(Update, apply_requests);
}

fn apply_requests(world: &mut World) {
    let requests = std::mem::take(&mut world.resource_mut::<WorldRequests>().0);
    for request in requests {
        let outcome = apply(world, request);
        let mut ui = world.resource_mut::<UiState>();
        match outcome {
            Ok(news) => ui.say(news),
            Err(e) => ui.warn(e),
        }
    }
}

fn apply(world: &mut World, request: WorldRequest) -> Result<String, String> {
    // Only the overseer's last primary road can be taken up, and only while
    // nothing else has changed the world since.
    if !matches!(
        request,
        WorldRequest::UndoPrimary
            | WorldRequest::Save(_)
            | WorldRequest::ExportGeoJson(..)
            | WorldRequest::ExportGltf(_)
    ) {
        world.remove_resource::<PrimaryUndo>();
    }
    match request {
        WorldRequest::Found(level, path) => {
            found_city(world, &level)?;
            world.insert_resource(LevelSource(path));
            let mut news = format!("founded {}", level.name);
            for note in &level.notes {
                news.push_str("; ");
                news.push_str(note);
            }
            Ok(news)
        }
        WorldRequest::Save(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            save_world(world, &path).map_err(|e| e.to_string())?;
            Ok(format!("saved {}", path.display()))
        }
        WorldRequest::Load(path) => {
            let notes = load_world(world, &path).map_err(|e| e.to_string())?;
            let mut news = format!("loaded {}", path.display());
            for note in notes {
                news.push_str("; ");
                news.push_str(&note);
            }
            Ok(news)
        }
        WorldRequest::ExportGeoJson(path, origin) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            crate::sim::streets::refresh(world);
            let grid = world
                .get_resource::<crate::sim::grid::PatchGrid>()
                .ok_or("no city to export")?;
            let graph = world.resource::<crate::sim::streets::StreetGraph>();
            let place = crate::io::geojson::Placement {
                origin,
                local_metres: false,
            };
            crate::io::geojson::write_geojson(&path, grid, graph, &place)
                .map_err(|e| e.to_string())?;
            Ok(format!("exported {}", path.display()))
        }
        WorldRequest::ExportGltf(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            crate::sim::streets::refresh(world);
            let grid = world
                .get_resource::<crate::sim::grid::PatchGrid>()
                .ok_or("no city to export")?;
            let layout = world.resource::<crate::sim::setup::CityLayout>();
            let look = crate::scene::geometry::Look::near(
                world
                    .resource::<crate::sim::params::SimParams>()
                    .max_density,
                layout.water_level,
                world
                    .get_resource::<crate::sim::SimClock>()
                    .map_or(0, |c| c.tick),
            );
            let summary = crate::io::gltf::write_glb(
                &path,
                grid,
                world.resource::<crate::sim::streets::StreetGraph>(),
                layout.colour_top(),
                look,
            )
            .map_err(|e| e.to_string())?;
            Ok(format!(
                "exported {} ({} triangles)",
                path.display(),
                summary.triangles
            ))
        }
        WorldRequest::LayPrimary(points, routed) => lay_primary(world, points, routed),
        WorldRequest::UndoPrimary => {
            let tick = world.resource::<crate::sim::SimClock>().tick;
            let Some(undo) = world.remove_resource::<PrimaryUndo>() else {
                return Err("no primary road to take up".into());
            };
            if undo.tick != tick {
                return Err("the simulation has run on since that road was laid: remove it with the remove tool".into());
            }
            let mut network = undo.network;
            let mut grid = undo.grid;
            grid.street_changes.clear();
            let params = world.resource::<crate::sim::params::SimParams>().clone();
            network.rebuild(&mut grid, &params)?;
            // The views rebuild every chunk; the resources are written in
            // place, so the views see a change, not a new city.
            let side = crate::sim::grid::CHUNK_SIDE as usize;
            for y in (0..grid.height() as i32).step_by(side) {
                for x in (0..grid.width() as i32).step_by(side) {
                    grid.mark_dirty(IVec2::new(x, y));
                }
            }
            *world.resource_mut::<crate::sim::streets::StreetGraph>() =
                crate::sim::streets::StreetGraph::build_with(&grid, &network);
            *world.resource_mut::<crate::sim::primaries::PrimaryNetwork>() = network;
            *world.resource_mut::<crate::sim::grid::PatchGrid>() = grid;
            *world.resource_mut::<crate::sim::stats::CityStats>() = undo.stats;
            Ok("took up the primary road".into())
        }
        WorldRequest::RemovePrimary(p) => {
            let removed = world.resource_scope(
                |world, mut network: Mut<crate::sim::primaries::PrimaryNetwork>| {
                    let layout = world.resource::<crate::sim::setup::CityLayout>().clone();
                    let mut grid = world.resource_mut::<crate::sim::grid::PatchGrid>();
                    let Some(i) = grid.try_index(p) else { return 0 };
                    let routes: Vec<u32> = network
                        .index()
                        .roads_covering(i)
                        .map(|r| network.roads[r as usize].route)
                        .collect();
                    let ids: Vec<u32> = network
                        .live()
                        .filter(|(_, r)| routes.contains(&r.route))
                        .map(|(id, _)| id)
                        .collect();
                    for id in &ids {
                        network.remove(&mut grid, &layout, *id);
                    }
                    ids.len()
                },
            );
            if removed == 0 {
                return Err(format!("no primary road at ({}, {})", p.x, p.y));
            }
            world.remove_resource::<PrimaryUndo>();
            crate::sim::streets::refresh(world);
            Ok(format!("removed a primary road ({removed} pieces)"))
        }
        WorldRequest::Seed(p) => {
            let born =
                plant_city_seed(world, p).map_err(|e| format!("cannot place a seed: {e}"))?;
            Ok(format!(
                "new city seed at ({}, {}): {born} agents moved in",
                p.x, p.y
            ))
        }
    }
}

/// Lays (or queues for routing) the overseer's primary road.
fn lay_primary(world: &mut World, points: Vec<Vec2>, routed: bool) -> Result<String, String> {
    use crate::sim::primaries::{PrimaryJob, PrimaryNetwork, PrimaryRoad, PrimarySource};
    if world
        .get_resource::<crate::sim::grid::PatchGrid>()
        .is_none()
    {
        return Err("no city to draw on".into());
    }
    let params = world.resource::<crate::sim::params::SimParams>().clone();
    let layout = world.resource::<crate::sim::setup::CityLayout>().clone();
    let tick = world.resource::<crate::sim::SimClock>().tick;
    let undo = PrimaryUndo {
        tick,
        grid: world.resource::<crate::sim::grid::PatchGrid>().clone(),
        network: world.resource::<PrimaryNetwork>().clone(),
        stats: world.resource::<crate::sim::stats::CityStats>().clone(),
    };
    let news = world.resource_scope(|world, mut network: Mut<PrimaryNetwork>| {
        let route = network.new_route();
        if routed {
            if params.primary_builders == 0 {
                return Err("no primary builders to route it (primary_builders is 0)".to_string());
            }
            // Ahead of the builders' own plan (each leg to the front, as drawn).
            for job in PrimaryJob::legs(PrimarySource::Drawn, route, &points) {
                network.plan.queue.push_front(job);
            }
            return Ok(format!(
                "a builder will route the primary road through {} points",
                points.len()
            ));
        }
        world.resource_scope(|world, mut grid: Mut<crate::sim::grid::PatchGrid>| {
            PrimaryNetwork::check_literal(
                &grid,
                &points,
                params.max_demolish_density,
                params.max_primary_bridge,
            )
            .map_err(|e| format!("cannot lay the primary road: {e}"))?;
            let mut stats = world.resource_mut::<crate::sim::stats::CityStats>();
            let road = PrimaryRoad::new(points.clone(), route, PrimarySource::Drawn, false, tick);
            let length = road.length();
            network.lay(&mut grid, &layout, &mut stats, road, &params);
            Ok(format!("laid a primary road of {length:.0} m"))
        })
    })?;
    world.insert_resource(undo);
    crate::sim::streets::refresh(world);
    Ok(news)
}
