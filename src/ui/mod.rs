//! The overseer's interface (egui): panels for time, city, tools, overlays,
//! parameters, statistics and the inspector; painting on the 3D terrain;
//! undo and redo; the F1 help; saving, loading and autosave.

pub mod autosave;
pub mod help;
pub mod panels;
pub mod requests;
pub mod tools;

use std::path::PathBuf;

use bevy::math::IVec2;
use bevy::prelude::*;

use crate::sim::grid::LandUse;
use crate::sim::params::SimParams;
use crate::sim::setup::CityEpoch;
use crate::sim::zoning::PaintHistory;

/// Adds every overseer panel and tool.
pub struct OverseerUiPlugin;

/// The overseer's egui pass: every panel draws, then keyboard focus is
/// handed back to the game.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OverseerUiSystems {
    /// Panels, help and status draw.
    Draw,
    /// Focus that egui moved to a button or slider (Tab, a click) is
    /// released, so game keys keep working; a focused text field keeps it.
    ReleaseFocus,
}

impl Plugin for OverseerUiPlugin {
    fn build(&self, app: &mut App) {
        app.configure_sets(
            bevy_egui::EguiPrimaryContextPass,
            (OverseerUiSystems::Draw, OverseerUiSystems::ReleaseFocus).chain(),
        );
        app.add_systems(
            bevy_egui::EguiPrimaryContextPass,
            release_focus.in_set(OverseerUiSystems::ReleaseFocus),
        );
        app.init_resource::<UiState>();
        app.init_resource::<PaintHistory>();
        app.init_resource::<LevelBaseline>();
        app.add_systems(Update, remember_baseline);
        app.add_plugins((
            panels::plugin,
            tools::plugin,
            help::plugin,
            autosave::plugin,
            requests::plugin,
        ));
    }
}

/// The tool the left mouse button uses on the terrain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToolKind {
    /// Click a patch to inspect it (the camera orbits with the left button too).
    #[default]
    Inspect,
    /// Paint residential zoning.
    ResidentialZone,
    /// Paint commercial zoning.
    CommercialZone,
    /// Paint industrial zoning.
    IndustrialZone,
    /// Keep land for parks.
    ParkZone,
    /// Keep land for civic buildings.
    CivicZone,
    /// Keep land for cemeteries.
    CemeteryZone,
    /// Paint no-build areas.
    NoBuild,
    /// Paint a gridded road region.
    GridRoads,
    /// Paint an organic road region.
    OrganicRoads,
    /// Paint honey for one developer kind.
    Honey,
    /// Erase zones, honey and road styles.
    Eraser,
    /// Click to place an extra city seed.
    Seed,
    /// Click points on the terrain for a primary road; Enter lays it.
    DrawPrimary,
    /// Click a primary road to remove it.
    RemovePrimary,
}

impl ToolKind {
    /// Every tool, in menu order.
    pub const ALL: [ToolKind; 15] = [
        ToolKind::Inspect,
        ToolKind::ResidentialZone,
        ToolKind::CommercialZone,
        ToolKind::IndustrialZone,
        ToolKind::ParkZone,
        ToolKind::CivicZone,
        ToolKind::CemeteryZone,
        ToolKind::NoBuild,
        ToolKind::GridRoads,
        ToolKind::OrganicRoads,
        ToolKind::Honey,
        ToolKind::Eraser,
        ToolKind::Seed,
        ToolKind::DrawPrimary,
        ToolKind::RemovePrimary,
    ];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            ToolKind::Inspect => "Inspect",
            ToolKind::ResidentialZone => "Residential zone",
            ToolKind::CommercialZone => "Commercial zone",
            ToolKind::IndustrialZone => "Industrial zone",
            ToolKind::ParkZone => "Park zone",
            ToolKind::CivicZone => "Civic zone",
            ToolKind::CemeteryZone => "Cemetery zone",
            ToolKind::NoBuild => "No-build area",
            ToolKind::GridRoads => "Grid road region",
            ToolKind::OrganicRoads => "Organic road region",
            ToolKind::Honey => "Honey (attractor)",
            ToolKind::Eraser => "Eraser",
            ToolKind::Seed => "Place city seed",
            ToolKind::DrawPrimary => "Draw a primary road",
            ToolKind::RemovePrimary => "Remove a primary road",
        }
    }

    /// Whether the tool paints with a brush.
    pub fn is_brush(self) -> bool {
        !matches!(
            self,
            ToolKind::Inspect | ToolKind::Seed | ToolKind::DrawPrimary | ToolKind::RemovePrimary
        )
    }
}

