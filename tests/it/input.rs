//! The game driven without a person: keyboard and mouse events go into the
//! game app (every game system, a window entity, no GPU) and the tests check
//! what they do.

use std::path::Path;

use bevy::input::ButtonState;
use bevy::input::keyboard::{Key, KeyboardInput, NativeKey};
use bevy::input::mouse::MouseButtonInput;
use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use sprawl::game::time::SimSpeed;
use sprawl::game::{GameWindow, game_app};
use sprawl::render::camera::{CameraMode, OverseerCamera};
use sprawl::sim::grid::{PatchGrid, Zone};
use sprawl::sim::setup::CityLayout;
use sprawl::sim::{SimClock, SimPaused};
use sprawl::ui::{ToolKind, UiState};

use crate::common::small_level;

/// The game app on a small level, stepped frame by frame.
struct Game {
    app: App,
    window: Entity,
}

impl Game {
    fn new() -> Self {
        let mut app = game_app(&small_level(), Path::new("test.ron"), GameWindow::Headless)
            .expect("the game starts");
        app.finish();
        app.cleanup();
        app.update();
        let window = app
            .world_mut()
            .query_filtered::<Entity, With<PrimaryWindow>>()
            .single(app.world())
            .expect("a primary window");
        let mut game = Self { app, window };
        game.frames(3);
        game
    }

    fn frames(&mut self, n: u32) {
        for _ in 0..n {
            self.app.update();
        }
    }

    fn key(&mut self, key_code: KeyCode, state: ButtonState) {
        let window = self.window;
        self.app.world_mut().write_message(KeyboardInput {
            key_code,
            logical_key: Key::Unidentified(NativeKey::Unidentified),
            state,
            text: None,
            repeat: false,
            window,
        });
        self.frames(1);
    }

    /// Presses and releases `key`, a frame each.
    fn tap(&mut self, key: KeyCode) {
        self.key(key, ButtonState::Pressed);
        self.key(key, ButtonState::Released);
    }

    fn button(&mut self, button: MouseButton, state: ButtonState) {
        let window = self.window;
        self.app.world_mut().write_message(MouseButtonInput {
            button,
            state,
            window,
        });
        self.frames(1);
    }

    fn cursor(&mut self, at: Vec2) {
        let window = self.window;
        self.app
            .world_mut()
            .get_mut::<Window>(window)
            .unwrap()
            .set_cursor_position(Some(at));
        self.frames(1);
    }

    fn speed(&self) -> SimSpeed {
        *self.app.world().resource::<SimSpeed>()
    }

    fn tick(&self) -> u32 {
        self.app.world().resource::<SimClock>().tick
    }

    fn ui(&self) -> &UiState {
        self.app.world().resource::<UiState>()
    }

    fn camera(&mut self) -> OverseerCamera {
        self.app
            .world_mut()
            .query::<&OverseerCamera>()
            .single(self.app.world())
            .unwrap()
            .clone()
    }

    fn zoned(&self, zone: Zone) -> Vec<IVec2> {
        let g = self.app.world().resource::<PatchGrid>();
        (0..g.len())
            .filter(|&i| g.zone[i] == zone)
            .map(|i| g.position(i))
            .collect()
    }
}

#[test]
fn speed_keys_space_and_n_control_time() {
    let mut game = Game::new();
    assert_eq!(game.speed().speed, 2);
    game.tap(KeyCode::Digit4);
    assert_eq!(game.speed().speed, 3, "4 picks the fourth speed");
    game.tap(KeyCode::Equal);
    assert_eq!(game.speed().speed, 4, "+ is faster");
    game.tap(KeyCode::Minus);
    game.tap(KeyCode::Minus);
    assert_eq!(game.speed().speed, 2, "- is slower");
    game.tap(KeyCode::Digit6);
    assert_eq!(game.speed().speed, 5, "6 is as fast as the machine allows");
    assert!(!game.speed().paused);
    let running = game.tick();
    game.frames(4);
    assert!(game.tick() > running, "at top speed ticks run every frame");
    game.tap(KeyCode::Space);
    assert!(game.speed().paused, "Space pauses");
    assert!(game.app.world().resource::<SimPaused>().0);
    let paused_at = game.tick();
    game.frames(10);
    assert_eq!(game.tick(), paused_at, "nothing runs while paused");
    game.tap(KeyCode::KeyN);
    assert_eq!(game.tick(), paused_at + 1, "N steps one tick");
    game.tap(KeyCode::Period);
    assert_eq!(game.tick(), paused_at + 2, ". steps one tick");
    assert!(game.speed().paused, "stepping stays paused");
    game.tap(KeyCode::Space);
    assert!(!game.speed().paused, "Space resumes");
}

