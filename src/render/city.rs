//! Scene entities of the city view: the terrain and water meshes, two
//! merged meshes per chunk for street ribbons and buildings (building
//! forms near the camera, plain blocks beyond [`LOD_DISTANCE`]), each
//! chunk's trees as instances of two shared tree meshes, and the sun.
//! A mask pass ([`RoadMask`]) draws roads white and the rest black, for
//! counting the road a camera sees.
//!
//! Chunk meshes are rebuilt only for chunks the simulation marked dirty, at
//! most a budget per frame so a burst of growth never stalls the view.

use std::collections::{HashMap, HashSet, VecDeque};
use std::time::Instant;

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::VisibilityRange;
use bevy::light::CascadeShadowConfigBuilder;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use crate::scene::cache::ChunkCache;
use crate::scene::geometry::{self, Look, MeshData, Overlay, world_height};
use crate::sim::grid::PatchGrid;
use crate::sim::params::SimParams;
use crate::sim::setup::{CityEpoch, CityLayout};
use crate::sim::streets::StreetGraph;
use crate::sim::value::ValueContext;

/// Time a frame may spend rebuilding dirty chunks before the rest wait for
/// the next frame (the first build of a city is done in one go).
const CHUNK_BUDGET_PER_FRAME: std::time::Duration = std::time::Duration::from_millis(4);

/// The view's distances of detail (see [`crate::scene::camera`]).
pub use crate::scene::camera::{LOD_DISTANCE, TREE_DISTANCE};

/// Colour of the sky behind the city.
pub const SKY: Color = Color::srgb(0.62, 0.74, 0.86);

pub(super) fn plugin(app: &mut App) {
    app.insert_resource(ClearColor(SKY));
    app.init_resource::<CityScene>();
    app.init_resource::<ViewSettings>();
    app.add_systems(
        Update,
        (
            rebuild_scene_on_new_city,
            rebuild_dirty_chunks,
            recolour_terrain,
            show_buildings,
        )
            .chain(),
    );
}

/// What the player chose to see.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ViewSettings {
    /// What the terrain is coloured by.
    pub overlay: Overlay,
    /// Whether buildings, roads and trees are drawn (hide them to read an overlay).
    pub show_buildings: bool,
    /// Whether the street graph is drawn over the city.
    pub show_street_graph: bool,
    /// The mask pass of `sprawl shot --mask` (set before the city's scene
    /// is built; the game always draws [`RoadMask::Off`]).
    pub mask: RoadMask,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            overlay: Overlay::None,
            show_buildings: true,
            show_street_graph: false,
            mask: RoadMask::Off,
        }
    }
}

/// A mask pass: road surfaces in white, everything else black, unlit, so
/// the road pixels a camera sees can be counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RoadMask {
    /// The city as it looks.
    #[default]
    Off,
    /// Roads white; terrain, water, buildings and trees black.
    Roads,
    /// Roads white with the buildings left out (trees still black).
    RoadsWithoutBuildings,
}

/// Colour of roads in a mask pass.
const MASK_ROAD: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
/// Colour of everything else in a mask pass.
const MASK_OTHER: [f32; 4] = [0.0, 0.0, 0.0, 1.0];

/// Seconds between overlay refreshes while the city changes under it.
const OVERLAY_REFRESH_SECS: f32 = 1.0;

fn recolour_terrain(
    time: Res<Time<Real>>,
    settings: Res<ViewSettings>,
    grid: Option<Res<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    params: Option<Res<SimParams>>,
    clock: Option<Res<crate::sim::SimClock>>,
    mut scene: ResMut<CityScene>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    let (Some(grid), Some(layout), Some(params)) = (grid, layout, params) else {
        return;
    };
    let Some(handle) = scene.terrain.clone() else {
        return;
    };
    let now = time.elapsed_secs();
    let changed = scene.shown_overlay != Some(settings.overlay);
    let stale =
        settings.overlay != Overlay::None && now - scene.overlay_time > OVERLAY_REFRESH_SECS;
    if !changed && !stale {
        return;
    }
    scene.shown_overlay = Some(settings.overlay);
    scene.overlay_time = now;
    let ctx = ValueContext::new(&grid, &params, &layout);
    let now = clock.map_or(0, |c| c.tick);
    let mut colours = geometry::terrain_colours(&ctx, settings.overlay, scene.terrain_step, now);
    if settings.mask != RoadMask::Off {
        colours.iter_mut().for_each(|c| *c = MASK_OTHER);
    }
    if let Some(mut mesh) = meshes.get_mut(&handle) {
        mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, colours);
    }
}

