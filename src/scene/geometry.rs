//! Plain vertex data for the 3D view: the terrain surface and, per chunk,
//! street ribbons (from the street graph, [`crate::scene::streets`]) and
//! building forms clipped clear of them. No GPU types here, so the
//! geometry is built, tested and benchmarked without a renderer.
//!
//! World space: x runs along patch columns, z along patch rows, y is up;
//! one patch is one unit ([`METRES_PER_PATCH`] metres).

use bevy::math::{IVec2, Vec3};

use crate::scene::cache::{Cached, ChunkCache, Key, Part, PieceKind, Sink};
use crate::scene::palette::{LAND_HIGH, LAND_LOW, WATER_DEEP, WATER_SHALLOW};
use crate::scene::streets::RoadBuffer;
use crate::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid};
use crate::sim::streets::StreetGraph;
use crate::sim::value::ValueContext;

pub use crate::scene::buildings::Detail;

/// Metres one patch spans on the ground (the model's unit).
pub use crate::sim::units::METRES_PER_PATCH;
/// Heights are drawn this much taller than true scale, so gentle terrain still reads.
pub const VERTICAL_EXAGGERATION: f32 = 1.5;

/// World height (units) of an elevation in metres.
pub fn world_height(metres: f32) -> f32 {
    metres / METRES_PER_PATCH * VERTICAL_EXAGGERATION
}

/// World height of the water surface at world point (x, z): a lake's or
/// river's own where the patch there holds one, else the sea's (`sea`, metres).
pub fn water_height_at(grid: &PatchGrid, x: f32, z: f32, sea: f32) -> f32 {
    let p = grid.clamp(IVec2::new(x.floor() as i32, z.floor() as i32));
    let i = grid.index(p);
    world_height(if grid.water[i] {
        grid.surface(i, sea)
    } else {
        sea
    })
}

/// Metres a storey stands (floor to floor).
pub const STOREY_M: f32 = 3.5;
/// Metres of the plinth a building stands on, below its first storey.
pub const PLINTH_M: f32 = 1.0;
/// World units of a storey ([`STOREY_M`], exaggerated as heights are).
pub const STOREY: f32 = STOREY_M * VERTICAL_EXAGGERATION / METRES_PER_PATCH;
/// World units of the plinth ([`PLINTH_M`]).
pub const PLINTH: f32 = PLINTH_M * VERTICAL_EXAGGERATION / METRES_PER_PATCH;

/// Height of a building block of `density` above its base, in world units:
/// its plinth and one storey ([`STOREY_M`]) per density step, so a village
/// of density 1-2 stays low and a downtown of density 20+ stands ten times
/// taller.
pub fn building_height(density: u16) -> f32 {
    PLINTH + STOREY * density as f32
}

/// Vertex and index buffers of one mesh, colours in linear RGBA.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Vertex normals.
    pub normals: Vec<[f32; 3]>,
    /// Vertex colours (linear RGBA).
    pub colors: Vec<[f32; 4]>,
    /// Triangle list indices.
    pub indices: Vec<u32>,
}

impl MeshData {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The normal of the triangle (a, c, b) as [`MeshData::quad`] winds it:
    /// the side it shows.
    fn facing(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
        (c - a).cross(b - a).normalize_or(Vec3::Y)
    }