#[test]
fn tab_switches_the_camera_and_t_looks_straight_down() {
    let mut game = Game::new();
    assert_eq!(game.camera().mode, CameraMode::Orbit);
    game.tap(KeyCode::Tab);
    assert_eq!(game.camera().mode, CameraMode::Fly, "Tab: fly");
    game.tap(KeyCode::Tab);
    assert_eq!(game.camera().mode, CameraMode::Orbit, "Tab again: orbit");
    game.tap(KeyCode::KeyT);
    assert!(game.camera().pitch < -1.5, "T: top-down");
}

#[test]
fn f1_opens_and_closes_the_help() {
    let mut game = Game::new();
    assert!(!game.ui().show_help);
    game.tap(KeyCode::F1);
    assert!(game.ui().show_help, "F1 opens the help");
    game.tap(KeyCode::F1);
    assert!(!game.ui().show_help, "F1 again closes it");
}

/// Where the centre of patch `p` appears on the screen.
fn on_screen(game: &mut Game, p: IVec2) -> Option<Vec2> {
    let world = game.app.world_mut();
    let height = {
        let g = world.resource::<PatchGrid>();
        let layout = world.resource::<CityLayout>();
        sprawl::render::camera::ground_under(g, layout, p.x as f32 + 0.5, p.y as f32 + 0.5)
    };
    let (camera, transform) = world
        .query::<(&Camera, &GlobalTransform)>()
        .single(world)
        .unwrap();
    camera
        .world_to_viewport(
            transform,
            Vec3::new(p.x as f32 + 0.5, height, p.y as f32 + 0.5),
        )
        .ok()
}