fn show_buildings(
    settings: Res<ViewSettings>,
    mut chunks: Query<&mut Visibility, Or<(With<CityChunk>, With<CityTree>)>>,
) {
    if !settings.is_changed() {
        return;
    }
    let v = if settings.show_buildings {
        Visibility::Inherited
    } else {
        Visibility::Hidden
    };
    for mut vis in &mut chunks {
        *vis = v;
    }
}

/// Scene entities of the current city.
#[derive(Resource, Default)]
pub struct CityScene {
    epoch: u64,
    root: Option<Entity>,
    /// Each chunk's near (building forms) and far (blocks) mesh entities.
    chunks: HashMap<(u32, u32), (Entity, Entity)>,
    /// Each chunk's tree entities.
    trees: HashMap<(u32, u32), Vec<Entity>>,
    /// The tree meshes: broadleaf, conifer.
    tree_meshes: Option<[Handle<Mesh>; 2]>,
    /// Trees drawn.
    pub tree_count: usize,
    pending: VecDeque<(u32, u32)>,
    queued: HashSet<(u32, u32)>,
    first_build: bool,
    material: Handle<StandardMaterial>,
    /// Milliseconds the last frame spent rebuilding chunk meshes.
    pub last_rebuild_ms: f32,
    /// Triangles in all chunk meshes at near detail.
    pub triangles: usize,
    chunk_triangles: HashMap<(u32, u32), usize>,
    /// Each chunk's kept pieces, near and far (see [`crate::scene::cache`]).
    caches: HashMap<(u32, u32), ChunkCache>,
    /// The step of the city's clock buildings last weathered at (see
    /// [`crate::scene::buildings::weathering`]).
    weather_step: u32,
    terrain: Option<Handle<Mesh>>,
    terrain_step: u32,
    shown_overlay: Option<Overlay>,
    overlay_time: f32,
}

/// Marks the root entity of the city scene.
#[derive(Component)]
pub struct CitySceneRoot;

/// Marks a chunk mesh entity.
#[derive(Component)]
pub struct CityChunk(pub (u32, u32));

/// Marks a tree (an instance of one of two shared tree meshes).
#[derive(Component)]
pub struct CityTree;

/// Converts plain geometry into a Bevy mesh.
pub fn to_mesh(data: MeshData) -> Mesh {
    let mut mesh = Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    );
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, data.positions);
    mesh.insert_attribute(Mesh::ATTRIBUTE_NORMAL, data.normals);
    mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, data.colors);
    mesh.insert_indices(Indices::U32(data.indices));
    mesh
}

