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
            let grid = world
                .get_resource::<crate::sim::grid::PatchGrid>()
                .ok_or("no city to export")?;
            let layout = world.resource::<crate::sim::setup::CityLayout>();
            let max_density = world
                .resource::<crate::sim::params::SimParams>()
                .max_density;
            let summary = crate::io::gltf::write_glb(
                &path,
                grid,
                layout.relief,
                layout.water_level,
                max_density,
            )
            .map_err(|e| e.to_string())?;
            Ok(format!(
                "exported {} ({} triangles)",
                path.display(),
                summary.triangles
            ))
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
