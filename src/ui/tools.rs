//! Tools on the 3D terrain: the cursor's ray is followed down to the ground
//! to find the patch under it; the left button then inspects, paints with
//! the brush (one undoable edit per stroke) or places a city seed.

use bevy::math::IVec2;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_egui::input::EguiWantsInput;

use crate::render::camera::{CameraInputLock, OverseerCamera, ground_under};
use crate::render::city::CityScene;
use crate::scene::geometry::{corner_height, world_height};
use crate::sim::grid::{LandUse, PatchGrid, Zone};
use crate::sim::params::RoadStyle;
use crate::sim::setup::CityLayout;
use crate::sim::zoning::{PaintHistory, PaintTool, Stroke};
use crate::ui::requests::{WorldRequest, WorldRequests};
use crate::ui::{ToolKind, UiState};

/// The brush stroke being painted, if the button is down.
#[derive(Resource, Default)]
struct ActiveStroke(Option<Stroke>);

pub(super) fn plugin(app: &mut App) {
    app.init_resource::<ActiveStroke>();
    app.add_systems(
        Update,
        (pick_patch, use_tool, undo_keys, draw_brush).chain(),
    );
}

/// The patch where a ray meets the ground (or the water surface), if it does.
pub fn ray_to_patch(grid: &PatchGrid, layout: &CityLayout, ray: Ray3d) -> Option<IVec2> {
    let ground = |p: Vec3| ground_under(grid, layout, p.x, p.z);
    let side = grid.width().max(grid.height()) as f32;
    let dir = *ray.direction;
    let mut t = 0.0;
    let step = 0.5;
    let mut prev = ray.origin;
    while t < 6.0 * side {
        let p = ray.origin + dir * t;
        if p.y <= ground(p) {
            // Halve the last step a few times for a precise hit.
            let (mut lo, mut hi) = (prev, p);
            for _ in 0..8 {
                let mid = (lo + hi) / 2.0;
                if mid.y <= ground(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let patch = IVec2::new(hi.x.floor() as i32, hi.z.floor() as i32);
            return grid.contains(patch).then_some(patch);
        }
        prev = p;
        t += step;
    }
    None
}

fn pick_patch(
    windows: Query<&Window, With<PrimaryWindow>>,
    cameras: Query<(&Camera, &GlobalTransform), With<OverseerCamera>>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    egui: Option<Res<EguiWantsInput>>,
    mut ui: ResMut<UiState>,
) {
    let (Some(grid), Some(layout)) = (grid, layout) else {
        ui.hovered = None;
        return;
    };
    let over_ui = egui.is_some_and(|e| e.wants_any_pointer_input());
    let cursor = windows.iter().next().and_then(|w| w.cursor_position());
    let hovered = match (cursor, cameras.iter().next()) {
        (Some(cursor), Some((camera, transform))) if !over_ui => camera
            .viewport_to_world(transform, cursor)
            .ok()
            .and_then(|ray| ray_to_patch(&grid, &layout, ray)),
        _ => None,
    };
    if ui.hovered != hovered {
        ui.hovered = hovered;
    }
}

fn paint_tool(ui: &UiState) -> Option<PaintTool> {
    Some(match ui.tool {
        ToolKind::ResidentialZone => PaintTool::Zone(Zone::Residential),
        ToolKind::CommercialZone => PaintTool::Zone(Zone::Commercial),
        ToolKind::IndustrialZone => PaintTool::Zone(Zone::Industrial),
        ToolKind::ParkZone => PaintTool::Zone(Zone::Park),
        ToolKind::CivicZone => PaintTool::Zone(Zone::Civic),
        ToolKind::CemeteryZone => PaintTool::Zone(Zone::Cemetery),
        ToolKind::NoBuild => PaintTool::Zone(Zone::NoBuild),
        ToolKind::GridRoads => PaintTool::RoadStyle(RoadStyle {
            grid_spacing: ui.grid_spacing.max(1),
            grid_deviation: ui.grid_deviation,
        }),
        ToolKind::OrganicRoads => PaintTool::RoadStyle(RoadStyle {
            grid_spacing: ui.organic_spacing.max(1),
            grid_deviation: ui.organic_spacing as f32,
        }),
        ToolKind::Honey => PaintTool::Honey {
            kind: ui.honey_kind,
            strength: ui.honey_strength.max(1),
        },
        ToolKind::Eraser => PaintTool::Eraser,
        ToolKind::Inspect | ToolKind::Seed | ToolKind::DrawPrimary | ToolKind::RemovePrimary => {
            return None;
        }
    })
}

fn use_tool(
    mut commands: Commands,
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    egui: Option<Res<EguiWantsInput>>,
    mut ui: ResMut<UiState>,
    mut lock: ResMut<CameraInputLock>,
    mut stroke: ResMut<ActiveStroke>,
    mut history: ResMut<PaintHistory>,
    mut requests: ResMut<WorldRequests>,
    mut scene: ResMut<CityScene>,
    grid: Option<ResMut<PatchGrid>>,
    layout: Option<ResMut<CityLayout>>,
) {
    if keys.just_pressed(KeyCode::Escape) {
        ui.tool = ToolKind::Inspect;
        ui.primary_draft.clear();
    }
    let typing = egui.as_ref().is_some_and(|e| e.wants_any_keyboard_input());
    if ui.tool == ToolKind::DrawPrimary && !typing {
        if keys.just_pressed(KeyCode::Enter) {
            ui.primary_action = Some(crate::ui::DraftAction::Lay);
        }
        if keys.just_pressed(KeyCode::Backspace) {
            ui.primary_action = Some(crate::ui::DraftAction::Back);
        }
    }
    match ui.primary_action.take() {
        Some(crate::ui::DraftAction::Lay) if ui.primary_draft.len() >= 2 => {
            let points = ui
                .primary_draft
                .iter()
                .map(|p| crate::sim::primaries::centre_of(*p))
                .collect();
            requests
                .0
                .push(WorldRequest::LayPrimary(points, ui.primary_routed));
            ui.primary_draft.clear();
        }
        Some(crate::ui::DraftAction::Lay) => ui.warn("a primary road needs two points at least"),
        Some(crate::ui::DraftAction::Back) => {
            ui.primary_draft.pop();
        }
        Some(crate::ui::DraftAction::Cancel) => ui.primary_draft.clear(),
        None => {}
    }
    lock.left_button = ui.tool != ToolKind::Inspect;
    let over_ui = egui.is_some_and(|e| e.wants_any_pointer_input());
    let (Some(mut grid), Some(mut layout)) = (grid, layout) else {
        return;
    };
    if buttons.just_released(MouseButton::Left)
        && let Some(done) = stroke.0.take()
    {
        history.push(done.finish());
        // A stroke since the last primary road: Ctrl+Z undoes the stroke.
        commands.remove_resource::<crate::ui::requests::PrimaryUndo>();
    }
    let Some(patch) = ui.hovered else {
        return;
    };
    if over_ui {
        return;
    }
    match ui.tool {
        ToolKind::Inspect => {
            if buttons.just_pressed(MouseButton::Left) {
                ui.inspected = Some(patch);
            }
        }
        ToolKind::Seed => {
            if buttons.just_pressed(MouseButton::Left) {
                requests.0.push(WorldRequest::Seed(patch));
            }
        }
        ToolKind::DrawPrimary => {
            if buttons.just_pressed(MouseButton::Left) && ui.primary_draft.last() != Some(&patch) {
                ui.primary_draft.push(patch);
            }
        }
        ToolKind::RemovePrimary => {
            if buttons.just_pressed(MouseButton::Left) {
                requests.0.push(WorldRequest::RemovePrimary(patch));
            }
        }
        _ => {
            if buttons.pressed(MouseButton::Left)
                && let Some(tool) = paint_tool(&ui)
            {
                let active = stroke.0.get_or_insert_with(Stroke::default);
                active.dab(&mut grid, &mut layout, tool, patch, ui.brush_radius);
                scene.refresh_overlay();
            }
        }
    }
}

fn undo_keys(
    keys: Res<ButtonInput<KeyCode>>,
    egui: Option<Res<EguiWantsInput>>,
    primary: Option<Res<crate::ui::requests::PrimaryUndo>>,
    clock: Option<Res<crate::sim::SimClock>>,
    mut requests: ResMut<WorldRequests>,
    mut history: ResMut<PaintHistory>,
    mut scene: ResMut<CityScene>,
    mut ui: ResMut<UiState>,
    grid: Option<ResMut<PatchGrid>>,
) {
    let Some(mut grid) = grid else {
        return;
    };
    if egui.is_some_and(|e| e.wants_any_keyboard_input()) {
        return;
    }
    let ctrl = keys.any_pressed([KeyCode::ControlLeft, KeyCode::ControlRight]);
    let shift = keys.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]);
    if !ctrl {
        return;
    }
    let redo = (shift && keys.just_pressed(KeyCode::KeyZ)) || keys.just_pressed(KeyCode::KeyY);
    let undo = !shift && keys.just_pressed(KeyCode::KeyZ);
    let tick = clock.map_or(0, |c| c.tick);
    if undo && primary.is_some_and(|p| p.fresh(tick)) {
        // The last edit was a primary road, and nothing has run since.
        requests.0.push(WorldRequest::UndoPrimary);
        return;
    }
    if undo {
        if history.undo(&mut grid) {
            ui.say("undid the last painting");
        } else {
            ui.warn("nothing to undo");
        }
        scene.refresh_overlay();
    } else if redo {
        if history.redo(&mut grid) {
            ui.say("redid the painting");
        } else {
            ui.warn("nothing to redo");
        }
        scene.refresh_overlay();
    }
}

