//! The overseer camera's default framing and its view frustum, as plain
//! math: the 3D view frames a new city with it, and `sprawl bench` counts
//! the triangles the default camera sees without a renderer.

use bevy::math::{EulerRot, Mat4, Quat, Vec2, Vec3, Vec4};

use crate::scene::geometry::{corner_height, water_height_at};
use crate::sim::grid::PatchGrid;
use crate::sim::setup::CityLayout;

/// Heading of the default framing, radians.
pub const DEFAULT_YAW: f32 = 0.6;
/// Pitch of the default framing, radians (negative looks down).
pub const DEFAULT_PITCH: f32 = -0.75;
/// Distance of the default framing from its focus, per patch of the map's
/// longer side.
pub const DEFAULT_DISTANCE_PER_SIDE: f32 = 0.45;
/// The view's vertical field of view, radians (Bevy's default).
pub const FOV_Y: f32 = std::f32::consts::FRAC_PI_4;
/// The view's near and far planes, world units (Bevy's defaults).
pub const NEAR: f32 = 0.1;
/// See [`NEAR`].
pub const FAR: f32 = 1000.0;
/// Distance (world units: patches) from the camera to a chunk mesh's
/// centre beyond which its buildings are drawn as plain blocks
/// ([`crate::scene::geometry::Detail::Far`]).
pub const LOD_DISTANCE: f32 = 160.0;
/// Distance (world units) beyond which trees are not drawn.
pub const TREE_DISTANCE: f32 = 1.5 * LOD_DISTANCE;
/// The game window's size, pixels.
pub const WINDOW: (u32, u32) = (1280, 800);

/// An orbit around a focus point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Heading, radians.
    pub yaw: f32,
    /// Pitch, radians (negative looks down).
    pub pitch: f32,
    /// The point looked at.
    pub focus: Vec3,
    /// Distance from the focus.
    pub distance: f32,
}

impl Orbit {
    /// Where the camera stands.
    pub fn eye(&self) -> Vec3 {
        let rotation = Quat::from_euler(EulerRot::YXZ, self.yaw, self.pitch, 0.0);
        self.focus + rotation * Vec3::Z * self.distance
    }

    /// The frustum this orbit sees through a view of `aspect` (width over
    /// height).
    pub fn frustum(&self, aspect: f32) -> Frustum {
        let view = Mat4::look_at_rh(self.eye(), self.focus, Vec3::Y);
        Frustum::new(Mat4::perspective_rh(FOV_Y, aspect, NEAR, FAR) * view)
    }
}

/// Ground height under world point (x, z), or the water surface, whichever
/// is higher.
pub fn ground_under(grid: &PatchGrid, layout: &CityLayout, x: f32, z: f32) -> f32 {
    let cx = x.round() as i32;
    let cz = z.round() as i32;
    corner_height(grid, cx, cz).max(water_height_at(grid, x, z, layout.water_level))
}

/// How the view frames a newly founded city: looking down at its first
/// seed from the south-east, far enough to take in most of the map.
pub fn default_orbit(grid: &PatchGrid, layout: &CityLayout) -> Orbit {
    let seed = layout.spawn_points[0].as_vec2() + Vec2::splat(0.5);
    Orbit {
        yaw: DEFAULT_YAW,
        pitch: DEFAULT_PITCH,
        focus: Vec3::new(seed.x, ground_under(grid, layout, seed.x, seed.y), seed.y),
        distance: grid.width().max(grid.height()) as f32 * DEFAULT_DISTANCE_PER_SIDE,
    }
}

/// A view frustum: six planes, inside where every plane's `dot` is at
/// least 0.
#[derive(Clone, Copy, Debug)]
pub struct Frustum {
    planes: [Vec4; 6],
}

impl Frustum {
    /// The frustum of the view-projection `m` (clip depth 0 to 1).
    pub fn new(m: Mat4) -> Self {
        let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
        Self {
            planes: [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2],
        }
    }

    /// Whether the box `lo`..`hi` may be seen: not wholly outside one plane
    /// (the test frustum culling makes, so a box near a corner may pass).
    pub fn intersects(&self, lo: Vec3, hi: Vec3) -> bool {
        self.planes.iter().all(|p| {
            // The box's corner farthest along the plane's normal.
            let c = Vec3::new(
                if p.x >= 0.0 { hi.x } else { lo.x },
                if p.y >= 0.0 { hi.y } else { lo.y },
                if p.z >= 0.0 { hi.z } else { lo.z },
            );
            p.truncate().dot(c) + p.w >= 0.0
        })
    }
}