#[allow(clippy::too_many_arguments)]
fn rebuild_scene_on_new_city(
    mut commands: Commands,
    settings: Res<ViewSettings>,
    epoch: Option<Res<CityEpoch>>,
    grid: Option<ResMut<PatchGrid>>,
    layout: Option<Res<CityLayout>>,
    mut scene: ResMut<CityScene>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let (Some(epoch), Some(mut grid), Some(layout)) = (epoch, grid, layout) else {
        return;
    };
    if epoch.0 == scene.epoch {
        return;
    }
    scene.epoch = epoch.0;
    if let Some(root) = scene.root.take() {
        commands.entity(root).despawn();
    }
    scene.chunks.clear();
    scene.trees.clear();
    scene.tree_count = 0;
    scene.chunk_triangles.clear();
    scene.caches.clear();
    scene.triangles = 0;
    let _ = grid.take_dirty_chunks();
    let (cw, ch) = grid.chunk_counts();
    scene.pending = (0..ch).flat_map(|y| (0..cw).map(move |x| (x, y))).collect();
    scene.queued = scene.pending.iter().copied().collect();
    scene.first_build = true;

    let (w, h) = (grid.width() as f32, grid.height() as f32);
    let step = geometry::view_terrain_step(&grid);
    let terrain = geometry::terrain_mesh(&grid, layout.colour_top(), layout.colour_floor(), step);
    let mask = settings.mask != RoadMask::Off;
    let ground = materials.add(StandardMaterial {
        base_color: Color::WHITE,
        perceptual_roughness: 0.95,
        unlit: mask,
        ..default()
    });
    scene.material = materials.add(StandardMaterial {
        base_color: Color::WHITE,
        perceptual_roughness: 0.8,
        unlit: mask,
        ..default()
    });
    let water = materials.add(StandardMaterial {
        base_color: if mask {
            Color::BLACK
        } else {
            Color::srgb_u8(38, 78, 140)
        },
        perceptual_roughness: 0.15,
        reflectance: 0.6,
        unlit: mask,
        ..default()
    });
    let mut tree_mesh = |conifer: bool| {
        let mut mesh = crate::scene::streets::tree_mesh(conifer);
        if mask {
            mesh.colors.iter_mut().for_each(|c| *c = MASK_OTHER);
        }
        meshes.add(to_mesh(mesh))
    };
    scene.tree_meshes = Some([tree_mesh(false), tree_mesh(true)]);
    let water_y = world_height(layout.water_level) + 0.02;
    let terrain_handle = meshes.add(to_mesh(terrain));
    scene.terrain = Some(terrain_handle.clone());
    scene.terrain_step = step;
    scene.shown_overlay = None;
    let root = commands
        .spawn((CitySceneRoot, Transform::default(), Visibility::default()))
        .with_children(|parent| {
            parent.spawn((Mesh3d(terrain_handle), MeshMaterial3d(ground)));
            // The sea, where there is any (a DEM high above sea level has none).
            if grid.has_sea(layout.water_level) {
                parent.spawn((
                    Mesh3d(meshes.add(Plane3d::new(Vec3::Y, Vec2::new(w / 2.0, h / 2.0)))),
                    MeshMaterial3d(water.clone()),
                    Transform::from_xyz(w / 2.0, water_y, h / 2.0),
                ));
            }
            // Lakes and rivers above the sea, at their own surfaces.
            let size = IVec2::new(grid.width() as i32, grid.height() as i32);
            let lakes = geometry::lake_mesh(&grid, IVec2::ZERO, size, layout.water_level);
            if !lakes.indices.is_empty() {
                parent.spawn((Mesh3d(meshes.add(to_mesh(lakes))), MeshMaterial3d(water)));
            }
            let cascades = CascadeShadowConfigBuilder {
                first_cascade_far_bound: w.max(h) * 0.15,
                maximum_distance: w.max(h) * 2.0,
                ..default()
            };
            parent.spawn((
                DirectionalLight {
                    illuminance: 11_000.0,
                    shadow_maps_enabled: true,
                    ..default()
                },
                cascades.build(),
                Transform::from_xyz(w * 0.5, 0.0, h * 0.5)
                    .looking_to(Vec3::new(-0.6, -0.55, -0.45), Vec3::Y),
            ));
        })
        .id();
    scene.root = Some(root);
    commands.insert_resource(GlobalAmbientLight {
        color: Color::srgb(0.85, 0.9, 1.0),
        brightness: 350.0,
        ..default()
    });
}

