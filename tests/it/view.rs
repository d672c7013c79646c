//! The view's pure helpers: the camera is kept above the terrain and near
//! the map, and the cursor's ray finds the patch it points at.

use bevy::math::{Dir3, IVec2, Ray3d, Vec3};
use sprawl::render::camera::{clamp_to_world, ground_under};
use sprawl::scene::geometry::corner_height;
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::setup::CityLayout;
use sprawl::ui::tools::ray_to_patch;

use crate::common::{grow, small_level};

#[test]
fn the_camera_stays_above_the_ground_and_near_the_map() {
    let app = grow(&small_level(), 1);
    let grid = app.world().resource::<PatchGrid>();
    let layout = app.world().resource::<CityLayout>();
    for (x, z) in [(10.0, 10.0), (64.0, 64.0), (120.0, 30.0)] {
        let below = Vec3::new(x, -50.0, z);
        let kept = clamp_to_world(grid, layout, below);
        assert!(
            kept.y >= ground_under(grid, layout, x, z) + 1.5 - 1e-4,
            "{kept} above ground"
        );
    }
    let far = clamp_to_world(grid, layout, Vec3::new(1e6, 1e6, -1e6));
    assert!(
        far.x <= 128.0 * 1.25 + 1e-3 && far.z >= -128.0 * 0.25 - 1e-3,
        "{far} near the map"
    );
    assert!(far.y <= 4.0 * 128.0 + 1e-3);
}

#[test]
fn the_cursor_ray_finds_the_patch_it_points_at() {
    let app = grow(&small_level(), 1);
    let grid = app.world().resource::<PatchGrid>();
    let layout = app.world().resource::<CityLayout>();
    for target in [IVec2::new(30, 40), IVec2::new(64, 64), IVec2::new(100, 12)] {
        let ground = Vec3::new(
            target.x as f32 + 0.5,
            corner_height(grid, target.x, target.y),
            target.y as f32 + 0.5,
        );
        let straight_down = Ray3d::new(ground + Vec3::Y * 80.0, Dir3::NEG_Y);
        assert_eq!(ray_to_patch(grid, layout, straight_down), Some(target));
    }
    let into_the_sky = Ray3d::new(Vec3::new(64.0, 50.0, 64.0), Dir3::Y);
    assert_eq!(ray_to_patch(grid, layout, into_the_sky), None);
}
