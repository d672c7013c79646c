//! The pieces of a chunk's meshes kept between rebuilds, so a dirty chunk
//! redraws only what changed in it.
//!
//! A chunk's roads and buildings are drawn piece by piece: each street
//! ribbon, junction and building is one piece, named by what it is (an
//! edge's ends, a node's place, a plot's first patch) and keyed by a hash
//! of everything its geometry depends on (the ribbon's drawn line and
//! class; a building's use, storeys, footprint, form and weathering). A
//! rebuild draws a piece again only when its key changed, and appends the
//! kept vertex data of the rest in the same order, so a cached rebuild is
//! the same mesh, vertex for vertex, as a cold one (a test checks it).
//! The terrain and water do not change within a city's life; a new city
//! starts with an empty cache.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use bevy::math::Vec2;

use crate::scene::geometry::{BRIDGES_PART, ChunkMesh, ChunkParts, MeshData, PARTS};
use crate::scene::streets::Tree;
use crate::sim::grid::Fnv64;

/// What a piece is, for its name in the cache.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PieceKind {
    /// A street ribbon (named by its edge's two ends).
    Ribbon,
    /// A junction (named by its node).
    Junction,
    /// A building (named by its plot's first patch).
    Building,
    /// A patch of open ground (named by the patch).
    Ground,
}

/// The vertex data of one piece: what it adds to its main mesh (a road
/// class's surface, a use's buildings) and to the bridges' structure.
#[derive(Clone, Debug, Default)]
struct Piece {
    main: MeshData,
    structure: MeshData,
}

/// A piece's name: what it is and which (see [`PieceKind`]).
pub(crate) type Name = (PieceKind, u64);

/// Hashes a piece's name by one multiply (its number is most often a hash
/// already), much cheaper than the standard library's keyed hash; the
/// cache needs no defence against chosen keys.
#[derive(Default)]
struct NameHasher(u64);

impl Hasher for NameHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_isize(&mut self, v: isize) {
        self.write_u64(v as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// Pieces by name: (key, vertex data).
type Pieces = HashMap<Name, (u64, Piece), BuildHasherDefault<NameHasher>>;

/// The mesh of a chunk's parts a piece draws into (its structure, the
/// sides and piers of a bridge, always goes to the bridges' part).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Part {
    /// A road class's surface: 0 tertiary, 1 primary.
    Road(usize),
    /// A use's buildings (`LandUse as usize - 1`), and the plot the piece
    /// belongs to.
    Building(usize, u32),
}

impl Part {
    /// The part's place in [`ChunkParts`]'s order.
    fn index(self) -> usize {
        match self {
            Part::Road(k) => k,
            Part::Building(k, _) => BRIDGES_PART + 1 + k,
        }
    }
}

/// The kept pieces of one chunk at one level of detail.
#[derive(Clone, Debug, Default)]
pub struct PieceCache {
    /// Pieces of the last rebuild: name → (key, vertex data).
    kept: Pieces,
    /// Pieces of the rebuild under way.
    next: Pieces,
    /// The pieces of the rebuild under way in the order they came: each
    /// one's part (its index) and whether it has structure.
    order: Vec<(u8, bool, Name)>,
    /// Pieces the last rebuild reused.
    pub hits: usize,
    /// Pieces the last rebuild drew.
    pub misses: usize,
}

impl PieceCache {
    /// Pieces kept.
    pub fn len(&self) -> usize {
        self.kept.len()
    }

    /// Whether nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.kept.is_empty()
    }
}

/// What the view keeps of one chunk between rebuilds: its pieces at both
/// levels of detail (near, far) and its trees.
#[derive(Clone, Debug, Default)]
pub struct ChunkCache {
    /// The pieces of the near and the far mesh.
    pub lods: [PieceCache; 2],
    /// The chunk's trees, under a hash of what their placement read.
    pub(crate) trees: Option<(u64, Vec<Tree>)>,
}

impl ChunkCache {
    /// The chunk's trees as last placed.
    pub fn trees(&self) -> &[Tree] {
        self.trees.as_ref().map_or(&[], |(_, t)| t.as_slice())
    }

    /// Whether nothing is kept (no pieces, no trees).
    pub fn is_empty(&self) -> bool {
        self.lods.iter().all(PieceCache::is_empty) && self.trees().is_empty()
    }
}

/// Where the pieces of a chunk go as they are drawn: straight into its
/// parts ([`ChunkParts`]), or through a [`PieceCache`] ([`Cached`]).
pub(crate) trait Sink {
    /// Adds the piece `name`, whose geometry is a function of `key`, to
    /// part `main` (and its structure to the bridges): `draw` draws it
    /// (into the main mesh and the structure) unless it is kept.
    fn piece(
        &mut self,
        name: Name,
        key: u64,
        main: Part,
        draw: impl FnOnce(&mut MeshData, &mut MeshData),
    );
}