    /// A planar quad shown on the side away from `inside` (a point within
    /// the solid it bounds): its winding and normal are turned to face out.
    pub(crate) fn quad_facing(&mut self, corners: [Vec3; 4], inside: Vec3, color: [f32; 4]) {
        let centroid = (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0;
        let n = Self::facing(corners[0], corners[1], corners[2]);
        if n.dot(centroid - inside) >= 0.0 {
            self.quad(corners, n, color);
        } else {
            let [a, b, c, d] = corners;
            self.quad([a, d, c, b], -n, color);
        }
    }

    /// A triangle shown on the side away from `inside`.
    pub(crate) fn tri_facing(&mut self, corners: [Vec3; 3], inside: Vec3, color: [f32; 4]) {
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let mut n = Self::facing(corners[0], corners[1], corners[2]);
        let [a, mut b, mut c] = corners;
        if n.dot(centroid - inside) < 0.0 {
            n = -n;
            std::mem::swap(&mut b, &mut c);
        }
        let base = self.positions.len() as u32;
        for p in [a, b, c] {
            self.positions.push(p.to_array());
            self.normals.push(n.to_array());
            self.colors.push(color);
        }
        self.indices.extend_from_slice(&[base, base + 2, base + 1]);
    }

    pub(crate) fn quad(&mut self, corners: [Vec3; 4], normal: Vec3, color: [f32; 4]) {
        let base = self.positions.len() as u32;
        for c in corners {
            self.positions.push(c.to_array());
            self.normals.push(normal.to_array());
            self.colors.push(color);
        }
        self.indices
            .extend_from_slice(&[base, base + 2, base + 1, base, base + 3, base + 2]);
    }

    /// An axis-aligned box without a bottom face.
    pub(crate) fn block(&mut self, min: Vec3, max: Vec3, color: [f32; 4], roof: [f32; 4]) {
        let (x0, y1, z0, x1, z1) = (min.x, max.y, min.z, max.x, max.z);
        let v = Vec3::new;
        self.quad(
            [v(x0, y1, z0), v(x1, y1, z0), v(x1, y1, z1), v(x0, y1, z1)],
            Vec3::Y,
            roof,
        );
        self.walls(min, max, min.y, max.y, color);
    }

    /// The four walls of the box `lo`..`hi` between heights `y0` and `y1`.
    pub(crate) fn walls(&mut self, lo: Vec3, hi: Vec3, y0: f32, y1: f32, color: [f32; 4]) {
        let (x0, z0, x1, z1) = (lo.x, lo.z, hi.x, hi.z);
        let v = Vec3::new;
        self.quad(
            [v(x0, y0, z1), v(x1, y0, z1), v(x1, y1, z1), v(x0, y1, z1)],
            Vec3::Z,
            color,
        );
        self.quad(
            [v(x1, y0, z0), v(x0, y0, z0), v(x0, y1, z0), v(x1, y1, z0)],
            -Vec3::Z,
            color,
        );
        self.quad(
            [v(x1, y0, z1), v(x1, y0, z0), v(x1, y1, z0), v(x1, y1, z1)],
            Vec3::X,
            color,
        );
        self.quad(
            [v(x0, y0, z0), v(x0, y0, z1), v(x0, y1, z1), v(x0, y1, z0)],
            -Vec3::X,
            color,
        );
    }
}

/// sRGB bytes to linear RGBA floats.
pub fn linear(c: [u8; 3]) -> [f32; 4] {
    let f = |v: u8| {
        let s = v as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    [f(c[0]), f(c[1]), f(c[2]), 1.0]
}

/// Ground height (world units) at patch corner `(cx, cy)`: the mean of the patches touching it.
pub fn corner_height(grid: &PatchGrid, cx: i32, cy: i32) -> f32 {
    let mut sum = 0.0;
    let mut n = 0;
    for (dx, dy) in [(-1, -1), (0, -1), (-1, 0), (0, 0)] {
        if let Some(i) = grid.try_index(IVec2::new(cx + dx, cy + dy)) {
            sum += grid.elevation[i];
            n += 1;
        }
    }
    world_height(sum / n.max(1) as f32)
}

/// The terrain surface, one vertex every `step` patch corners.
pub fn terrain_mesh(grid: &PatchGrid, relief: f32, water_level: f32, step: u32) -> MeshData {
    let size = IVec2::new(grid.width() as i32, grid.height() as i32);
    terrain_mesh_rect(grid, IVec2::ZERO, size, relief, water_level, step)
}

/// How far (world units) the skirts of a decimated terrain piece hang down,
/// hiding the gaps where it meets a finer neighbour.
const SKIRT_DEPTH: f32 = 1.5;

/// The terrain of the patches from `lo` to `hi` at `step`, with a skirt
/// hanging [`SKIRT_DEPTH`] down from each edge, so pieces of different
/// steps meet without visible gaps (the way tiled terrain is decimated).
pub fn terrain_piece(
    grid: &PatchGrid,
    lo: IVec2,
    hi: IVec2,
    relief: f32,
    water_level: f32,
    step: u32,
) -> MeshData {
    let mut mesh = terrain_mesh_rect(grid, lo, hi, relief, water_level, step);
    let s = step.max(1) as i32;
    let (span_x, span_y) = (hi.x - lo.x, hi.y - lo.y);
    let cols = (span_x / s + 1 + (span_x % s != 0) as i32) as usize;
    let rows = (span_y / s + 1 + (span_y % s != 0) as i32) as usize;
    let at = |r: usize, c: usize| r * cols + c;
    // The border, clockwise seen from above (x east, z south): top row, right column, bottom row, left column.
    let mut ring: Vec<usize> = (0..cols).map(|c| at(0, c)).collect();
    ring.extend((1..rows).map(|r| at(r, cols - 1)));
    ring.extend((0..cols - 1).rev().map(|c| at(rows - 1, c)));
    ring.extend((1..rows - 1).rev().map(|r| at(r, 0)));
    let centre = Vec3::new((lo.x + hi.x) as f32 / 2.0, 0.0, (lo.y + hi.y) as f32 / 2.0);
    for k in 0..ring.len() {
        let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
        let (pa, pb) = (Vec3::from(mesh.positions[a]), Vec3::from(mesh.positions[b]));
        if pa.x == pb.x && pa.z == pb.z {
            continue;
        }
        let (ca, cb) = (mesh.colors[a], mesh.colors[b]);
        let mid = (pa + pb) / 2.0;
        let out = Vec3::new(mid.x - centre.x, 0.0, mid.z - centre.z);
        let normal = if (pb - pa).x != 0.0 {
            Vec3::new(0.0, 0.0, out.z.signum())
        } else {
            Vec3::new(out.x.signum(), 0.0, 0.0)
        };
        let down = Vec3::new(0.0, SKIRT_DEPTH, 0.0);
        let base = mesh.positions.len() as u32;
        for (p, c) in [(pa, ca), (pb, cb), (pb - down, cb), (pa - down, ca)] {
            mesh.positions.push(p.to_array());
            mesh.normals.push(normal.to_array());
            mesh.colors.push(c);
        }
        // Wound to face outwards.
        let faces_out = (pb - pa).cross(-down).dot(normal) > 0.0;
        if faces_out {
            mesh.indices
                .extend_from_slice(&[base, base + 3, base + 2, base, base + 2, base + 1]);
        } else {
            mesh.indices
                .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    mesh
}

impl MeshData {
    /// The meshes `parts` one after another, in one allocation per buffer.
    pub fn concat<'a>(parts: impl Iterator<Item = &'a MeshData> + Clone) -> MeshData {
        let (v, i) = parts.clone().fold((0, 0), |(v, i), p| {
            (v + p.positions.len(), i + p.indices.len())
        });
        let mut mesh = MeshData {
            positions: Vec::with_capacity(v),
            normals: Vec::with_capacity(v),
            colors: Vec::with_capacity(v),
            indices: Vec::with_capacity(i),
        };
        for part in parts {
            mesh.append(part);
        }
        mesh
    }

    /// Appends `other`'s vertices and triangles.
    pub fn append(&mut self, other: &MeshData) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.colors.extend_from_slice(&other.colors);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }
}

/// The step (patch corners between vertices) of the terrain mesh the 3D
/// view draws over the whole map: at most 768 vertices a side.
pub fn view_terrain_step(grid: &PatchGrid) -> u32 {
    grid.width().max(grid.height()).div_ceil(768).max(1)
}

/// The terrain surface over the patches from `lo` to `hi` (exclusive), one
/// vertex every `step` patch corners, with the heights of the whole map, so
/// neighbouring pieces meet without a seam.
pub fn terrain_mesh_rect(
    grid: &PatchGrid,
    lo: IVec2,
    hi: IVec2,
    relief: f32,
    water_level: f32,
    step: u32,
) -> MeshData {
    let step = step.max(1) as i32;
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let (span_x, span_y) = (hi.x - lo.x, hi.y - lo.y);
    let cols = span_x / step + 1 + (span_x % step != 0) as i32;
    let rows = span_y / step + 1 + (span_y % step != 0) as i32;
    let coord = |k: i32, from: i32, to: i32| (from + k * step).min(to);
    let mut mesh = MeshData::default();
    let height_at = |x: i32, y: i32| corner_height(grid, x, y);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (coord(c, lo.x, hi.x), coord(r, lo.y, hi.y));
            let e = height_at(x, y);
            // Normal from central differences of neighbouring corners.
            let dx = height_at((x + step).min(w), y) - height_at((x - step).max(0), y);
            let dz = height_at(x, (y + step).min(h)) - height_at(x, (y - step).max(0));
            let normal = Vec3::new(-dx, 2.0 * step as f32, -dz).normalize();
            mesh.positions.push([x as f32, e, y as f32]);
            mesh.normals.push(normal.to_array());
            let metres = e / VERTICAL_EXAGGERATION * METRES_PER_PATCH;
            mesh.colors.push(ground_colour(metres, relief, water_level));
        }
    }
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            let i = (r * cols + c) as u32;
            let (a, b, d, e) = (i, i + 1, i + cols as u32, i + cols as u32 + 1);
            mesh.indices.extend_from_slice(&[a, d, b, b, d, e]);
        }
    }
    mesh
}

