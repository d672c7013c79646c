//! The game: a window on the live city, with the overseer camera, time
//! controls and the on-screen status. Built only with the `gui` feature.

pub mod hud;
pub mod time;

use std::path::Path;

use bevy::prelude::*;
use bevy_egui::EguiPlugin;

use crate::cli::CliError;
use crate::io::level::{Level, LevelError};
use crate::render::CityViewPlugin;
use crate::render::camera::{self, OverseerCamera};
use crate::sim::SimPlugin;
use crate::sim::setup::found_city;

/// Everything the game adds on top of the simulation and the city view.
pub struct GamePlugin {
    /// Close by itself after this many seconds (smoke tests).
    pub quit_after_secs: Option<f64>,
}

impl Plugin for GamePlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins((time::plugin, hud::plugin, camera::plugin));
        app.add_systems(Startup, spawn_camera);
        if let Some(secs) = self.quit_after_secs {
            app.insert_resource(QuitAfter(secs));
            app.add_systems(Update, quit_when_due);
        }
    }
}

/// Seconds of real time after which the game exits.
#[derive(Resource)]
struct QuitAfter(f64);

fn quit_when_due(time: Res<Time<Real>>, quit: Res<QuitAfter>, mut exit: MessageWriter<AppExit>) {
    if time.elapsed_secs_f64() >= quit.0 {
        exit.write(AppExit::Success);
    }
}

fn spawn_camera(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        bevy::core_pipeline::tonemapping::Tonemapping::TonyMcMapface,
        OverseerCamera::default(),
        Transform::from_xyz(0.0, 100.0, 100.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}

/// Opens the game window on `level_path` and runs until the window closes.
pub fn run_game(level_path: &Path, quit_after_secs: Option<f64>) -> Result<(), CliError> {
    let level = Level::load(level_path)?;
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: format!("Sprawl: {}", level.name),
            resolution: (1280, 800).into(),
            ..default()
        }),
        ..default()
    }));
    app.add_plugins(EguiPlugin::default());
    app.add_plugins((SimPlugin, CityViewPlugin, GamePlugin { quit_after_secs }));
    found_city(app.world_mut(), &level).map_err(|message| LevelError::Invalid {
        path: level_path.to_path_buf(),
        message,
    })?;
    match app.run() {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => Err(CliError::Render(format!(
            "the game exited with code {code}"
        ))),
    }
}