impl Sink for ChunkParts {
    fn piece(
        &mut self,
        _name: Name,
        _key: u64,
        main: Part,
        draw: impl FnOnce(&mut MeshData, &mut MeshData),
    ) {
        match main {
            Part::Road(k) => draw(&mut self.roads[k], &mut self.bridges),
            Part::Building(k, plot) => {
                let before = self.buildings[k].positions.len();
                draw(&mut self.buildings[k], &mut self.bridges);
                let added = self.buildings[k].positions.len() - before;
                self.building_plots[k].extend(std::iter::repeat_n(plot, added));
            }
        }
    }
}

/// Draws pieces through a cache: a piece whose key is unchanged is
/// taken from the last rebuild, and the chunk's mesh is assembled once,
/// at the end, straight from the pieces.
pub(crate) struct Cached<'c> {
    cache: &'c mut PieceCache,
}

impl<'c> Cached<'c> {
    /// Starts a rebuild through `cache`.
    pub(crate) fn new(cache: &'c mut PieceCache) -> Self {
        cache.next.clear();
        cache.order.clear();
        cache.hits = 0;
        cache.misses = 0;
        Self { cache }
    }

    /// Ends the rebuild: the chunk's parts merged in their order (each part
    /// its pieces in the order they came), the vertex data copied once; the
    /// pieces not drawn this time are dropped.
    pub(crate) fn finish(self) -> ChunkMesh {
        let cache = self.cache;
        // The maps trade places, keeping their room for the next rebuild.
        std::mem::swap(&mut cache.kept, &mut cache.next);
        cache.next.clear();
        let pieces = &cache.kept;
        let piece = |name: &Name| &pieces[name].1;
        let mut vertices = [0; PARTS];
        let mut indices = [0; PARTS];
        for (part, structure, name) in &cache.order {
            let p = piece(name);
            vertices[*part as usize] += p.main.positions.len();
            indices[*part as usize] += p.main.indices.len();
            if *structure {
                vertices[BRIDGES_PART] += p.structure.positions.len();
                indices[BRIDGES_PART] += p.structure.indices.len();
            }
        }
        let mut out = ChunkMesh::default();
        for k in 0..PARTS {
            out.vertex_starts[k + 1] = out.vertex_starts[k] + vertices[k];
            out.index_starts[k + 1] = out.index_starts[k] + indices[k];
        }
        let mesh = &mut out.mesh;
        let (v, i) = (out.vertex_starts[PARTS], out.index_starts[PARTS]);
        mesh.positions.reserve_exact(v);
        mesh.normals.reserve_exact(v);
        mesh.colors.reserve_exact(v);
        mesh.indices.reserve_exact(i);
        // As a straight draw fills them: a piece's main mesh, then (on the
        // bridges' part) its structure.
        for k in 0..PARTS {
            for (part, structure, name) in &cache.order {
                if *part as usize == k {
                    mesh.append(&piece(name).main);
                }
                if k == BRIDGES_PART && *structure {
                    mesh.append(&piece(name).structure);
                }
            }
        }
        out
    }
}

impl Sink for Cached<'_> {
    fn piece(
        &mut self,
        name: Name,
        key: u64,
        main: Part,
        draw: impl FnOnce(&mut MeshData, &mut MeshData),
    ) {
        let cache = &mut *self.cache;
        // Two pieces of one name in a rebuild (two ribbons along the same
        // line) take the next names in turn, the same each time.
        let mut name = name;
        while cache.next.contains_key(&name) {
            name.1 = name.1.wrapping_mul(0x0000_0100_0000_01b3) ^ 1;
        }
        let piece = match cache.kept.remove(&name) {
            Some((k, piece)) if k == key => {
                cache.hits += 1;
                piece
            }
            _ => {
                let mut piece = Piece::default();
                draw(&mut piece.main, &mut piece.structure);
                cache.misses += 1;
                piece
            }
        };
        let structure =
            !piece.structure.positions.is_empty() || !piece.structure.indices.is_empty();
        cache.order.push((main.index() as u8, structure, name));
        cache.next.insert(name, (key, piece));
    }
}

/// A key from the bits of some numbers (an FNV-1a hash).
pub(crate) struct Key(Fnv64);

impl Key {
    /// An empty key.
    pub(crate) fn new() -> Self {
        Self(Fnv64::new())
    }

    /// Adds a number.
    pub(crate) fn u32(mut self, v: u32) -> Self {
        self.0.write_u32(v);
        self
    }

    /// Adds a float by its bits.
    pub(crate) fn f32(self, v: f32) -> Self {
        self.u32(v.to_bits())
    }

    /// Adds a piece of a road buffer: its ends and radius.
    pub(crate) fn capsule(self, &(a, b, r): &(Vec2, Vec2, f32)) -> Self {
        self.f32(a.x).f32(a.y).f32(b.x).f32(b.y).f32(r)
    }

    /// The key.
    pub(crate) fn finish(self) -> u64 {
        self.0.finish()
    }
}