fn ground_colour(metres: f32, relief: f32, water_level: f32) -> [f32; 4] {
    let lerp = |a: [u8; 3], b: [u8; 3], t: f32| {
        let t = t.clamp(0.0, 1.0);
        [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * t) as u8)
    };
    if metres < water_level {
        linear(lerp(
            WATER_SHALLOW,
            WATER_DEEP,
            (water_level - metres) / (0.3 * relief.max(1e-3)),
        ))
    } else {
        linear(lerp(
            LAND_LOW,
            LAND_HIGH,
            (metres - water_level) / (relief - water_level).max(1e-3),
        ))
    }
}

/// How the scene is drawn, beyond the world itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// The level's tallest density (building colours scale by it).
    pub max_density: u16,
    /// The sea's level, metres.
    pub water_level: f32,
    /// The tick the city stands at: buildings weather with age (see
    /// [`crate::scene::buildings::weathering`]).
    pub now: u32,
    /// Building forms near the camera, plain blocks far.
    pub detail: Detail,
}

impl Look {
    /// Near detail: building forms.
    pub fn near(max_density: u16, water_level: f32, now: u32) -> Self {
        Self {
            max_density,
            water_level,
            now,
            detail: Detail::Near,
        }
    }

    /// The same look at `detail`.
    pub fn at(self, detail: Detail) -> Self {
        Self { detail, ..self }
    }
}

/// Roads and buildings of chunk `(cx, cy)`.
///
/// A plot belongs to the chunk holding its lowest corner, so each block is
/// drawn exactly once even when the plot straddles a chunk border.
pub fn chunk_mesh(
    grid: &PatchGrid,
    graph: &StreetGraph,
    chunk: (u32, u32),
    look: Look,
) -> MeshData {
    chunk_parts(grid, graph, chunk, look).merged()
}

/// A chunk's roads and buildings split by material, for exports that give
/// each road class and land use its own material: roads by class
/// (tertiary, primary), buildings by use (residential, commercial).
#[derive(Clone, Debug, Default)]
pub struct ChunkParts {
    /// Road surfaces: tertiary, then primary.
    pub roads: [MeshData; 2],
    /// Bridges' structure: the sides of decks and ramps, and piers.
    pub bridges: MeshData,
    /// Buildings (and open public land) by use: index `LandUse as usize - 1`
    /// (residential, commercial, industrial, park, civic, cemetery).
    pub buildings: [MeshData; BUILDING_USES],
    /// For each vertex of `buildings`, the plot id of the building it belongs to.
    pub building_plots: [Vec<u32>; BUILDING_USES],
}

