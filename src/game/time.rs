//! Simulation time in the game: ticks run in `FixedUpdate`, decoupled from
//! the frame rate. Space pauses, N (or .) steps one tick while paused, 1-6
//! pick a speed and +/- go faster or slower; the top speed runs as many
//! ticks as fit in a frame budget.

use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;

use crate::sim::{SimClock, SimPaused};

/// Ticks per second of each speed step; `None` is "as fast as the machine allows".
pub const SPEEDS: [Option<f64>; 6] = [
    Some(5.0),
    Some(20.0),
    Some(60.0),
    Some(200.0),
    Some(600.0),
    None,
];

/// Time spent on extra ticks per frame at the top speed.
const MAX_SPEED_BUDGET: Duration = Duration::from_millis(14);

/// The player's time controls.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct SimSpeed {
    /// Whether the simulation is paused.
    pub paused: bool,
    /// Index into [`SPEEDS`].
    pub speed: usize,
    /// Set to run exactly one tick on the next frame (while paused).
    pub step_once: bool,
}

impl Default for SimSpeed {
    fn default() -> Self {
        Self {
            paused: false,
            speed: 2,
            step_once: false,
        }
    }
}

impl SimSpeed {
    /// Label of the current speed, e.g. "60 ticks/s" or "max".
    pub fn label(&self) -> String {
        match SPEEDS[self.speed] {
            Some(tps) => format!("{tps:.0} ticks/s"),
            None => "max".into(),
        }
    }
}

/// Measured simulation rate, smoothed over about a second.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct MeasuredRate {
    /// Ticks per second actually run.
    pub ticks_per_second: f32,
    last_tick: u32,
    window_start: Option<Instant>,
}

pub(super) fn plugin(app: &mut App) {
    app.init_resource::<SimSpeed>();
    app.init_resource::<MeasuredRate>();
    app.add_systems(
        Update,
        (read_time_keys, apply_speed, run_extra_ticks, measure_rate).chain(),
    );
}

fn read_time_keys(
    keys: Res<ButtonInput<KeyCode>>,
    egui: Option<Res<EguiWantsInput>>,
    mut speed: ResMut<SimSpeed>,
) {
    if egui.is_some_and(|e| e.wants_any_keyboard_input()) {
        return;
    }
    if keys.just_pressed(KeyCode::Space) {
        speed.paused = !speed.paused;
    }
    if keys.just_pressed(KeyCode::KeyN) || keys.just_pressed(KeyCode::Period) {
        speed.paused = true;
        speed.step_once = true;
    }
    let digits = [
        KeyCode::Digit1,
        KeyCode::Digit2,
        KeyCode::Digit3,
        KeyCode::Digit4,
        KeyCode::Digit5,
        KeyCode::Digit6,
    ];
    for (n, key) in digits.iter().enumerate() {
        if keys.just_pressed(*key) {
            speed.speed = n;
            speed.paused = false;
        }
    }
    if keys.just_pressed(KeyCode::Equal) || keys.just_pressed(KeyCode::NumpadAdd) {
        speed.speed = (speed.speed + 1).min(SPEEDS.len() - 1);
    }
    if keys.just_pressed(KeyCode::Minus) || keys.just_pressed(KeyCode::NumpadSubtract) {
        speed.speed = speed.speed.saturating_sub(1);
    }
}

fn apply_speed(
    speed: Res<SimSpeed>,
    mut paused: ResMut<SimPaused>,
    mut fixed: ResMut<Time<Fixed>>,
) {
    paused.0 = speed.paused;
    let hz = SPEEDS[speed.speed].unwrap_or(60.0);
    if (fixed.timestep().as_secs_f64() - 1.0 / hz).abs() > 1e-9 {
        fixed.set_timestep_hz(hz);
    }
}

/// Single steps while paused, and the extra ticks of the top speed.
fn run_extra_ticks(world: &mut World) {
    let speed = *world.resource::<SimSpeed>();
    if speed.step_once {
        world.resource_mut::<SimSpeed>().step_once = false;
        world.resource_mut::<SimPaused>().0 = false;
        world.run_schedule(FixedUpdate);
        world.resource_mut::<SimPaused>().0 = true;
        return;
    }
    if speed.paused || SPEEDS[speed.speed].is_some() {
        return;
    }
    let started = Instant::now();
    while started.elapsed() < MAX_SPEED_BUDGET {
        world.run_schedule(FixedUpdate);
    }
}

fn measure_rate(clock: Option<Res<SimClock>>, mut rate: ResMut<MeasuredRate>) {
    let Some(clock) = clock else {
        return;
    };
    let now = Instant::now();
    let start = *rate.window_start.get_or_insert(now);
    let secs = now.duration_since(start).as_secs_f32();
    if clock.tick < rate.last_tick {
        rate.last_tick = clock.tick;
        rate.window_start = Some(now);
    } else if secs >= 1.0 {
        rate.ticks_per_second = (clock.tick - rate.last_tick) as f32 / secs;
        rate.last_tick = clock.tick;
        rate.window_start = Some(now);
    }
}
