//! The street graph drawn over the city (an overlay the player switches on
//! under Overlays): every edge along its polyline just above the ground,
//! primaries red, streets dark blue; junctions white, dead ends red, other
//! nodes orange. Drawn with gizmos each frame from the simulation's
//! [`StreetGraph`], so it shows exactly what the metrics measure.

use bevy::prelude::*;

use crate::render::city::ViewSettings;
use crate::scene::geometry::{METRES_PER_PATCH, corner_height};
use crate::sim::grid::{PatchGrid, RoadClass};
use crate::sim::setup::CityLayout;
use crate::sim::streets::StreetGraph;

pub(super) fn plugin(app: &mut App) {
    app.add_systems(Update, draw_street_graph);
}

/// How far above the ground the graph floats, world units.
const LIFT: f32 = 0.35;

/// World position of a street-graph point (metres), just above the ground.
pub fn graph_point(grid: &PatchGrid, water_level: f32, m: Vec2) -> Vec3 {
    let p = m / METRES_PER_PATCH;
    let ground = corner_height(grid, p.x.round() as i32, p.y.round() as i32).max(
        crate::scene::geometry::water_height_at(grid, p.x, p.y, water_level),
    );
    Vec3::new(p.x, ground + LIFT, p.y)
}

fn draw_street_graph(
    mut gizmos: Gizmos,
    view: Res<ViewSettings>,
    graph: Option<Res<StreetGraph>>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
) {
    let (true, Some(graph), Some(grid), Some(layout)) =
        (view.show_street_graph, graph, grid, layout)
    else {
        return;
    };
    let at = |m: Vec2| graph_point(&grid, layout.water_level, m);
    for (_, edge) in graph.edges() {
        let colour = if edge.class == RoadClass::Primary {
            Color::srgb(0.85, 0.15, 0.15)
        } else {
            Color::srgb(0.1, 0.15, 0.45)
        };
        gizmos.linestrip(edge.points.iter().map(|m| at(*m)), colour);
    }
    for (k, node) in graph.nodes() {
        let colour = match graph.streets_at(k) {
            1 => Color::srgb(0.9, 0.15, 0.15),
            n if n >= 3 => Color::WHITE,
            _ => Color::srgb(1.0, 0.6, 0.1),
        };
        gizmos.cross(Isometry3d::from_translation(at(node.position)), 0.3, colour);
    }
}