impl ChunkParts {
    /// Every part in order: roads by class, bridges, buildings by use.
    pub fn meshes(&self) -> impl Iterator<Item = &MeshData> + Clone {
        self.roads
            .iter()
            .chain(std::iter::once(&self.bridges))
            .chain(&self.buildings)
    }

    /// Every part in one mesh: roads, bridges, then buildings by use.
    pub fn merged(&self) -> MeshData {
        MeshData::concat(self.meshes())
    }
}

/// The place of the bridges' part among a chunk's parts (after the two
/// road classes', before the buildings' by use; see [`ChunkParts::meshes`]).
pub const BRIDGES_PART: usize = 2;
/// The parts of a chunk: roads by class, bridges, buildings by use.
pub const PARTS: usize = BRIDGES_PART + 1 + BUILDING_USES;

/// A chunk's parts merged into one mesh (as [`ChunkParts::merged`]), as the
/// view draws it, with where each part starts in it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChunkMesh {
    /// The parts one after another: roads by class, bridges, buildings by use.
    pub mesh: MeshData,
    /// The first vertex of each part, and the vertex count at the end.
    pub vertex_starts: [usize; PARTS + 1],
    /// The first index of each part, and the index count at the end.
    pub index_starts: [usize; PARTS + 1],
}

impl ChunkMesh {
    /// The vertices of part `k` (in [`ChunkMesh::mesh`]'s order).
    pub fn part_vertices(&self, k: usize) -> std::ops::Range<usize> {
        self.vertex_starts[k]..self.vertex_starts[k + 1]
    }

    /// The mesh with the buildings left out: its roads and bridges.
    pub fn without_buildings(mut self) -> MeshData {
        let first = BRIDGES_PART + 1;
        let (v, i) = (self.vertex_starts[first], self.index_starts[first]);
        self.mesh.positions.truncate(v);
        self.mesh.normals.truncate(v);
        self.mesh.colors.truncate(v);
        self.mesh.indices.truncate(i);
        self.mesh
    }
}

/// Uses that [`ChunkParts::buildings`] draws: every use but empty land.
pub const BUILDING_USES: usize = crate::sim::grid::LAND_USES - 1;

/// The geometry of [`chunk_mesh`], split by material ([`ChunkParts`]).
pub fn chunk_parts(
    grid: &PatchGrid,
    graph: &StreetGraph,
    chunk: (u32, u32),
    look: Look,
) -> ChunkParts {
    let (lo, hi) = chunk_rect(grid, chunk);
    rect_parts(grid, graph, lo, hi, look)
}

/// The patches of chunk `chunk`: lowest corner and the corner past it.
pub fn chunk_rect(grid: &PatchGrid, chunk: (u32, u32)) -> (IVec2, IVec2) {
    let lo = IVec2::new((chunk.0 * CHUNK_SIDE) as i32, (chunk.1 * CHUNK_SIDE) as i32);
    let hi = (lo + IVec2::splat(CHUNK_SIDE as i32))
        .min(IVec2::new(grid.width() as i32, grid.height() as i32));
    (lo, hi)
}

/// The street ribbons and junctions the patches from `lo` to `hi`
/// (exclusive) own (an edge's ribbon belongs to the patches of its first
/// node) and the buildings whose plot's lowest corner lies there, split by
/// material.
pub fn rect_parts(
    grid: &PatchGrid,
    graph: &StreetGraph,
    lo: IVec2,
    hi: IVec2,
    look: Look,
) -> ChunkParts {
    let mut parts = ChunkParts::default();
    draw_parts(
        grid,
        graph,
        &Plan::new(grid, graph, lo, hi),
        look,
        &mut parts,
    );
    parts
}

/// [`rect_parts`] at both levels of detail, near then far, each merged
/// ([`ChunkParts::merged`]), and the trees ([`crate::scene::streets::trees`]),
/// through `cache`, as the view draws a chunk: only the pieces whose key
/// changed are drawn again, the rest come from the last rebuild; the trees
/// are placed again only when what they stand on changed; the road buffer
/// and the chunk's footprints are found once for all.
pub fn rect_lods_cached(
    grid: &PatchGrid,
    graph: &StreetGraph,
    lo: IVec2,
    hi: IVec2,
    look: Look,
    cache: &mut ChunkCache,
) -> ChunkBuild {
    let plan = Plan::new(grid, graph, lo, hi);
    let [near, far] = &mut cache.lods;
    let lods = [(Detail::Near, near), (Detail::Far, far)].map(|(detail, cache)| {
        let mut sink = Cached::new(cache);
        draw_parts(grid, graph, &plan, look.at(detail), &mut sink);
        sink.finish()
    });
    // The plan's buffer holds every piece the trees' own would: cut to
    // those, so a street changed farther out leaves the trees be.
    let buffer = crate::scene::streets::trees_buffer(&plan.buffer, lo, hi);
    let key = crate::scene::streets::trees_key(grid, graph, lo, hi, &buffer);
    let trees_changed = cache.trees.as_ref().is_none_or(|(k, _)| *k != key);
    if trees_changed {
        let trees = crate::scene::streets::trees_clear_of(grid, graph, lo, hi, &buffer);
        cache.trees = Some((key, trees));
    }
    ChunkBuild {
        lods,
        trees_changed,
    }
}