fn rebuild_dirty_chunks(
    mut commands: Commands,
    settings: Res<ViewSettings>,
    layout: Option<Res<CityLayout>>,
    grid: Option<ResMut<PatchGrid>>,
    graph: Option<Res<StreetGraph>>,
    params: Option<Res<SimParams>>,
    clock: Option<Res<crate::sim::SimClock>>,
    mut scene: ResMut<CityScene>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    let (Some(mut grid), Some(graph), Some(params), Some(layout)) = (grid, graph, params, layout)
    else {
        return;
    };
    let now = clock.map_or(0, |c| c.tick);
    let look = Look::near(params.max_density, layout.water_level, now);
    let Some(root) = scene.root else {
        return;
    };
    for c in grid.take_dirty_chunks() {
        if scene.queued.insert(c) {
            scene.pending.push_back(c);
        }
    }
    // Buildings weather in steps of the clock: at each step every chunk
    // with buildings is redrawn (its roads come from the cache).
    let step = now / crate::scene::buildings::WEATHER_STEP_TICKS;
    if step != scene.weather_step {
        scene.weather_step = step;
        let mut built: Vec<(u32, u32)> = scene.chunks.keys().copied().collect();
        built.sort_unstable();
        for c in built {
            if scene.queued.insert(c) {
                scene.pending.push_back(c);
            }
        }
    }
    if scene.pending.is_empty() {
        scene.first_build = false;
        scene.last_rebuild_ms = 0.0;
        return;
    }
    let started = Instant::now();
    let mut built = 0;
    while !scene.pending.is_empty() {
        if !scene.first_build && built > 0 && started.elapsed() >= CHUNK_BUDGET_PER_FRAME {
            break;
        }
        let Some(c) = scene.pending.pop_front() else {
            break;
        };
        scene.queued.remove(&c);
        built += 1;
        // Two levels of detail: building forms near the camera, plain
        // blocks beyond LOD_DISTANCE (Bevy's visibility ranges switch them).
        let (lo, hi) = geometry::chunk_rect(&grid, c);
        let mut cache = scene.caches.remove(&c).unwrap_or_default();
        let chunk = geometry::rect_lods_cached(&grid, &graph, lo, hi, look, &mut cache);
        let build = |chunk: geometry::ChunkMesh| {
            // Bridges' sides and piers are structure, not road surface:
            // a mask pass paints the roads' parts (those before the bridges') in its
            // road colour and the rest in the other.
            let road_end = chunk.part_vertices(geometry::BRIDGES_PART).start;
            let mut mesh = if settings.mask == RoadMask::RoadsWithoutBuildings {
                chunk.without_buildings()
            } else {
                chunk.mesh
            };
            if settings.mask != RoadMask::Off {
                for (k, c) in mesh.colors.iter_mut().enumerate() {
                    *c = if k < road_end { MASK_ROAD } else { MASK_OTHER };
                }
            }
            mesh
        };
        let [near, far] = chunk.lods.map(build);
        // Trees are spawned again only when they moved (never for a step
        // of weathering, nor a building raised).
        if chunk.trees_changed {
            respawn_trees(&mut commands, &mut scene, cache.trees(), c, root, &settings);
        }
        if !cache.is_empty() {
            scene.caches.insert(c, cache);
        }
        let tris = near.triangles();
        let old = scene.chunk_triangles.insert(c, tris).unwrap_or(0);
        scene.triangles = scene.triangles + tris - old;
        let existing = scene.chunks.get(&c).copied();
        if near.is_empty() {
            if let Some((n, f)) = existing {
                commands.entity(n).despawn();
                commands.entity(f).despawn();
                scene.chunks.remove(&c);
            }
            continue;
        }
        let (near, far) = (meshes.add(to_mesh(near)), meshes.add(to_mesh(far)));
        match existing {
            Some((n, f)) => {
                commands.entity(n).insert(Mesh3d(near));
                commands.entity(f).insert(Mesh3d(far));
            }
            None => {
                let visibility = if settings.show_buildings {
                    Visibility::Inherited
                } else {
                    Visibility::Hidden
                };
                let mut spawn = |mesh: Handle<Mesh>, range: VisibilityRange| {
                    let e = commands
                        .spawn((
                            CityChunk(c),
                            Mesh3d(mesh),
                            MeshMaterial3d(scene.material.clone()),
                            range,
                            visibility,
                        ))
                        .id();
                    commands.entity(root).add_child(e);
                    e
                };
                let near_range = VisibilityRange {
                    start_margin: 0.0..0.0,
                    end_margin: LOD_DISTANCE..LOD_DISTANCE,
                    use_aabb: true,
                };
                let far_range = VisibilityRange {
                    start_margin: LOD_DISTANCE..LOD_DISTANCE,
                    end_margin: f32::MAX..f32::MAX,
                    use_aabb: true,
                };
                let n = spawn(near, near_range);
                let f = spawn(far, far_range);
                scene.chunks.insert(c, (n, f));
            }
        }
    }
    scene.last_rebuild_ms = started.elapsed().as_secs_f32() * 1000.0;
}

/// Replaces chunk `c`'s trees: instances of the two shared tree meshes.
fn respawn_trees(
    commands: &mut Commands,
    scene: &mut CityScene,
    trees: &[crate::scene::streets::Tree],
    c: (u32, u32),
    root: Entity,
    settings: &ViewSettings,
) {
    for e in scene.trees.remove(&c).unwrap_or_default() {
        commands.entity(e).despawn();
        scene.tree_count -= 1;
    }
    let Some(meshes) = scene.tree_meshes.clone() else {
        return;
    };
    let visibility = if settings.show_buildings {
        Visibility::Inherited
    } else {
        Visibility::Hidden
    };
    let range = VisibilityRange {
        start_margin: 0.0..0.0,
        end_margin: TREE_DISTANCE..TREE_DISTANCE,
        use_aabb: false,
    };
    let mut spawned = Vec::new();
    for tree in trees {
        let (at, scale) = crate::scene::streets::tree_scale(tree);
        let e = commands
            .spawn((
                CityTree,
                Mesh3d(meshes[usize::from(tree.conifer)].clone()),
                MeshMaterial3d(scene.material.clone()),
                Transform::from_translation(at).with_scale(scale),
                range.clone(),
                visibility,
            ))
            .id();
        commands.entity(root).add_child(e);
        spawned.push(e);
    }
    scene.tree_count += spawned.len();
    if !spawned.is_empty() {
        scene.trees.insert(c, spawned);
    }
}

impl CityScene {
    /// Recolours the terrain overlay on the next frame (after painting).
    pub fn refresh_overlay(&mut self) {
        self.shown_overlay = None;
    }

    /// Builds the whole scene again on the next frame, as for a new city
    /// (after [`ViewSettings::mask`] changed).
    pub fn rebuild_all(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
    }
}

/// Whether every chunk of the current city has been built.
pub fn scene_ready(scene: &CityScene) -> bool {
    scene.root.is_some() && scene.pending.is_empty()
}