/// Distance from `q` to the segment from `a` to `b`.
fn to_segment(q: Vec2, a: Vec2, b: Vec2) -> f32 {
    let t = ((q - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
    q.distance(a + (b - a) * t)
}

#[test]
fn a_drag_with_a_zone_tool_paints_under_the_cursor_and_ctrl_z_undoes_it() {
    let mut game = Game::new();
    game.tap(KeyCode::KeyT);
    {
        let mut ui = game.app.world_mut().resource_mut::<UiState>();
        ui.tool = ToolKind::ResidentialZone;
        ui.brush_radius = 2.0;
    }
    assert!(game.zoned(Zone::Residential).is_empty());
    let (from, to) = (Vec2::new(560.0, 420.0), Vec2::new(680.0, 380.0));
    game.cursor(from);
    game.button(MouseButton::Left, ButtonState::Pressed);
    for k in 1..=8 {
        game.cursor(from + (to - from) * k as f32 / 8.0);
    }
    game.button(MouseButton::Left, ButtonState::Released);
    let painted = game.zoned(Zone::Residential);
    assert!(
        painted.len() > 20,
        "the drag painted {} patches",
        painted.len()
    );
    // Every painted patch lies under the stroke: its centre appears on the
    // screen within the brush (in pixels) of the cursor's path.
    let a = on_screen(&mut game, IVec2::new(64, 64)).unwrap();
    let b = on_screen(&mut game, IVec2::new(65, 64)).unwrap();
    let pixels_per_patch = a.distance(b);
    let reach = (2.0 + 1.5) * pixels_per_patch;
    let mut farthest = 0.0f32;
    for p in &painted {
        let q = on_screen(&mut game, *p).unwrap();
        farthest = farthest.max(to_segment(q, from, to));
    }
    println!(
        "painted {} patches; farthest {farthest:.1} px from the stroke (brush {reach:.1} px)",
        painted.len()
    );
    assert!(farthest <= reach, "{farthest} px from the stroke");
    let spans = painted.iter().map(|p| on_screen(&mut game, *p).unwrap());
    let (lo, hi) = spans.fold((f32::MAX, f32::MIN), |(lo, hi), q| {
        (lo.min(q.x), hi.max(q.x))
    });
    assert!(
        lo < from.x + reach && hi > to.x - reach,
        "the stroke is covered end to end"
    );

    game.key(KeyCode::ControlLeft, ButtonState::Pressed);
    game.tap(KeyCode::KeyZ);
    game.key(KeyCode::ControlLeft, ButtonState::Released);
    assert!(
        game.zoned(Zone::Residential).is_empty(),
        "Ctrl+Z undid the stroke"
    );
    assert_eq!(
        game.ui().message.as_ref().map(|m| m.0.as_str()),
        Some("undid the last painting")
    );
    game.key(KeyCode::ControlLeft, ButtonState::Pressed);
    game.tap(KeyCode::KeyY);
    game.key(KeyCode::ControlLeft, ButtonState::Released);
    assert_eq!(
        game.zoned(Zone::Residential).len(),
        painted.len(),
        "Ctrl+Y redid it"
    );
    game.tap(KeyCode::Escape);
    assert_eq!(game.ui().tool, ToolKind::Inspect, "Esc: back to Inspect");
}

#[test]
fn a_click_with_the_seed_tool_places_a_city_seed() {
    let mut game = Game::new();
    game.tap(KeyCode::KeyT);
    game.app.world_mut().resource_mut::<UiState>().tool = ToolKind::Seed;
    let seeds = game.app.world().resource::<CityLayout>().spawn_points.len();
    // Point at open dry land (as a player would), then click.
    let mut target = None;
    'search: for y in (200..600).step_by(40) {
        for x in (200..900).step_by(40) {
            game.cursor(Vec2::new(x as f32, y as f32));
            if let Some(p) = game.ui().hovered {
                let g = game.app.world().resource::<PatchGrid>();
                let i = g.index(p);
                if g.is_buildable_land(i) && !g.is_road(i) {
                    target = Some(p);
                    break 'search;
                }
            }
        }
    }
    let target = target.expect("some of the view is open land");
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    game.frames(1);
    let layout = game.app.world().resource::<CityLayout>();
    assert_eq!(
        layout.spawn_points.len(),
        seeds + 1,
        "{:?}",
        game.ui().message
    );
    assert_eq!(*layout.spawn_points.last().unwrap(), target);
    let (news, error) = game.ui().message.clone().unwrap();
    assert!(!error && news.contains("agents moved in"), "{news}");
}

#[test]
fn the_city_panel_exports_geojson() {
    let mut game = Game::new();
    let path = std::env::temp_dir().join(format!(
        "sprawl-ui-export-{}/city.geojson",
        std::process::id()
    ));
    game.app
        .world_mut()
        .resource_mut::<sprawl::ui::requests::WorldRequests>()
        .0
        .push(sprawl::ui::requests::WorldRequest::ExportGeoJson(
            path.clone(),
            (4.9, 52.4),
        ));
    game.frames(2);
    let text = std::fs::read_to_string(&path).expect("the export was written");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["type"], "FeatureCollection");
    let message = game.app.world().resource::<UiState>().message.clone();
    assert!(
        message
            .as_ref()
            .is_some_and(|(m, error)| !error && m.contains("exported")),
        "{message:?}"
    );
    let glb = path.with_extension("glb");
    game.app
        .world_mut()
        .resource_mut::<sprawl::ui::requests::WorldRequests>()
        .0
        .push(sprawl::ui::requests::WorldRequest::ExportGltf(glb.clone()));
    game.frames(2);
    let bytes = std::fs::read(&glb).expect("the glTF was written");
    assert_eq!(&bytes[0..4], b"glTF");
}

/// Points the cursor at open dry land that no road covers, among the
/// screen positions given; returns the cursor position and the patch.
fn open_land(game: &mut Game, spots: impl Iterator<Item = Vec2>) -> Option<(Vec2, IVec2)> {
    for at in spots {
        game.cursor(at);
        if let Some(p) = game.ui().hovered {
            let g = game.app.world().resource::<PatchGrid>();
            let clear = g.window(p, 2).all(|q| {
                let i = g.index(q);
                g.is_buildable_land(i)
                    && !g.is_road(i)
                    && g.land_use[i] == sprawl::sim::grid::LandUse::Empty
            });
            if clear {
                return Some((at, p));
            }
        }
    }
    None
}