/// A chunk drawn by [`rect_lods_cached`].
#[derive(Clone, Debug)]
pub struct ChunkBuild {
    /// The near and the far mesh.
    pub lods: [ChunkMesh; 2],
    /// Whether the trees were placed again (else they are as they were; the
    /// cache holds them either way).
    pub trees_changed: bool,
}

/// What the patches from `lo` to `hi` draw, found once for both levels
/// of detail: the ribbons and junctions they own, and their buildings and
/// open ground in scan order, each building with its footprint.
struct Plan {
    streets: (Vec<u32>, Vec<crate::sim::streets::VertexKey>),
    sites: Vec<Site>,
    buffer: RoadBuffer,
}

/// A patch that draws something.
enum Site {
    /// Open ground (a park's) on patch `i` at `p`.
    Ground { i: usize, p: IVec2 },
    /// A cemetery's patch `i` at `p`, its stones kept clear of `near`: the
    /// road buffer's pieces that reach the patch.
    Cemetery {
        i: usize,
        p: IVec2,
        near: RoadBuffer,
    },
    /// The building whose plot's first patch is `i`, on the plot's
    /// rectangle (`min`, `size`) and its footprint.
    Building {
        i: usize,
        min: IVec2,
        size: IVec2,
        footprint: (bevy::math::Vec2, bevy::math::Vec2),
    },
    /// A plot's first patch with too little room left for a building.
    Dropped,
}

impl Plan {
    fn new(grid: &PatchGrid, graph: &StreetGraph, lo: IVec2, hi: IVec2) -> Self {
        // Buildings keep clear of every ribbon near them (a plot reaches at
        // most PLOT_REACH patches past its chunk).
        let reach = IVec2::splat(crate::scene::streets::PLOT_REACH);
        let buffer = RoadBuffer::near(graph, grid, lo - reach, hi + reach);
        let index = buffer.index();
        let mut sites = Vec::new();
        for y in lo.y..hi.y {
            for x in lo.x..hi.x {
                let p = IVec2::new(x, y);
                let i = grid.index(p);
                if grid.is_road(i) || grid.land_use[i] == LandUse::Empty {
                    continue;
                }
                if grid.land_use[i] == LandUse::Cemetery {
                    let (l, h) = (p.as_vec2(), (p + IVec2::ONE).as_vec2());
                    let near = index.around(l, h, 0.0);
                    sites.push(Site::Cemetery { i, p, near });
                } else if grid.land_use[i].is_open() {
                    sites.push(Site::Ground { i, p });
                } else if let Some(plot) = grid.plot_at(i)
                    && plot.first_patch() == p
                {
                    let (min, size) = plot.rect_of_building();
                    // The pieces that reach the plot: the footprint (inside
                    // it) is clipped among them.
                    let (l, h) = (min.as_vec2(), (min + size).as_vec2());
                    let near = index.around(l, h, crate::scene::streets::BUFFER_MARGIN);
                    sites.push(
                        match crate::scene::buildings::footprint(plot.land_use, min, size, &near) {
                            Some(footprint) => Site::Building {
                                i,
                                min,
                                size,
                                footprint,
                            },
                            None => Site::Dropped,
                        },
                    );
                }
            }
        }
        Self {
            streets: crate::scene::streets::street_plan(graph, grid, lo, hi),
            sites,
            buffer,
        }
    }
}

fn draw_parts(
    grid: &PatchGrid,
    graph: &StreetGraph,
    plan: &Plan,
    look: Look,
    sink: &mut impl Sink,
) {
    crate::scene::streets::draw_streets(grid, graph, &plan.streets, look, sink);
    for site in &plan.sites {
        let i = match *site {
            Site::Ground { i, .. } | Site::Cemetery { i, .. } | Site::Building { i, .. } => i,
            Site::Dropped => continue,
        };
        let kind = grid.land_use[i];
        let part = Part::Building(kind as usize - 1, grid.plot_id[i]);
        match *site {
            // A cemetery's stones keep clear of the road buffer: its
            // key holds the pieces of the buffer that reach the patch.
            Site::Cemetery { p, ref near, .. } => {
                // Far away no stones are drawn: the buffer does not matter.
                let stones = if look.detail == Detail::Near {
                    near.capsules.as_slice()
                } else {
                    &[]
                };
                let key = stones
                    .iter()
                    .fold(
                        Key::new().u32(kind as u32).u32(look.detail as u32),
                        Key::capsule,
                    )
                    .finish();
                sink.piece((PieceKind::Ground, i as u64), key, part, |mesh, _| {
                    crate::scene::buildings::draw_open(mesh, grid, p, look.detail, near)
                });
            }
            Site::Ground { p, .. } => {
                let key = Key::new().u32(kind as u32).u32(look.detail as u32).finish();
                sink.piece((PieceKind::Ground, i as u64), key, part, |mesh, _| {
                    crate::scene::buildings::draw_open(mesh, grid, p, look.detail, &plan.buffer)
                });
            }
            Site::Building {
                min,
                size,
                footprint,
                ..
            } => {
                let key = crate::scene::buildings::key(grid, i, min, size, footprint, look);
                sink.piece((PieceKind::Building, i as u64), key, part, |mesh, _| {
                    crate::scene::buildings::draw(mesh, grid, i, min, size, footprint, look)
                });
            }
            Site::Dropped => {}
        }
    }
}

