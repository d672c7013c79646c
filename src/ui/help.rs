//! The F1 help: every shortcut in one window.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use crate::ui::UiState;

/// Every shortcut: (keys, what they do).
pub const SHORTCUTS: [(&str, &str); 19] = [
    ("F1", "show or hide this help"),
    ("Space", "pause / resume"),
    ("N or .", "step one tick (pauses)"),
    ("1 - 6", "speed: 5, 20, 60, 200, 600 ticks/s, max"),
    ("+ / -", "faster / slower"),
    ("Tab", "camera: orbit <-> fly"),
    ("T", "top-down view"),
    (
        "Orbit: left or right drag",
        "orbit (right drag while a brush is active)",
    ),
    ("Orbit: wheel", "zoom"),
    ("Orbit: W A S D", "pan"),
    ("Fly: W A S D, Q / E", "move, down / up"),
    ("Fly: right drag", "look around"),
    ("Fly: wheel", "flying speed"),
    ("Shift", "move faster"),
    (
        "Left click / drag",
        "use the active tool (inspect, paint, place seed)",
    ),
    ("Ctrl+Z", "undo painting"),
    ("Ctrl+Shift+Z or Ctrl+Y", "redo painting"),
    ("F12", "save a screenshot to screenshots/"),
    ("Esc", "back to the Inspect tool"),
];

pub(super) fn plugin(app: &mut App) {
    app.add_systems(Update, toggle_help);
    app.add_systems(
        EguiPrimaryContextPass,
        draw_help.in_set(crate::ui::OverseerUiSystems::Draw),
    );
}

fn toggle_help(keys: Res<ButtonInput<KeyCode>>, mut ui: ResMut<UiState>) {
    if keys.just_pressed(KeyCode::F1) {
        ui.show_help = !ui.show_help;
    }
}

fn draw_help(mut contexts: EguiContexts, mut ui: ResMut<UiState>) -> Result {
    if !ui.show_help {
        return Ok(());
    }
    let ctx = contexts.ctx_mut()?;
    let mut open = true;
    egui::Window::new("Help (F1)")
        .open(&mut open)
        .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
        .collapsible(false)
        .show(ctx, |ui| {
            egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                for (keys, what) in SHORTCUTS {
                    ui.strong(keys);
                    ui.label(what);
                    ui.end_row();
                }
            });
        });
    if !open {
        ui.show_help = false;
    }
    Ok(())
}
