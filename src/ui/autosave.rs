//! Autosave: every few minutes (set in the City panel) the world is saved
//! to `saves/autosave-1.ron`, older autosaves shifting to -2, -3, ... so the
//! last few are kept.

use std::path::PathBuf;

use bevy::prelude::*;

use crate::sim::grid::PatchGrid;
use crate::ui::UiState;

/// Folder the autosaves go to.
pub const AUTOSAVE_DIR: &str = "saves";

#[derive(Resource, Default)]
struct AutosaveClock {
    last: f64,
}

pub(super) fn plugin(app: &mut App) {
    app.init_resource::<AutosaveClock>();
    app.add_systems(Update, autosave);
}

fn autosave(world: &mut World) {
    let now = world.resource::<Time<Real>>().elapsed_secs_f64();
    let (minutes, keep) = {
        let ui = world.resource::<UiState>();
        (ui.autosave_minutes as f64, ui.autosave_keep.max(1))
    };
    if minutes <= 0.0 || world.get_resource::<PatchGrid>().is_none() {
        world.resource_mut::<AutosaveClock>().last = now;
        return;
    }
    if now - world.resource::<AutosaveClock>().last < minutes * 60.0 {
        return;
    }
    world.resource_mut::<AutosaveClock>().last = now;
    let outcome = rotate_and_save(world, keep);
    let mut ui = world.resource_mut::<UiState>();
    match outcome {
        Ok(path) => ui.say(format!("autosaved {}", path.display())),
        Err(e) => ui.warn(format!("autosave failed: {e}")),
    }
}

fn rotate_and_save(world: &World, keep: u32) -> Result<PathBuf, String> {
    crate::io::save::autosave(world, std::path::Path::new(AUTOSAVE_DIR), keep)
        .map_err(|e| e.to_string())
}