/// Water standing above the sea (lakes and rivers at their own heights)
/// over the patches from `lo` to `hi`: a flat quad per run of such patches
/// along a row, at its surface, reaching half a patch under the banks so
/// no gap shows at the shore. Empty where all water is the sea (the view
/// draws the sea as one plane at `water_level`).
pub fn lake_mesh(grid: &PatchGrid, lo: IVec2, hi: IVec2, water_level: f32) -> MeshData {
    let mut mesh = MeshData::default();
    if grid.water_surface.is_empty() {
        return mesh;
    }
    let above = |i: usize| grid.water[i] && grid.water_surface[i] > water_level + 0.01;
    let white = [1.0, 1.0, 1.0, 1.0];
    for y in lo.y..hi.y {
        let mut x = lo.x;
        while x < hi.x {
            let i = grid.index(IVec2::new(x, y));
            if !above(i) {
                x += 1;
                continue;
            }
            let level = grid.water_surface[i];
            let start = x;
            while x < hi.x {
                let j = grid.index(IVec2::new(x, y));
                if !above(j) || grid.water_surface[j] != level {
                    break;
                }
                x += 1;
            }
            let h = world_height(level) + 0.02;
            let (x0, x1) = (start as f32 - 0.5, x as f32 + 0.5);
            let (z0, z1) = (y as f32 - 0.5, y as f32 + 1.5);
            mesh.quad(
                [
                    Vec3::new(x0, h, z0),
                    Vec3::new(x1, h, z0),
                    Vec3::new(x1, h, z1),
                    Vec3::new(x0, h, z1),
                ],
                Vec3::Y,
                white,
            );
        }
    }
    mesh
}

/// Every chunk's geometry, for the benchmark and the first build of a view.
pub fn all_chunks(
    grid: &PatchGrid,
    graph: &StreetGraph,
    look: Look,
) -> Vec<((u32, u32), MeshData)> {
    let (cw, ch) = grid.chunk_counts();
    (0..ch)
        .flat_map(|cy| (0..cw).map(move |cx| (cx, cy)))
        .map(|c| (c, chunk_mesh(grid, graph, c, look)))
        .collect()
}

/// What the terrain is coloured by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Overlay {
    /// Natural ground colours.
    #[default]
    None,
    /// Land value of each patch (low dark blue to high yellow).
    LandValue,
    /// Distance to the nearest road (near green to far red).
    RoadDistance,
    /// Building density (none dark to dense white).
    Density,
    /// Elevation (low dark to high light), water blue.
    Elevation,
    /// Painted zones, no-build, road-style regions and honey.
    Zones,
    /// Every land use in its one colour (the legend's), open land grey.
    LandUses,
    /// What the land offers works: where industrial developers look.
    IndustryValue,
    /// Walk to the nearest park along the streets.
    ParkWalk,
    /// Walk to the nearest school along the streets.
    SchoolWalk,
    /// Age of each building (ticks since it was built or last replaced by
    /// one of another form), in bins of 1,000 ticks.
    Age,
    /// The lots: each lot in a colour of its own (vacant lots pale),
    /// roads dark, land in no lot grey.
    Lots,
}

impl Overlay {
    /// Every overlay, in menu order.
    pub const ALL: [Overlay; 12] = [
        Overlay::None,
        Overlay::LandValue,
        Overlay::RoadDistance,
        Overlay::Density,
        Overlay::Elevation,
        Overlay::Zones,
        Overlay::LandUses,
        Overlay::IndustryValue,
        Overlay::ParkWalk,
        Overlay::SchoolWalk,
        Overlay::Age,
        Overlay::Lots,
    ];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            Overlay::None => "None",
            Overlay::LandValue => "Land value",
            Overlay::RoadDistance => "Road distance",
            Overlay::Density => "Density",
            Overlay::Elevation => "Elevation",
            Overlay::Zones => "Painted zones",
            Overlay::LandUses => "Land uses",
            Overlay::IndustryValue => "Value to industry",
            Overlay::ParkWalk => "Walk to a park",
            Overlay::SchoolWalk => "Walk to a school",
            Overlay::Age => "Building age",
            Overlay::Lots => "Lots",
        }
    }

    /// Legend entries: (sRGB colour, meaning).
    pub fn legend(self) -> Vec<([u8; 3], String)> {
        match self {
            // The city's own palette: buildings and public land by use.
            Overlay::None => crate::sim::grid::LandUse::ALL[1..]
                .iter()
                .map(|k| (crate::scene::palette::use_colour(*k), k.name().into()))
                .chain([
                    (crate::scene::palette::ROAD, "street".into()),
                    (crate::scene::palette::PRIMARY_ROAD, "primary road".into()),
                ])
                .collect(),
            Overlay::LandValue => ramp_legend(
                VALUE_RAMP,
                "low value now (of what stands; on open land, of the best new building)",
                "high value now",
            ),
            Overlay::RoadDistance => ramp_legend(DISTANCE_RAMP, "on a road", "16+ patches away"),
            Overlay::Density => ramp_legend(DENSITY_RAMP, "empty", "densest"),
            Overlay::Elevation => ramp_legend(ELEVATION_RAMP, "lowest land", "highest land"),
            Overlay::Zones => vec![
                (ZONE_RESIDENTIAL, "residential zone".into()),
                (ZONE_COMMERCIAL, "commercial zone".into()),
                (ZONE_NO_BUILD, "no-build".into()),
                (
                    zone_colour(crate::sim::grid::Zone::Industrial),
                    "industrial zone".into(),
                ),
                (
                    zone_colour(crate::sim::grid::Zone::Park),
                    "park zone".into(),
                ),
                (
                    zone_colour(crate::sim::grid::Zone::Civic),
                    "civic zone".into(),
                ),
                (
                    zone_colour(crate::sim::grid::Zone::Cemetery),
                    "cemetery zone".into(),
                ),
                (ZONE_GRID, "road-style region".into()),
                (HONEY_RESIDENTIAL, "honey for residential".into()),
                (HONEY_COMMERCIAL, "honey for commercial".into()),
            ],
            Overlay::LandUses => {
                let mut v: Vec<([u8; 3], String)> = crate::sim::grid::LandUse::ALL[1..]
                    .iter()
                    .map(|k| (crate::scene::palette::use_colour(*k), k.name().into()))
                    .collect();
                v.push((OPEN_LAND, "open land".into()));
                v.push((crate::scene::palette::ROAD, "road".into()));
                v
            }
            Overlay::IndustryValue => ramp_legend(
                VALUE_RAMP,
                "poor for works (steep, near homes, central)",
                "good for works (flat, by a primary and water, away from homes)",
            ),
            Overlay::Age => {
                let mut v =
                    ramp_legend(AGE_RAMP, "new (under 1,000 ticks)", "6,000 ticks or older");
                v.push((OPEN_LAND, "no building".into()));
                v
            }
            Overlay::Lots => vec![
                (LOT_SAMPLE, "a lot built on (each its own colour)".into()),
                (VACANT_LOT, "a vacant lot (paler)".into()),
                (
                    OPEN_LAND,
                    "land in no lot (open country, backland, public land)".into(),
                ),
                (LOT_ROAD, "road".into()),
            ],
            Overlay::ParkWalk | Overlay::SchoolWalk => {
                let mut v = ramp_legend(WALK_RAMP, "beside it", "at the walking limit");
                v.push((
                    OPEN_LAND,
                    "beyond the walking limit, or off the streets".into(),
                ));
                v
            }
        }
    }
}

