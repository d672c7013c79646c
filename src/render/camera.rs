//! The overseer's camera: an orbit/overview mode (drag to orbit, wheel to
//! zoom, T for top-down) and a fly mode (WASD, Q/E down/up, right-drag to
//! look, Shift faster, wheel sets speed); Tab switches. It stays above the
//! terrain and near the map, and ignores input egui is using.

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;

use crate::sim::grid::PatchGrid;
use crate::sim::setup::{CityEpoch, CityLayout};

/// How the camera is steered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CameraMode {
    /// Circles a focus point on the ground.
    #[default]
    Orbit,
    /// Flies freely.
    Fly,
}

/// State of the overseer camera.
#[derive(Component, Clone, Debug)]
pub struct OverseerCamera {
    /// Current mode.
    pub mode: CameraMode,
    /// Heading, radians.
    pub yaw: f32,
    /// Pitch, radians (negative looks down).
    pub pitch: f32,
    /// Orbit: the point looked at.
    pub focus: Vec3,
    /// Orbit: distance from the focus.
    pub distance: f32,
    /// Fly: speed in units per second.
    pub fly_speed: f32,
    epoch: u64,
}

impl Default for OverseerCamera {
    fn default() -> Self {
        Self {
            mode: CameraMode::Orbit,
            yaw: crate::scene::camera::DEFAULT_YAW,
            pitch: crate::scene::camera::DEFAULT_PITCH,
            focus: Vec3::ZERO,
            distance: 150.0,
            fly_speed: 40.0,
            epoch: 0,
        }
    }
}

/// Registers the camera systems.
pub fn plugin(app: &mut App) {
    app.init_resource::<CameraInputLock>();
    app.add_systems(Update, (frame_new_city, steer_camera).chain());
}

/// Set by the overseer tools while a brush or click tool owns the left mouse button;
/// the camera then orbits and looks with the right button only.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CameraInputLock {
    /// The left mouse button belongs to a tool.
    pub left_button: bool,
}

/// Ground height under a world point (see [`crate::scene::camera::ground_under`]).
pub use crate::scene::camera::ground_under;

/// Keeps `pos` above the ground and within a margin of the map.
pub fn clamp_to_world(grid: &PatchGrid, layout: &CityLayout, mut pos: Vec3) -> Vec3 {
    let (w, h) = (grid.width() as f32, grid.height() as f32);
    let margin = 0.25 * w.max(h);
    pos.x = pos.x.clamp(-margin, w + margin);
    pos.z = pos.z.clamp(-margin, h + margin);
    let floor = ground_under(grid, layout, pos.x, pos.z) + 1.5;
    pos.y = pos.y.clamp(floor, 4.0 * w.max(h));
    pos
}

/// Points the camera at the seed of a newly founded city.
fn frame_new_city(
    epoch: Option<Res<CityEpoch>>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    mut cameras: Query<(&mut OverseerCamera, &mut Transform)>,
) {
    let (Some(epoch), Some(grid), Some(layout)) = (epoch, grid, layout) else {
        return;
    };
    for (mut cam, mut transform) in &mut cameras {
        if cam.epoch == epoch.0 {
            continue;
        }
        cam.epoch = epoch.0;
        let orbit = crate::scene::camera::default_orbit(&grid, &layout);
        cam.mode = CameraMode::Orbit;
        cam.focus = orbit.focus;
        cam.distance = orbit.distance;
        cam.yaw = orbit.yaw;
        cam.pitch = orbit.pitch;
        *transform = orbit_transform(&cam);
    }
}

/// The orbit camera's transform.
pub fn orbit_transform(cam: &OverseerCamera) -> Transform {
    let orbit = crate::scene::camera::Orbit {
        yaw: cam.yaw,
        pitch: cam.pitch,
        focus: cam.focus,
        distance: cam.distance,
    };
    Transform::from_translation(orbit.eye()).looking_at(cam.focus, Vec3::Y)
}

