//! The on-screen status: tick, speed, measured rate, frame rate, city
//! totals, camera mode and the keys, drawn with egui.

use bevy::diagnostic::{DiagnosticsStore, FrameTimeDiagnosticsPlugin};
use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use crate::game::time::{MeasuredRate, SimSpeed};
use crate::render::camera::{CameraMode, OverseerCamera};
use crate::render::city::CityScene;
use crate::sim::SimClock;
use crate::sim::stats::CityStats;

pub(super) fn plugin(app: &mut App) {
    app.add_plugins(FrameTimeDiagnosticsPlugin::default());
    app.add_systems(
        EguiPrimaryContextPass,
        draw_status.in_set(crate::ui::OverseerUiSystems::Draw),
    );
}

fn draw_status(
    mut contexts: EguiContexts,
    clock: Option<Res<SimClock>>,
    stats: Option<Res<CityStats>>,
    params: Option<Res<crate::sim::params::SimParams>>,
    speed: Res<SimSpeed>,
    rate: Res<MeasuredRate>,
    scene: Res<CityScene>,
    diagnostics: Res<DiagnosticsStore>,
    cameras: Query<&OverseerCamera>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let fps = diagnostics
        .get(&FrameTimeDiagnosticsPlugin::FPS)
        .and_then(|d| d.smoothed())
        .unwrap_or(0.0);
    let mode = match cameras.iter().next().map(|c| c.mode) {
        Some(CameraMode::Fly) => "fly",
        _ => "orbit",
    };
    egui::Window::new("Sprawl")
        .anchor(egui::Align2::LEFT_TOP, [8.0, 8.0])
        .resizable(false)
        .collapsible(true)
        .show(ctx, |ui| {
            let tick = clock.map_or(0, |c| c.tick);
            let state = if speed.paused { "paused" } else { "running" };
            ui.heading(format!("Tick {tick}"));
            ui.label(format!(
                "{state} at {} ({:.0} ticks/s measured)",
                speed.label(),
                rate.ticks_per_second
            ));
            ui.label(format!(
                "{fps:.0} fps, {} k triangles",
                scene.triangles / 1000
            ));
            if let Some(stats) = stats {
                ui.separator();
                let rates = params.as_deref().cloned().unwrap_or_default();
                let (residents, jobs) =
                    crate::sim::stats::residents_and_jobs(&stats.population, &rates);
                ui.label(format!("{residents} residents, {jobs} jobs"));
                ui.label(format!(
                    "Buildings {} residential, {} commercial",
                    stats.buildings[1], stats.buildings[2]
                ));
                ui.label(format!("Road patches {}", stats.road_patches));
            }
            ui.separator();
            ui.small(format!("Camera: {mode} (Tab switches, T top-down)"));
            ui.small("Space pause, N step, 1-6 speed, +/- faster/slower");
            ui.small(
                "Orbit: drag, wheel zoom, WASD pan. Fly: WASD, Q/E, right-drag look, Shift fast",
            );
        });
    Ok(())
}