const AGE_RAMP: [[u8; 3]; 3] = [[255, 236, 150], [214, 110, 60], [70, 40, 60]];
/// Ticks of age at the old end of [`AGE_RAMP`].
const AGE_SPAN: u32 = 6000;
const LOT_SAMPLE: [u8; 3] = [190, 120, 160];
const VACANT_LOT: [u8; 3] = [214, 210, 190];
const LOT_ROAD: [u8; 3] = [50, 50, 56];
const WALK_RAMP: [[u8; 3]; 3] = [[40, 170, 60], [230, 210, 60], [200, 60, 40]];
const OPEN_LAND: [u8; 3] = [150, 150, 140];
const VALUE_RAMP: [[u8; 3]; 3] = [[20, 30, 90], [40, 160, 130], [250, 230, 60]];
const DISTANCE_RAMP: [[u8; 3]; 3] = [[40, 170, 60], [230, 210, 60], [200, 50, 40]];
const DENSITY_RAMP: [[u8; 3]; 3] = [[30, 30, 40], [200, 90, 40], [255, 250, 240]];
const ELEVATION_RAMP: [[u8; 3]; 3] = [[40, 60, 30], [140, 150, 90], [245, 245, 235]];
/// The colour a painted zone for a public use or industry is shown in:
/// its use's colour, lightened.
fn zone_colour(zone: crate::sim::grid::Zone) -> [u8; 3] {
    use crate::sim::grid::{LandUse, Zone};
    let kind = LandUse::ALL
        .into_iter()
        .find(|k| Zone::for_use(*k) == Some(zone))
        .unwrap_or(LandUse::Empty);
    crate::scene::palette::lerp(
        crate::scene::palette::use_colour(kind),
        [255, 255, 255],
        0.35,
    )
}

const ZONE_RESIDENTIAL: [u8; 3] = [230, 120, 120];
const ZONE_COMMERCIAL: [u8; 3] = [110, 140, 240];
const ZONE_NO_BUILD: [u8; 3] = [60, 60, 60];
const ZONE_GRID: [u8; 3] = [200, 200, 120];
const HONEY_RESIDENTIAL: [u8; 3] = [255, 170, 40];
const HONEY_COMMERCIAL: [u8; 3] = [60, 220, 230];

fn ramp_legend(ramp: [[u8; 3]; 3], low: &str, high: &str) -> Vec<([u8; 3], String)> {
    vec![
        (ramp[0], low.into()),
        (ramp[1], String::new()),
        (ramp[2], high.into()),
    ]
}

fn ramp(colours: [[u8; 3]; 3], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (a, b, u) = if t < 1.0 {
        (colours[0], colours[1], t)
    } else {
        (colours[1], colours[2], t - 1.0)
    };
    [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * u) as u8)
}

