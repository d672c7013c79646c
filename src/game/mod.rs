//! The game: a window on the live city, with the overseer camera, time
//! controls and the on-screen status. Built only with the `gui` feature.

pub mod hud;
pub mod time;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy_egui::EguiPlugin;

use crate::io::atomic::write_atomic;
use crate::io::level::Level;
use crate::io::map::encode_png;
use crate::render::camera::{self, OverseerCamera};
use crate::render::{CityViewPlugin, RenderError};
use crate::sim::{SimClock, SimPlugin};

/// Everything the game adds on top of the simulation and the city view.
pub struct GamePlugin {
    /// Close by itself after this many seconds (smoke tests).
    pub quit_after_secs: Option<f64>,
    /// Save a window screenshot here just before closing by itself.
    pub screenshot_on_quit: Option<PathBuf>,
}

impl Plugin for GamePlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins((time::plugin, hud::plugin, camera::plugin));
        app.add_systems(Startup, spawn_camera);
        app.add_systems(Update, screenshot_on_key);
        if let Some(secs) = self.quit_after_secs {
            app.insert_resource(QuitAfter {
                secs,
                screenshot: self.screenshot_on_quit.clone(),
                requested: false,
                saved: Arc::default(),
            });
            app.add_systems(Update, quit_when_due);
        }
    }
}

/// When the game exits by itself, and what it saves first.
#[derive(Resource)]
struct QuitAfter {
    secs: f64,
    screenshot: Option<PathBuf>,
    requested: bool,
    saved: Arc<AtomicBool>,
}

/// Longest wait (seconds past the quit time) for the farewell screenshot:
/// software rendering can take a while to return a frame.
const SCREENSHOT_GRACE_SECS: f64 = 60.0;

fn quit_when_due(
    mut commands: Commands,
    time: Res<Time<Real>>,
    mut quit: ResMut<QuitAfter>,
    mut exit: MessageWriter<AppExit>,
) {
    let now = time.elapsed_secs_f64();
    if now < quit.secs {
        return;
    }
    let Some(path) = quit.screenshot.clone() else {
        exit.write(AppExit::Success);
        return;
    };
    if !quit.requested {
        quit.requested = true;
        save_window_screenshot(&mut commands, path, Some(quit.saved.clone()));
    }
    if quit.saved.load(Ordering::Acquire) {
        exit.write(AppExit::Success);
    } else if now >= quit.secs + SCREENSHOT_GRACE_SECS {
        error!("the window screenshot never arrived");
        exit.write(AppExit::error());
    }
}

/// F12 saves a screenshot of the window to `screenshots/sprawl-tick-N.png`.
fn screenshot_on_key(
    mut commands: Commands,
    keys: Res<ButtonInput<KeyCode>>,
    clock: Option<Res<SimClock>>,
) {
    if keys.just_pressed(KeyCode::F12) {
        let tick = clock.map_or(0, |c| c.tick);
        if let Err(e) = std::fs::create_dir_all("screenshots") {
            error!("cannot create screenshots/: {e}");
            return;
        }
        save_window_screenshot(
            &mut commands,
            PathBuf::from(format!("screenshots/sprawl-tick-{tick}.png")),
            None,
        );
    }
}

fn save_window_screenshot(commands: &mut Commands, path: PathBuf, done: Option<Arc<AtomicBool>>) {
    commands
        .spawn(Screenshot::primary_window())
        .observe(
            move |shot: On<ScreenshotCaptured>| match shot.image.clone().try_into_dynamic() {
                Ok(image) => match write_atomic(&path, &encode_png(&image.to_rgb8())) {
                    Ok(()) => {
                        info!("screenshot saved to {}", path.display());
                        if let Some(done) = &done {
                            done.store(true, Ordering::Release);
                        }
                    }
                    Err(e) => error!("{e}"),
                },
                Err(e) => error!("cannot convert the screenshot: {e}"),
            },
        );
}

fn spawn_camera(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        bevy::core_pipeline::tonemapping::Tonemapping::TonyMcMapface,
        OverseerCamera::default(),
        Transform::from_xyz(0.0, 100.0, 100.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}

/// Where the game app shows itself.
#[derive(Clone, Debug)]
pub enum GameWindow {
    /// A real window (winit), closing by itself after `quit_after_secs` if given.
    Real {
        /// Close by itself after this many seconds (smoke tests).
        quit_after_secs: Option<f64>,
        /// Save a window screenshot here just before closing by itself.
        screenshot_on_quit: Option<PathBuf>,
    },
    /// No operating-system window and no GPU: a window entity of the game's
    /// size that input is sent to, and the caller steps frames with
    /// `App::update`. Every game system runs; nothing is drawn. The
    /// integration tests drive the game this way.
    Headless,
}

/// The game app on `level`: window, simulation, city view, overseer UI and
/// game controls, with the city founded. `level_path` names it in errors.
pub fn game_app(level: &Level, level_path: &Path, window: GameWindow) -> Result<App, RenderError> {
    let mut app = App::new();
    let primary = Window {
        title: format!("Sprawl: {}", level.name),
        resolution: crate::scene::camera::WINDOW.into(),
        ..default()
    };
    let (quit_after_secs, screenshot_on_quit) = match window {
        GameWindow::Real {
            quit_after_secs,
            screenshot_on_quit,
        } => {
            app.add_plugins(DefaultPlugins.set(WindowPlugin {
                primary_window: Some(primary),
                ..default()
            }));
            (quit_after_secs, screenshot_on_quit)
        }
        GameWindow::Headless => {
            app.add_plugins(
                DefaultPlugins
                    .set(WindowPlugin {
                        primary_window: Some(primary),
                        exit_condition: bevy::window::ExitCondition::DontExit,
                        close_when_requested: false,
                        ..default()
                    })
                    .set(bevy::render::RenderPlugin {
                        render_creation: bevy::render::settings::WgpuSettings {
                            backends: None,
                            ..default()
                        }
                        .into(),
                        ..default()
                    })
                    .disable::<bevy::winit::WinitPlugin>()
                    .disable::<bevy::log::LogPlugin>(),
            );
            (None, None)
        }
    };
    app.add_plugins(EguiPlugin::default());
    app.add_plugins((
        SimPlugin,
        CityViewPlugin,
        crate::ui::OverseerUiPlugin,
        GamePlugin {
            quit_after_secs,
            screenshot_on_quit,
        },
    ));
    crate::io::level::found_level_city(app.world_mut(), level, level_path)?;
    app.insert_resource(crate::io::save::LevelSource(Some(level_path.to_path_buf())));
    Ok(app)
}

/// Opens the game window on `level_path` and runs until the window closes.
pub fn run_game(
    level_path: &Path,
    quit_after_secs: Option<f64>,
    screenshot_on_quit: Option<PathBuf>,
) -> Result<(), RenderError> {
    let level = Level::load(level_path)?;
    for note in &level.notes {
        eprintln!("note: {}: {note}", level_path.display());
    }
    let mut app = game_app(
        &level,
        level_path,
        GameWindow::Real {
            quit_after_secs,
            screenshot_on_quit,
        },
    )?;
    match app.run() {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => Err(RenderError::Failed(format!(
            "the game exited with code {code}"
        ))),
    }
}
