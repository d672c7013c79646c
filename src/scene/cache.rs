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

use crate::scene::geometry::MeshData;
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
type Name = (PieceKind, u64);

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

/// The kept pieces of one chunk at one level of detail.
#[derive(Clone, Debug, Default)]
pub struct PieceCache {
    /// Pieces of the last rebuild: name → (key, vertex data).
    kept: Pieces,
    /// Pieces of the rebuild under way.
    next: Pieces,
    /// The sizes (vertices, indices) of the parts the last rebuild made, so
    /// the next reserves them at once.
    sizes: Vec<(usize, usize)>,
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

/// Draws pieces into their meshes, through a cache or straight.
pub(crate) struct Drawer<'c> {
    cache: Option<&'c mut PieceCache>,
}

impl<'c> Drawer<'c> {
    /// A drawer that keeps its pieces in `cache`, or draws straight into the
    /// meshes without one.
    pub(crate) fn new(mut cache: Option<&'c mut PieceCache>) -> Self {
        if let Some(c) = cache.as_deref_mut() {
            c.next.clear();
            c.hits = 0;
            c.misses = 0;
        }
        Self { cache }
    }

    /// Adds the piece `name` whose geometry is a function of `key`: its
    /// kept vertex data when the key is unchanged, else what `draw` draws
    /// (into `main` and `structure`).
    pub(crate) fn piece(
        &mut self,
        name: Name,
        key: u64,
        main: &mut MeshData,
        structure: &mut MeshData,
        draw: impl FnOnce(&mut MeshData, &mut MeshData),
    ) {
        let Some(cache) = self.cache.as_deref_mut() else {
            draw(main, structure);
            return;
        };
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
        main.append(&piece.main);
        structure.append(&piece.structure);
        cache.next.insert(name, (key, piece));
    }

    /// Reserves in `parts` what the last rebuild through the cache filled
    /// (appending piece by piece into empty buffers would grow them many
    /// times over).
    pub(crate) fn reserve(&self, parts: &mut [&mut MeshData]) {
        let Some(cache) = self.cache.as_deref() else {
            return;
        };
        for (part, &(v, i)) in parts.iter_mut().zip(&cache.sizes) {
            part.positions.reserve(v);
            part.normals.reserve(v);
            part.colors.reserve(v);
            part.indices.reserve(i);
        }
    }

    /// Ends the rebuild of `parts`: the pieces not drawn this time are
    /// dropped.
    pub(crate) fn finish(self, parts: &[&MeshData]) {
        if let Some(cache) = self.cache {
            // The maps trade places, keeping their room for the next rebuild.
            std::mem::swap(&mut cache.kept, &mut cache.next);
            cache.next.clear();
            cache.sizes = parts
                .iter()
                .map(|p| (p.positions.len(), p.indices.len()))
                .collect();
        }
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

    /// The key.
    pub(crate) fn finish(self) -> u64 {
        self.0.finish()
    }
}