/// Colour of patch `i` under `overlay` (sRGB) at tick `now`, or `None`
/// for the natural ground colour. Land value is computed now, for this patch.
pub fn overlay_colour(ctx: &ValueContext, overlay: Overlay, i: usize, now: u32) -> Option<[u8; 3]> {
    let (grid, relief, max_density) = (ctx.grid, ctx.layout.colour_top(), ctx.params.max_density);
    let water = [38, 78, 140];
    Some(match overlay {
        Overlay::None => return None,
        _ if grid.water[i] && overlay != Overlay::Zones => water,
        Overlay::LandValue => ramp(VALUE_RAMP, (ctx.current_value(i) / 2.5).max(0.0)),
        Overlay::RoadDistance => ramp(DISTANCE_RAMP, grid.road_distance[i].min(16) as f32 / 16.0),
        Overlay::Density => ramp(
            DENSITY_RAMP,
            grid.density[i] as f32 / max_density.max(1) as f32,
        ),
        Overlay::Elevation => ramp(
            ELEVATION_RAMP,
            (grid.elevation[i] - ctx.layout.datum) / (relief - ctx.layout.datum).max(1e-3),
        ),
        Overlay::LandUses => match (grid.road[i], grid.land_use[i]) {
            (crate::sim::grid::RoadClass::None, LandUse::Empty) => OPEN_LAND,
            (crate::sim::grid::RoadClass::None, kind) => crate::scene::palette::use_colour(kind),
            _ => crate::scene::palette::ROAD,
        },
        Overlay::IndustryValue => ramp(VALUE_RAMP, ((ctx.industrial_land(i) + 3.0) / 5.0).max(0.0)),
        Overlay::Age => match grid.plot_at(i) {
            Some(plot) if !grid.is_road(i) && !plot.land_use.is_open() => {
                let bin = now.saturating_sub(plot.rebuilt) / 1000 * 1000;
                ramp(AGE_RAMP, bin as f32 / AGE_SPAN as f32)
            }
            _ if grid.is_road(i) => crate::scene::palette::ROAD,
            _ => OPEN_LAND,
        },
        Overlay::Lots => match grid.lot_id[i] {
            _ if grid.is_road(i) => LOT_ROAD,
            0 => OPEN_LAND,
            id => {
                // A colour per lot from its id: neighbours rarely match.
                let mut h = crate::sim::grid::Fnv64::new();
                h.write_u32(id);
                let v = h.finish();
                let c = [0, 1, 2].map(|k| 90 + ((v >> (k * 8)) & 0x7f) as u8);
                if grid.plot_id[i] == 0 {
                    crate::scene::palette::lerp(c, [235, 232, 220], 0.7)
                } else {
                    c
                }
            }
        },
        Overlay::ParkWalk | Overlay::SchoolWalk => {
            let service = if overlay == Overlay::ParkWalk {
                crate::sim::services::Service::Park
            } else {
                crate::sim::services::Service::School
            };
            let steps = if service == crate::sim::services::Service::Park {
                &grid.park_walk.steps
            } else {
                &grid.school_walk.steps
            };
            let limit = service.cap(ctx.params) as f32 * crate::sim::units::METRES_PER_PATCH;
            match crate::sim::services::walk_from(grid, steps, grid.position(i), ctx.params) {
                Some(m) if m <= limit => ramp(WALK_RAMP, m / limit),
                _ => OPEN_LAND,
            }
        }
        Overlay::Zones => {
            let base = match grid.zone[i] {
                crate::sim::grid::Zone::Residential => ZONE_RESIDENTIAL,
                crate::sim::grid::Zone::Commercial => ZONE_COMMERCIAL,
                crate::sim::grid::Zone::NoBuild => ZONE_NO_BUILD,
                zone @ (crate::sim::grid::Zone::Industrial
                | crate::sim::grid::Zone::Park
                | crate::sim::grid::Zone::Civic
                | crate::sim::grid::Zone::Cemetery) => zone_colour(zone),
                crate::sim::grid::Zone::Unzoned if grid.road_style[i] != 0 => ZONE_GRID,
                crate::sim::grid::Zone::Unzoned if grid.water[i] => water,
                crate::sim::grid::Zone::Unzoned => [120, 150, 100],
            };
            let (hr, hc) = (grid.honey[0][i], grid.honey[1][i]);
            let (tint, amount) = if hr >= hc {
                (HONEY_RESIDENTIAL, hr)
            } else {
                (HONEY_COMMERCIAL, hc)
            };
            let t = amount as f32 / 255.0 * 0.8;
            [0, 1, 2].map(|k| (base[k] as f32 + (tint[k] as f32 - base[k] as f32) * t) as u8)
        }
    })
}

/// Vertex colours of [`terrain_mesh`] (same `step`) under an overlay at tick `now`.
pub fn terrain_colours(ctx: &ValueContext, overlay: Overlay, step: u32, now: u32) -> Vec<[f32; 4]> {
    let (grid, relief, water_level) =
        (ctx.grid, ctx.layout.colour_top(), ctx.layout.colour_floor());
    let step = step.max(1) as i32;
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let cols = w / step + 1 + (w % step != 0) as i32;
    let rows = h / step + 1 + (h % step != 0) as i32;
    let mut out = Vec::with_capacity((cols * rows) as usize);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = ((c * step).min(w), (r * step).min(h));
            let i = grid.index(IVec2::new(x.min(w - 1), y.min(h - 1)));
            out.push(match overlay_colour(ctx, overlay, i, now) {
                Some(rgb) => linear(rgb),
                None => {
                    let metres =
                        corner_height(grid, x, y) / VERTICAL_EXAGGERATION * METRES_PER_PATCH;
                    ground_colour(metres, relief, water_level)
                }
            });
        }
    }
    out
}