fn steer_camera(
    time: Res<Time<Real>>,
    keys: Res<ButtonInput<KeyCode>>,
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    egui: Option<Res<EguiWantsInput>>,
    lock: Res<CameraInputLock>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    mut cameras: Query<(&mut OverseerCamera, &mut Transform)>,
) {
    let (Some(grid), Some(layout)) = (grid, layout) else {
        return;
    };
    let left = buttons.pressed(MouseButton::Left) && !lock.left_button;
    let pointer_free = egui.as_ref().is_none_or(|e| !e.wants_any_pointer_input());
    let keys_free = egui.as_ref().is_none_or(|e| !e.wants_any_keyboard_input());
    let dt = time.delta_secs().min(0.1);
    for (mut cam, mut transform) in &mut cameras {
        if keys_free && keys.just_pressed(KeyCode::Tab) {
            switch_mode(&mut cam, &transform);
        }
        if keys_free && keys.just_pressed(KeyCode::KeyT) {
            cam.mode = CameraMode::Orbit;
            cam.pitch = -1.55;
        }
        let fast = if keys.pressed(KeyCode::ShiftLeft) || keys.pressed(KeyCode::ShiftRight) {
            4.0
        } else {
            1.0
        };
        let mut axis = Vec3::ZERO;
        if keys_free {
            for (key, dir) in [
                (KeyCode::KeyW, Vec3::NEG_Z),
                (KeyCode::KeyS, Vec3::Z),
                (KeyCode::KeyA, Vec3::NEG_X),
                (KeyCode::KeyD, Vec3::X),
                (KeyCode::KeyE, Vec3::Y),
                (KeyCode::KeyQ, Vec3::NEG_Y),
            ] {
                if keys.pressed(key) {
                    axis += dir;
                }
            }
        }
        let drag = pointer_free && (left || buttons.pressed(MouseButton::Right));
        let look = if drag { motion.delta } else { Vec2::ZERO };
        let wheel = if pointer_free { scroll.delta.y } else { 0.0 };
        match cam.mode {
            CameraMode::Orbit => {
                cam.yaw -= look.x * 0.005;
                cam.pitch = (cam.pitch - look.y * 0.005).clamp(-1.55, -0.08);
                cam.distance = (cam.distance * (1.0 - wheel * 0.1))
                    .clamp(5.0, 3.0 * grid.width().max(grid.height()) as f32);
                let heading = Quat::from_rotation_y(cam.yaw);
                let pan = heading * Vec3::new(axis.x, 0.0, axis.z) * cam.distance * 0.8 * fast * dt;
                let focus = cam.focus + pan;
                let ground = ground_under(&grid, &layout, focus.x, focus.z);
                cam.focus = Vec3::new(focus.x, ground, focus.z);
                let mut t = orbit_transform(&cam);
                t.translation = clamp_to_world(&grid, &layout, t.translation);
                *transform = t.looking_at(cam.focus, Vec3::Y);
            }
            CameraMode::Fly => {
                if buttons.pressed(MouseButton::Right) && pointer_free {
                    cam.yaw -= motion.delta.x * 0.004;
                    cam.pitch = (cam.pitch - motion.delta.y * 0.004).clamp(-1.55, 1.55);
                }
                cam.fly_speed = (cam.fly_speed * (1.0 + wheel * 0.15)).clamp(2.0, 2000.0);
                let rotation = Quat::from_euler(EulerRot::YXZ, cam.yaw, cam.pitch, 0.0);
                let heading = Quat::from_rotation_y(cam.yaw);
                let horizontal =
                    heading * Vec3::new(axis.x, 0.0, 0.0) + rotation * Vec3::new(0.0, 0.0, axis.z);
                let velocity = (horizontal + Vec3::Y * axis.y) * cam.fly_speed * fast;
                let pos = clamp_to_world(&grid, &layout, transform.translation + velocity * dt);
                *transform = Transform::from_translation(pos).with_rotation(rotation);
            }
        }
    }
}

fn switch_mode(cam: &mut OverseerCamera, transform: &Transform) {
    match cam.mode {
        CameraMode::Orbit => {
            cam.mode = CameraMode::Fly;
            let (yaw, pitch, _) = transform.rotation.to_euler(EulerRot::YXZ);
            cam.yaw = yaw;
            cam.pitch = pitch;
        }
        CameraMode::Fly => {
            cam.mode = CameraMode::Orbit;
            let forward = transform.forward();
            cam.focus = transform.translation + forward * cam.distance.min(200.0);
            cam.distance = transform.translation.distance(cam.focus);
        }
    }
}
