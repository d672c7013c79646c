//! Shared helpers: small test levels and growing them.

use bevy::prelude::App;
use sprawl::io::level::{GeneratedTerrain, Level, TerrainSource};
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::setup::{CityLayout, found_city};
use sprawl::sim::{headless_app, step};

/// A 128x128 level with hills and some water, seeded in the middle.
pub fn small_level() -> Level {
    Level {
        name: "test".into(),
        size: (128, 128),
        seed: 5,
        terrain: TerrainSource::Generated(GeneratedTerrain {
            seed: 3,
            octaves: 4,
            frequency: 2.0,
            water_level: 0.25,
            relief: 40.0,
            ..Default::default()
        }),
        city_seeds: vec![(64, 64)],
        ..Default::default()
    }
}

/// Founds `level` in a headless app with `threads` workers and runs `ticks` ticks.
pub fn grow_with_threads(level: &Level, ticks: u32, threads: usize) -> App {
    let mut app = headless_app(Some(threads));
    found_city(app.world_mut(), level).expect("test level founds a city");
    step(&mut app, ticks);
    app
}

/// Founds `level` and runs `ticks` ticks on two threads.
pub fn grow(level: &Level, ticks: u32) -> App {
    grow_with_threads(level, ticks, 2)
}

/// The grid of an app.
pub fn grid(app: &App) -> &PatchGrid {
    app.world().resource::<PatchGrid>()
}

/// The layout of an app.
pub fn layout(app: &App) -> &CityLayout {
    app.world().resource::<CityLayout>()
}

/// A grown city kept for every test that only reads it.
pub struct Grown {
    /// The grid.
    pub grid: PatchGrid,
    /// Running totals.
    pub stats: sprawl::sim::stats::CityStats,
    /// The street graph, up to date with the grid.
    pub streets: sprawl::sim::streets::StreetGraph,
}

/// [`small_level`] grown 1500 ticks, computed once per test binary.
pub fn small_city() -> &'static Grown {
    static CITY: std::sync::OnceLock<Grown> = std::sync::OnceLock::new();
    CITY.get_or_init(|| {
        let mut app = grow(&small_level(), 1500);
        sprawl::sim::streets::refresh(app.world_mut());
        let world = app.world();
        Grown {
            grid: world.resource::<PatchGrid>().clone(),
            stats: world.resource::<sprawl::sim::stats::CityStats>().clone(),
            streets: world
                .resource::<sprawl::sim::streets::StreetGraph>()
                .clone(),
        }
    })
}