/// Everything the panels edit that is not part of the world.
#[derive(Resource, Clone, Debug)]
pub struct UiState {
    /// Active tool.
    pub tool: ToolKind,
    /// Brush radius, patches.
    pub brush_radius: f32,
    /// Grid spacing for the grid road tool.
    pub grid_spacing: u32,
    /// Grid deviation for the grid road tool.
    pub grid_deviation: f32,
    /// Deviation for the organic road tool (relative to its spacing).
    pub organic_spacing: u32,
    /// Which developers honey attracts.
    pub honey_kind: LandUse,
    /// Honey strength, 1 to 255.
    pub honey_strength: u8,
    /// Patch under the cursor.
    pub hovered: Option<IVec2>,
    /// Patch the inspector shows.
    pub inspected: Option<IVec2>,
    /// Save / load path.
    pub save_path: String,
    /// Last message for the player and whether it is an error.
    pub message: Option<(String, bool)>,
    /// Level files found in `levels/`.
    pub levels: Vec<PathBuf>,
    /// Index of the picked level.
    pub picked_level: usize,
    /// New city: terrain seed.
    pub new_terrain_seed: u32,
    /// New city: grid side.
    pub new_size: u32,
    /// New city: water level (0..1).
    pub new_water_level: f32,
    /// Autosave interval in minutes (0 = off).
    pub autosave_minutes: f32,
    /// Autosaves kept.
    pub autosave_keep: u32,
    /// Whether the F1 help is open.
    pub show_help: bool,
    /// The street-network figures last measured from the Streets section.
    pub street_metrics: MeasuredStreets,
    /// Where the City panel's GeoJSON export goes.
    pub export_path: String,
    /// Longitude and latitude of the map's south-west corner in the export.
    pub export_origin: (f64, f64),
    /// The points (patches) of the primary road being drawn.
    pub primary_draft: Vec<IVec2>,
    /// Whether the drawn primary is routed along the terrain (else laid as drawn).
    pub primary_routed: bool,
    /// What the panel's buttons ask of the drawn primary this frame.
    pub primary_action: Option<DraftAction>,
}

/// What to do with the primary road being drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DraftAction {
    /// Lay it (Enter).
    Lay,
    /// Drop its last point (Backspace).
    Back,
    /// Drop it.
    Cancel,
}

/// The street figures last measured from the panel, and the tick they were measured at.
pub type MeasuredStreets = Option<crate::sim::city_metrics::CityMetrics>;

impl Default for UiState {
    fn default() -> Self {
        Self {
            tool: ToolKind::Inspect,
            brush_radius: 6.0,
            grid_spacing: 8,
            grid_deviation: 0.0,
            organic_spacing: 8,
            honey_kind: LandUse::Commercial,
            honey_strength: 200,
            hovered: None,
            inspected: None,
            save_path: "saves/world.ron".into(),
            message: None,
            levels: list_levels(),
            picked_level: 0,
            new_terrain_seed: 1,
            new_size: 256,
            new_water_level: 0.28,
            autosave_minutes: 5.0,
            autosave_keep: 3,
            show_help: false,
            street_metrics: None,
            export_path: "exports/city.geojson".into(),
            export_origin: crate::io::geojson::DEFAULT_ORIGIN,
            primary_draft: Vec::new(),
            primary_routed: false,
            primary_action: None,
        }
    }
}

impl UiState {
    /// Shows `text` to the player as news.
    pub fn say(&mut self, text: impl Into<String>) {
        self.message = Some((text.into(), false));
    }

    /// Shows `text` to the player as an error.
    pub fn warn(&mut self, text: impl Into<String>) {
        self.message = Some((text.into(), true));
    }
}

/// The `.ron` files in `levels/`, sorted.
pub fn list_levels() -> Vec<PathBuf> {
    let mut levels: Vec<PathBuf> = std::fs::read_dir("levels")
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "ron"))
                .collect()
        })
        .unwrap_or_default();
    levels.sort();
    levels
}

/// The parameters the current city was founded (or loaded) with: what "reset" restores.
#[derive(Resource, Clone, Debug, Default)]
pub struct LevelBaseline {
    /// Baseline parameters.
    pub params: SimParams,
    epoch: u64,
}

fn remember_baseline(
    epoch: Option<Res<CityEpoch>>,
    params: Option<Res<SimParams>>,
    mut baseline: ResMut<LevelBaseline>,
    mut history: ResMut<PaintHistory>,
) {
    let (Some(epoch), Some(params)) = (epoch, params) else {
        return;
    };
    if baseline.epoch != epoch.0 {
        baseline.epoch = epoch.0;
        baseline.params = params.clone();
        history.clear();
    }
}

/// Gives keyboard focus back to the game unless the player is typing: egui
/// moves focus to widgets on Tab and on clicks, and while a widget holds it
/// egui would swallow every game key (Tab, Space, the speed keys).
fn release_focus(mut contexts: bevy_egui::EguiContexts) -> Result {
    let ctx = contexts.ctx_mut()?;
    if !ctx.text_edit_focused() {
        ctx.memory_mut(|m| {
            if let Some(id) = m.focused() {
                m.surrender_focus(id);
            }
        });
    }
    Ok(())
}