#[test]
fn the_primary_tool_lays_a_road_where_it_is_drawn_and_ctrl_z_takes_it_up() {
    use sprawl::sim::grid::RoadClass;
    use sprawl::sim::primaries::{PrimaryNetwork, PrimarySource, band_patches, centre_of};
    let mut game = Game::new();
    game.tap(KeyCode::KeyT);
    game.tap(KeyCode::Space);
    assert!(game.speed().paused);
    game.app.world_mut().resource_mut::<UiState>().tool = ToolKind::DrawPrimary;
    let spots = |y0: i32| {
        (y0..y0 + 200).step_by(40).flat_map(|y| {
            (200..1000)
                .step_by(40)
                .map(move |x| Vec2::new(x as f32, y as f32))
        })
    };
    let (sa, a) = open_land(&mut game, spots(250)).expect("open land in view");
    // The second point: open land whose line from the first crosses no
    // building too dense for a road to demolish (the tool refuses those).
    let mut second = None;
    for s in spots(450).filter(|s| s.distance(sa) > 200.0) {
        let Some((sb, b)) = open_land(&mut game, std::iter::once(s)) else {
            continue;
        };
        let g = game.app.world().resource::<PatchGrid>();
        let limit = game
            .app
            .world()
            .resource::<sprawl::sim::params::SimParams>()
            .max_demolish_density;
        let n = (b - a).abs().max_element() * 4;
        let clear = (0..=n).all(|k| {
            let m = a.as_vec2().lerp(b.as_vec2(), k as f32 / n.max(1) as f32);
            g.window(m.round().as_ivec2(), 2)
                .all(|q| g.density[g.index(q)] <= limit)
        });
        if clear {
            second = Some((sb, b));
            break;
        }
    }
    let (sb, b) = second.expect("more open land in view, with a clear line to it");
    let before = game.app.world().resource::<PatchGrid>().digest();
    game.cursor(sa);
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    game.cursor(sb);
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    assert_eq!(game.ui().primary_draft, vec![a, b], "two points drawn");
    game.tap(KeyCode::Enter);
    game.frames(1);
    let points = vec![centre_of(a), centre_of(b)];
    {
        let world = game.app.world();
        let g = world.resource::<PatchGrid>();
        let n = world.resource::<PrimaryNetwork>();
        let drawn: Vec<_> = n
            .live()
            .filter(|(_, r)| r.source == PrimarySource::Drawn)
            .collect();
        assert_eq!(drawn.len(), 1, "{:?}", game.ui().message);
        // Laid where it was drawn: its ends are the points, and any vertex
        // between lies on the line (where it crosses another primary).
        let laid = &drawn[0].1.points;
        assert_eq!((laid[0], laid[laid.len() - 1]), (points[0], points[1]));
        for v in laid {
            let d = sprawl::sim::streets::distance_to_segment(*v, points[0], points[1]);
            assert!(d < 0.01, "vertex {v} is {d} m off the line");
        }
        let band = band_patches(g, &points);
        assert!(
            band.iter()
                .all(|(p, ..)| g.road[g.index(*p)] == RoadClass::Primary)
        );
        println!(
            "drew a primary from {a} to {b}: {} band patches; {:?}",
            band.len(),
            game.ui().message
        );
    }
    // Ctrl+Z takes it up: the world is as it was.
    game.key(KeyCode::ControlLeft, ButtonState::Pressed);
    game.tap(KeyCode::KeyZ);
    game.key(KeyCode::ControlLeft, ButtonState::Released);
    game.frames(1);
    assert_eq!(
        game.app.world().resource::<PatchGrid>().digest(),
        before,
        "undone"
    );
    // Drawn again, and the simulation runs a tick: no undo, but the remove tool.
    game.cursor(sa);
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    game.cursor(sb);
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    game.tap(KeyCode::Enter);
    game.frames(1);
    game.tap(KeyCode::KeyN);
    game.key(KeyCode::ControlLeft, ButtonState::Pressed);
    game.tap(KeyCode::KeyZ);
    game.key(KeyCode::ControlLeft, ButtonState::Released);
    game.frames(1);
    let drawn = |game: &Game| {
        game.app
            .world()
            .resource::<PrimaryNetwork>()
            .live()
            .filter(|(_, r)| r.source == PrimarySource::Drawn)
            .count()
    };
    assert_eq!(drawn(&game), 1, "no undo once the simulation ran on");
    game.app.world_mut().resource_mut::<UiState>().tool = ToolKind::RemovePrimary;
    game.cursor(sa);
    game.button(MouseButton::Left, ButtonState::Pressed);
    game.button(MouseButton::Left, ButtonState::Released);
    game.frames(1);
    assert_eq!(
        drawn(&game),
        0,
        "the remove tool took it up: {:?}",
        game.ui().message
    );
    let g = game.app.world().resource::<PatchGrid>();
    assert!(g.road[g.index(a)] != RoadClass::Primary);
}