/// The routed preview of the primary being drawn, kept while its points
/// stay the same.
#[derive(Default)]
struct RoutedPreview {
    draft: Vec<IVec2>,
    legs: Vec<Vec<IVec2>>,
}

/// Outlines the brush (or the picked patch) on the ground, and the primary
/// road being drawn: its straight legs, or with "route it along the
/// terrain" the way a builder would route it now.
fn draw_brush(
    mut gizmos: Gizmos,
    ui: Res<UiState>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    params: Option<Res<crate::sim::params::SimParams>>,
    network: Option<Res<crate::sim::primaries::PrimaryNetwork>>,
    mut preview: Local<RoutedPreview>,
) {
    let (Some(grid), Some(layout)) = (grid, layout) else {
        return;
    };
    let water = world_height(layout.water_level);
    if ui.tool == ToolKind::DrawPrimary {
        // The road as it will be laid: straight legs through the points
        // (a routed road follows the terrain between them).
        let at = |q: IVec2| {
            let y = corner_height(&grid, q.x, q.y).max(water) + 0.6;
            Vec3::new(q.x as f32 + 0.5, y, q.y as f32 + 0.5)
        };
        let colour = if ui.primary_routed {
            Color::srgb(0.3, 1.0, 0.4)
        } else {
            Color::srgb(1.0, 0.55, 0.1)
        };
        if ui.primary_routed
            && let (Some(params), Some(network)) = (params, network)
            && ui.primary_draft.len() >= 2
        {
            if preview.draft != ui.primary_draft {
                let terrain =
                    crate::sim::primaries::route::RouteTerrain::new(&grid, &layout, &params);
                preview.legs = ui
                    .primary_draft
                    .windows(2)
                    .map(|w| {
                        crate::sim::primaries::plan::preview_route(
                            &grid, &layout, &params, &network, &terrain, w[0], w[1],
                        )
                    })
                    .collect();
                preview.draft = ui.primary_draft.clone();
            }
            for leg in &preview.legs {
                for w in leg.windows(2) {
                    gizmos.line(at(w[0]), at(w[1]), colour);
                }
            }
        }
        let mut points: Vec<IVec2> = if ui.primary_routed && ui.primary_draft.len() >= 2 {
            // The routed legs are drawn above; the straight line to the cursor.
            ui.primary_draft[ui.primary_draft.len() - 1..].to_vec()
        } else {
            ui.primary_draft.clone()
        };
        points.extend(ui.hovered);
        for w in points.windows(2) {
            let steps = (w[1] - w[0]).abs().max_element().max(1);
            for k in 0..steps {
                let a = w[0].as_vec2().lerp(w[1].as_vec2(), k as f32 / steps as f32);
                let b = w[0]
                    .as_vec2()
                    .lerp(w[1].as_vec2(), (k + 1) as f32 / steps as f32);
                gizmos.line(at(a.round().as_ivec2()), at(b.round().as_ivec2()), colour);
            }
        }
    }
    let Some(p) = ui.hovered else {
        return;
    };
    let centre = Vec3::new(p.x as f32 + 0.5, 0.0, p.y as f32 + 0.5);
    let colour = match ui.tool {
        ToolKind::ResidentialZone => Color::srgb(0.9, 0.3, 0.3),
        ToolKind::CommercialZone => Color::srgb(0.3, 0.5, 1.0),
        ToolKind::NoBuild => Color::srgb(0.1, 0.1, 0.1),
        ToolKind::IndustrialZone
        | ToolKind::ParkZone
        | ToolKind::CivicZone
        | ToolKind::CemeteryZone => {
            let kind = match ui.tool {
                ToolKind::IndustrialZone => LandUse::Industrial,
                ToolKind::ParkZone => LandUse::Park,
                ToolKind::CivicZone => LandUse::Civic,
                _ => LandUse::Cemetery,
            };
            let [r, g, b] = crate::scene::palette::use_colour(kind);
            Color::srgb_u8(r, g, b)
        }
        ToolKind::Honey if ui.honey_kind == LandUse::Residential => Color::srgb(1.0, 0.65, 0.15),
        ToolKind::Honey => Color::srgb(0.2, 0.9, 0.9),
        ToolKind::Eraser => Color::WHITE,
        _ => Color::srgb(1.0, 1.0, 0.2),
    };
    let radius = if ui.tool.is_brush() {
        ui.brush_radius.max(0.5)
    } else {
        0.7
    };
    let segments = 48;
    let point = |k: usize| {
        let a = k as f32 / segments as f32 * std::f32::consts::TAU;
        let x = centre.x + radius * a.cos();
        let z = centre.z + radius * a.sin();
        let y = corner_height(&grid, x.round() as i32, z.round() as i32).max(water) + 0.3;
        Vec3::new(x, y, z)
    };
    for k in 0..segments {
        gizmos.line(point(k), point(k + 1), colour);
    }
}
