//! The patch grid: the environment every agent reads and writes.
//!
//! One flat `Vec` per layer, indexed row-major by [`PatchGrid::index`]. Agents
//! only ever touch a small neighbourhood of patches per tick, so every layer
//! that depends on roads or buildings (distance stamps, road density) is kept
//! up to date incrementally when a road or building is placed.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use bevy::math::IVec2;
use bevy::prelude::Resource;
use serde::{Deserialize, Serialize};

use crate::sim::lots::{FULL, Shape};

/// Distance stamp value for patches no road (or building) has stamped yet.
pub const UNSTAMPED: u16 = u16::MAX;

/// Side of the square chunks (in patches) that views rebuild as a unit.
pub const CHUNK_SIDE: u32 = 32;

/// Largest grid side the simulation accepts (a 4096x4096 map is ~16.7 M patches).
pub const MAX_GRID_SIDE: u32 = 4096;

/// Road hierarchy class of a patch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[repr(u8)]
pub enum RoadClass {
    /// No road on this patch.
    #[default]
    None = 0,
    /// Lowest level of the road hierarchy, grown by extenders and connectors.
    Tertiary = 1,
    /// Arterial roads: the bands of [`crate::sim::primaries`].
    Primary = 2,
}

/// What a patch is used for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[repr(u8)]
pub enum LandUse {
    /// Undeveloped land.
    #[default]
    Empty = 0,
    /// Housing, built by residential developers.
    Residential = 1,
    /// Shops and offices, built by commercial developers.
    Commercial = 2,
    /// Works, depots and warehouses, built by industrial developers.
    Industrial = 3,
    /// Public green, laid out by the park planner.
    Park = 4,
    /// Public buildings (the town hall, schools), placed by the civic planner.
    Civic = 5,
    /// Burial grounds, laid out by the cemetery planner.
    Cemetery = 6,
}

/// Number of [`LandUse`] values (the length of per-use arrays).
pub const LAND_USES: usize = 7;

impl RoadClass {
    /// The class stored as `byte`, if it is one.
    pub fn from_byte(byte: u8) -> Option<Self> {
        [RoadClass::None, RoadClass::Tertiary, RoadClass::Primary]
            .get(byte as usize)
            .copied()
    }
}

impl LandUse {
    /// The use stored as `byte`, if it is one.
    pub fn from_byte(byte: u8) -> Option<Self> {
        LandUse::ALL.get(byte as usize).copied()
    }

    /// Every use, [`LandUse::Empty`] first, in byte order.
    pub const ALL: [LandUse; LAND_USES] = [
        LandUse::Empty,
        LandUse::Residential,
        LandUse::Commercial,
        LandUse::Industrial,
        LandUse::Park,
        LandUse::Civic,
        LandUse::Cemetery,
    ];

    /// The developer kinds that build something, in a stable order.
    pub const BUILT: [LandUse; 3] = [
        LandUse::Residential,
        LandUse::Commercial,
        LandUse::Industrial,
    ];

    /// The uses a planner lays out for the public (parks, civic land,
    /// cemeteries): part of the urban footprint, not of net density or R.
    pub const PUBLIC: [LandUse; 3] = [LandUse::Park, LandUse::Civic, LandUse::Cemetery];

    /// Whether developers build this use ([`LandUse::BUILT`]): it counts
    /// in net density, R and the value terms' neighbourhoods.
    pub fn is_developed(self) -> bool {
        matches!(
            self,
            LandUse::Residential | LandUse::Commercial | LandUse::Industrial
        )
    }

    /// Whether this is a public use ([`LandUse::PUBLIC`]): never demolished
    /// by a road, never densified.
    pub fn is_public(self) -> bool {
        matches!(self, LandUse::Park | LandUse::Civic | LandUse::Cemetery)
    }

    /// Whether this use is open ground (parks, cemeteries): no building.
    pub fn is_open(self) -> bool {
        matches!(self, LandUse::Park | LandUse::Cemetery)
    }

    /// Lower-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LandUse::Empty => "empty",
            LandUse::Residential => "residential",
            LandUse::Commercial => "commercial",
            LandUse::Industrial => "industrial",
            LandUse::Park => "park",
            LandUse::Civic => "civic",
            LandUse::Cemetery => "cemetery",
        }
    }
}

/// A zone painted by the overseer (or given by the level) that steers developers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[repr(u8)]
pub enum Zone {
    /// No painted zone: developers follow their value functions alone.
    #[default]
    Unzoned = 0,
    /// Only residential developers may build here.
    Residential = 1,
    /// Only commercial developers may build here.
    Commercial = 2,
    /// Nothing may be built here, and no road may be laid.
    NoBuild = 3,
    /// Only industrial developers may build here.
    Industrial = 4,
    /// Kept for parks: the park planner lays its parks here first, and
    /// nothing else is built.
    Park = 5,
    /// Kept for civic buildings: nothing else is built here (the civic
    /// planner takes the nearest plot that fits, zoned or not).
    Civic = 6,
    /// Kept for cemeteries: the cemetery planner lays its grounds here
    /// first, and nothing else is built.
    Cemetery = 7,
}

impl Zone {
    /// The zone stored as `byte`, if it is one.
    pub fn from_byte(byte: u8) -> Option<Self> {
        Zone::ALL.get(byte as usize).copied()
    }

    /// Every zone, in byte order.
    pub const ALL: [Zone; 8] = [
        Zone::Unzoned,
        Zone::Residential,
        Zone::Commercial,
        Zone::NoBuild,
        Zone::Industrial,
        Zone::Park,
        Zone::Civic,
        Zone::Cemetery,
    ];

    /// The zone that asks for `kind`, if one does.
    pub fn for_use(kind: LandUse) -> Option<Zone> {
        match kind {
            LandUse::Empty => None,
            LandUse::Residential => Some(Zone::Residential),
            LandUse::Commercial => Some(Zone::Commercial),
            LandUse::Industrial => Some(Zone::Industrial),
            LandUse::Park => Some(Zone::Park),
            LandUse::Civic => Some(Zone::Civic),
            LandUse::Cemetery => Some(Zone::Cemetery),
        }
    }

    /// Lower-case name used in files, the UI and messages.
    pub fn name(self) -> &'static str {
        match self {
            Zone::Unzoned => "unzoned",
            Zone::Residential => "residential",
            Zone::Commercial => "commercial",
            Zone::NoBuild => "no-build",
            Zone::Industrial => "industrial",
            Zone::Park => "park",
            Zone::Civic => "civic",
            Zone::Cemetery => "cemetery",
        }
    }

    /// Whether a developer or planner of `kind` may build on a patch with
    /// this zone: unzoned land takes any use, a use's zone only that use,
    /// no-build land none. Public uses (parks, civic land, cemeteries) may
    /// also go on land zoned for housing, as they serve it.
    pub fn allows(self, kind: LandUse) -> bool {
        match self {
            Zone::Unzoned => true,
            Zone::NoBuild => false,
            Zone::Residential => kind == LandUse::Residential || kind.is_public(),
            zone => Zone::for_use(kind) == Some(zone),
        }
    }

    /// Index of `kind` in [`PatchGrid::honey`], if it is a built use.
    pub fn honey_index(kind: LandUse) -> Option<usize> {
        match kind {
            LandUse::Residential => Some(0),
            LandUse::Commercial => Some(1),
            _ => None,
        }
    }

    /// Whether this zone explicitly asks for `kind`.
    pub fn favours(self, kind: LandUse) -> bool {
        self != Zone::Unzoned && Zone::for_use(kind) == Some(self)
    }
}

/// A building plot: the patches of one lot (or a rectangle of public
/// land) developed as one unit, and when its building went up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Plot {
    /// Lowest corner of the plot's bounding box, in patches.
    pub min: IVec2,
    /// Size of the plot's bounding box, in patches (at least 1x1).
    pub size: IVec2,
    /// Patches of the box the plot covers (see [`Shape`]): [`FULL`] for
    /// the whole box.
    #[serde(default = "full_mask")]
    pub mask: u64,
    /// Land use of every patch in the plot.
    pub land_use: LandUse,
    /// Id of the lot it stands on (0: public land, or a plot from before
    /// lots).
    #[serde(default)]
    pub lot: u32,
    /// Tick its first building went up.
    #[serde(default)]
    pub built: u32,
    /// Tick its building was last replaced by one of another form (the
    /// first building's tick until then): its age counts from here.
    #[serde(default)]
    pub rebuilt: u32,
}

fn full_mask() -> u64 {
    FULL
}

impl Plot {
    /// A full rectangle of patches of `kind`, built at `tick`, on no lot.
    pub fn rect(min: IVec2, size: IVec2, kind: LandUse, tick: u32) -> Self {
        Self::on(Shape::rect(min, size), kind, 0, tick)
    }

    /// A plot of `kind` covering `shape` (lot `lot`), built at `tick`.
    pub fn on(shape: Shape, kind: LandUse, lot: u32, tick: u32) -> Self {
        Self {
            min: shape.min,
            size: shape.size,
            mask: shape.mask,
            land_use: kind,
            lot,
            built: tick,
            rebuilt: tick,
        }
    }

    /// The patches it covers.
    pub fn shape(&self) -> Shape {
        Shape {
            min: self.min,
            size: self.size,
            mask: self.mask,
        }
    }

    /// Every patch of the plot, row by row.
    pub fn patches(&self) -> impl Iterator<Item = IVec2> + 'static {
        self.shape().patches()
    }

    /// The plot's first patch, row by row: the patch that owns its
    /// building (the chunk holding it draws it).
    pub fn first_patch(&self) -> IVec2 {
        self.patches().next().unwrap_or(self.min)
    }

    /// Whether the plot covers patch `p`.
    pub fn contains(&self, p: IVec2) -> bool {
        self.shape().contains(p)
    }

    /// Number of patches the plot covers.
    pub fn area(&self) -> i32 {
        self.shape().area()
    }

    /// The rectangle its building stands on: the largest rectangle of
    /// patches inside the plot (lowest corner and size).
    pub fn rect_of_building(&self) -> (IVec2, IVec2) {
        self.shape().largest_rect()
    }
}

/// The patch grid resource: one flat array per layer.
#[derive(Resource, Clone, Debug, Serialize, Deserialize)]
pub struct PatchGrid {
    width: u32,
    height: u32,
    /// Ground height of each patch, in metres.
    pub elevation: Vec<f32>,
    /// Whether a patch is under water.
    pub water: Vec<bool>,
    /// Water surface of each patch in metres, where lakes and rivers stand
    /// at their own heights (a water mask or filled basins); empty when all
    /// water is the sea, at [`crate::sim::setup::CityLayout::water_level`].
    /// Read it through [`PatchGrid::surface`].
    #[serde(default)]
    pub water_surface: Vec<f32>,
    /// Distance to the nearest water patch, in patches, capped at [`UNSTAMPED`].
    pub water_distance: Vec<u16>,
    /// Road class of each patch.
    pub road: Vec<RoadClass>,
    /// Distance to the nearest street (tertiary road) patch, stamped within
    /// the road stamp radius: primaries are limited-access roads and serve
    /// land through the streets that join them.
    pub road_distance: Vec<u16>,
    /// Number of road patches in the square window around each patch.
    pub road_count: Vec<u16>,
    /// Distance to the nearest developed patch (building or city seed).
    pub developed_distance: Vec<u16>,
    /// Land use of each patch.
    pub land_use: Vec<LandUse>,
    /// Building density of each patch (0 when empty; higher is taller and more populous).
    pub density: Vec<u16>,
    /// Plot id of each patch: 0 for none, otherwise an index + 1 into [`PatchGrid::plots`].
    pub plot_id: Vec<u32>,
    /// Lot id of each patch: 0 for none, otherwise an index + 1 into
    /// [`PatchGrid::lots`] (see [`crate::sim::lots`]).
    #[serde(default)]
    pub lot_id: Vec<u32>,
    /// Every lot cut; lot ids index this list (minus one); an empty shape
    /// is a lot dissolved, whose id the next lot reuses.
    #[serde(default)]
    pub lots: Vec<Shape>,
    /// Ids of dissolved lots, lowest first (derived from [`PatchGrid::lots`]).
    #[serde(skip)]
    free_lots: BinaryHeap<Reverse<u32>>,
    /// Patches in lots, vacant or built on (derived from the lots).
    #[serde(skip)]
    lot_patches: u32,
    /// Painted zone of each patch.
    pub zone: Vec<Zone>,
    /// Road style region of each patch: an index into the level's road styles (0 = the global style).
    pub road_style: Vec<u8>,
    /// Tick at which the patch was last built or raised (0 when never built).
    pub tick_built: Vec<u32>,
    /// Painted attractors ("honey"), 0 to 255: index 0 draws residential
    /// developers, index 1 commercial ones.
    pub honey: [Vec<u8>; 2],
    /// Every plot ever committed; plot ids index this list (minus one).
    pub plots: Vec<Plot>,
    /// Flat indices of every road patch, in the order they were laid.
    pub road_patches: Vec<u32>,
    /// Chunks whose roads or buildings changed since a view last took them
    /// (see [`PatchGrid::take_dirty_chunks`]); not part of the world state.
    #[serde(skip)]
    dirty_chunks: Vec<bool>,
    /// Ids of demolished plots, lowest first: the next plot reuses the
    /// lowest, so the list never grows past the most plots standing at once.
    /// Derived from [`PatchGrid::plots`] (see [`PatchGrid::rebuild_free_plots`]).
    #[serde(skip)]
    free_plots: BinaryHeap<Reverse<u32>>,
    /// Road patches laid or removed since the street graph last took them
    /// (see [`crate::sim::streets`]); the graph's own dirty set, separate
    /// from the view's chunks; not part of the world state.
    #[serde(skip)]
    pub street_changes: Vec<u32>,
    /// Distance to the nearest primary road patch, in tenths of a patch (an
    /// 8-connected chamfer distance), up to the primary spacing, else
    /// [`UNSTAMPED`]; derived from the primary patches.
    #[serde(skip)]
    pub primary_distance: Vec<u16>,
    /// Travel times along the roads to the city seeds (see
    /// [`crate::sim::access`]); derived from the roads and the seeds.
    #[serde(skip)]
    pub access: crate::sim::access::AccessField,
    /// Industrial patches within [`NUISANCE_RADIUS`] (a square window) of
    /// each patch: housing values land near works less; derived from the
    /// land uses.
    #[serde(skip)]
    pub industry_count: Vec<u16>,
    /// Residential patches within [`NUISANCE_RADIUS`] of each patch:
    /// industry values land away from housing; derived from the land uses.
    #[serde(skip)]
    pub housing_count: Vec<u16>,
    /// Park patches within [`PARK_RADIUS`] of each patch: housing values
    /// being near parks; derived from the land uses.
    #[serde(skip)]
    pub park_count: Vec<u16>,
    /// Plot ids of the homes built since the planners last looked (they
    /// take them every tick, so the list is empty between ticks); not part
    /// of the world state.
    #[serde(skip)]
    pub new_homes: Vec<u32>,
    /// Uses set since the use counts were last brought up to date (see
    /// [`PatchGrid::set_use`]); not part of the world state.
    #[serde(skip)]
    use_changes: Vec<(u32, LandUse, LandUse)>,
    /// Walks along the roads to the nearest park (see
    /// [`crate::sim::services`]); derived from the roads and the parks.
    #[serde(skip)]
    pub park_walk: crate::sim::services::WalkField,
    /// Walks along the roads to the nearest school; derived.
    #[serde(skip)]
    pub school_walk: crate::sim::services::WalkField,
    /// Plot id of the town hall (0 until the civic planner places it).
    #[serde(default)]
    pub town_hall: u32,
}

/// Half-size, in patches, of the window [`PatchGrid::industry_count`] and
/// [`PatchGrid::housing_count`] count over (100 m).
pub const NUISANCE_RADIUS: i32 = 10;
/// Half-size, in patches, of the window [`PatchGrid::park_count`] counts
/// over (200 m).
pub const PARK_RADIUS: i32 = 20;

impl PatchGrid {
    /// An empty, flat, dry grid of `width` x `height` patches.
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width as usize) * (height as usize);
        Self {
            width,
            height,
            elevation: vec![0.0; n],
            water: vec![false; n],
            water_surface: Vec::new(),
            water_distance: vec![UNSTAMPED; n],
            road: vec![RoadClass::None; n],
            road_distance: vec![UNSTAMPED; n],
            road_count: vec![0; n],
            developed_distance: vec![UNSTAMPED; n],
            land_use: vec![LandUse::Empty; n],
            density: vec![0; n],
            plot_id: vec![0; n],
            lot_id: vec![0; n],
            lots: Vec::new(),
            free_lots: BinaryHeap::new(),
            lot_patches: 0,
            zone: vec![Zone::Unzoned; n],
            road_style: vec![0; n],
            tick_built: vec![0; n],
            honey: [vec![0; n], vec![0; n]],
            plots: Vec::new(),
            road_patches: Vec::new(),
            dirty_chunks: Vec::new(),
            free_plots: BinaryHeap::new(),
            street_changes: Vec::new(),
            access: Default::default(),
            primary_distance: vec![UNSTAMPED; n],
            industry_count: vec![0; n],
            housing_count: vec![0; n],
            park_count: vec![0; n],
            new_homes: Vec::new(),
            use_changes: Vec::new(),
            park_walk: Default::default(),
            school_walk: Default::default(),
            town_hall: 0,
        }
    }

    /// Sets the use of patch `i` to `kind`. Every change of a patch's use
    /// goes through here. The use counts ([`PatchGrid::industry_count`],
    /// [`PatchGrid::housing_count`], [`PatchGrid::park_count`]) follow at
    /// the next [`PatchGrid::flush_use_counts`]: the developers of a tick
    /// read them as the tick's developers' phase began, so what one
    /// developer builds never changes what another of the same phase reads
    /// beyond its plan's window.
    pub fn set_use(&mut self, i: usize, kind: LandUse) {
        let old = self.land_use[i];
        if old == kind {
            return;
        }
        self.land_use[i] = kind;
        self.use_changes.push((i as u32, old, kind));
    }

    /// Brings the use counts up to date with the uses set since the last flush.
    pub fn flush_use_counts(&mut self) {
        let changes = std::mem::take(&mut self.use_changes);
        for (i, old, new) in changes {
            let p = self.position(i as usize);
            self.count_use(p, old, -1);
            self.count_use(p, new, 1);
        }
    }

    /// Adds `delta` to the use count `kind` keeps, around `p`.
    fn count_use(&mut self, p: IVec2, kind: LandUse, delta: i32) {
        let (layer, radius) = match kind {
            LandUse::Industrial => (&mut self.industry_count, NUISANCE_RADIUS),
            LandUse::Residential => (&mut self.housing_count, NUISANCE_RADIUS),
            LandUse::Park => (&mut self.park_count, PARK_RADIUS),
            _ => return,
        };
        if layer.len() != self.land_use.len() {
            return;
        }
        let w = self.width as usize;
        let lo = (p - IVec2::splat(radius)).max(IVec2::ZERO);
        let hi = (p + IVec2::splat(radius))
            .min(IVec2::new(self.width as i32 - 1, self.height as i32 - 1));
        for y in lo.y..=hi.y {
            let row = y as usize * w;
            for c in &mut layer[row + lo.x as usize..=row + hi.x as usize] {
                *c = (*c as i32 + delta) as u16;
            }
        }
    }

    /// Recomputes the use counts from the land uses (after loading).
    pub fn rebuild_use_counts(&mut self) {
        let n = self.len();
        self.use_changes.clear();
        self.industry_count = vec![0; n];
        self.housing_count = vec![0; n];
        self.park_count = vec![0; n];
        for i in 0..n {
            let kind = self.land_use[i];
            if matches!(
                kind,
                LandUse::Industrial | LandUse::Residential | LandUse::Park
            ) {
                self.count_use(self.position(i), kind, 1);
            }
        }
    }

    /// Height of what stands at patch `i`, metres: the ground, or on water
    /// its surface (`sea` for the sea, a lake's or river's own where
    /// [`PatchGrid::water_surface`] holds them). Bridges rest on it.
    pub fn surface(&self, i: usize, sea: f32) -> f32 {
        if self.water[i] {
            self.water_surface
                .get(i)
                .copied()
                .unwrap_or(sea)
                .max(self.elevation[i])
        } else {
            self.elevation[i]
        }
    }

    /// Whether any water patch is sea (stands at the sea's surface `sea`
    /// rather than at a lake's own): where none is, the views draw no sea.
    pub fn has_sea(&self, sea: f32) -> bool {
        (0..self.len())
            .any(|i| self.water[i] && self.water_surface.get(i).is_none_or(|&s| s <= sea + 0.01))
    }

    /// Chunks across and down: the map is covered by [`CHUNK_SIDE`]-patch squares.
    pub fn chunk_counts(&self) -> (u32, u32) {
        (
            self.width.div_ceil(CHUNK_SIDE),
            self.height.div_ceil(CHUNK_SIDE),
        )
    }

    /// Notes that the roads or buildings of patch `p` changed.
    pub fn mark_dirty(&mut self, p: IVec2) {
        let (cw, ch) = self.chunk_counts();
        if self.dirty_chunks.len() != (cw * ch) as usize {
            self.dirty_chunks = vec![false; (cw * ch) as usize];
        }
        let c = (p.y as u32 / CHUNK_SIDE) * cw + p.x as u32 / CHUNK_SIDE;
        self.dirty_chunks[c as usize] = true;
    }

    /// Notes that chunk `c` (as (cx, cy)) must be drawn again (its street
    /// ribbons changed); chunks off the map are ignored.
    pub fn mark_dirty_chunk(&mut self, c: (u32, u32)) {
        let (cw, ch) = self.chunk_counts();
        if c.0 < cw && c.1 < ch {
            self.mark_dirty(IVec2::new(
                (c.0 * CHUNK_SIDE) as i32,
                (c.1 * CHUNK_SIDE) as i32,
            ));
        }
    }

    /// The chunks (as (cx, cy)) changed since the last call, clearing the marks.
    pub fn take_dirty_chunks(&mut self) -> Vec<(u32, u32)> {
        let (cw, _) = self.chunk_counts();
        let dirty = self
            .dirty_chunks
            .iter()
            .enumerate()
            .filter(|(_, d)| **d)
            .map(|(c, _)| (c as u32 % cw, c as u32 / cw))
            .collect();
        self.dirty_chunks.iter_mut().for_each(|d| *d = false);
        dirty
    }

    /// Width of the grid in patches.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height of the grid in patches.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of patches.
    pub fn len(&self) -> usize {
        self.elevation.len()
    }

    /// Whether the grid has no patches (never true for a validated level).
    pub fn is_empty(&self) -> bool {
        self.elevation.is_empty()
    }

    /// Whether `p` lies on the grid.
    #[inline]
    pub fn contains(&self, p: IVec2) -> bool {
        p.x >= 0 && p.y >= 0 && (p.x as u32) < self.width && (p.y as u32) < self.height
    }

    /// Flat index of an on-grid patch. Callers check [`PatchGrid::contains`] first.
    #[inline]
    pub fn index(&self, p: IVec2) -> usize {
        debug_assert!(self.contains(p), "patch {p} outside the grid");
        p.y as usize * self.width as usize + p.x as usize
    }

    /// Flat index of `p`, or `None` when it is off the grid.
    #[inline]
    pub fn try_index(&self, p: IVec2) -> Option<usize> {
        self.contains(p).then(|| self.index(p))
    }

    /// The patch at a flat index.
    #[inline]
    pub fn position(&self, index: usize) -> IVec2 {
        let w = self.width as usize;
        IVec2::new((index % w) as i32, (index / w) as i32)
    }

    /// Clamps `p` onto the grid.
    pub fn clamp(&self, p: IVec2) -> IVec2 {
        p.clamp(
            IVec2::ZERO,
            IVec2::new(self.width as i32 - 1, self.height as i32 - 1),
        )
    }

    /// Whether the patch carries a road of any class.
    #[inline]
    pub fn is_road(&self, i: usize) -> bool {
        self.road[i] != RoadClass::None
    }

    /// Whether the on-grid patch `p` carries a road; off-grid is never road.
    #[inline]
    pub fn is_road_at(&self, p: IVec2) -> bool {
        self.try_index(p).is_some_and(|i| self.is_road(i))
    }

    /// Whether something could ever be built or paved on the patch.
    #[inline]
    pub fn is_buildable_land(&self, i: usize) -> bool {
        !self.water[i] && self.zone[i] != Zone::NoBuild
    }

    /// Whether a road may be laid over patch `i`, demolishing what stands
    /// there: open land, or a developed building of density up to `limit`
    /// (public land never).
    pub fn demolishable(&self, i: usize, limit: u16) -> bool {
        let kind = self.land_use[i];
        kind == LandUse::Empty || (kind.is_developed() && self.density[i] <= limit)
    }

    /// Number of the 4 orthogonal neighbours of `p` that are road.
    pub fn road_neighbours(&self, p: IVec2) -> u32 {
        ORTHOGONAL
            .iter()
            .filter(|d| self.is_road_at(p + **d))
            .count() as u32
    }

    /// Whether `p` is a street junction: a tertiary road patch with three or
    /// four road neighbours. A primary's band is two patches wide, so its
    /// own patches are never junctions; a street meets it where a tertiary
    /// patch touches its band.
    pub fn is_intersection(&self, p: IVec2) -> bool {
        self.try_index(p)
            .is_some_and(|i| self.road[i] == RoadClass::Tertiary)
            && self.road_neighbours(p) >= 3
    }

    /// Distance (patches) from patch `i` to the nearest road of any class:
    /// the street stamp or the distance to a primary, whichever is nearer
    /// ([`UNSTAMPED`] when neither reaches it).
    pub fn road_access(&self, i: usize) -> u16 {
        let primary = match self.primary_distance[i] {
            UNSTAMPED => UNSTAMPED,
            d => d.div_ceil(10),
        };
        self.road_distance[i].min(primary)
    }

    /// Whether the on-grid patch `p` carries a primary road.
    #[inline]
    pub fn is_primary_at(&self, p: IVec2) -> bool {
        self.try_index(p)
            .is_some_and(|i| self.road[i] == RoadClass::Primary)
    }

    /// Whether water patch `p` lies on a straight crossing along `heading`
    /// (one of [`BRIDGE_HEADINGS`]) with land at both ends, at most
    /// `max_len` patches between the banks' centres, less one (along x or y,
    /// the count of water patches crossed), and at a slanting heading at
    /// least [`MIN_SLANTING_SPAN`]: a bridge site.
    pub fn crossing_along(&self, p: IVec2, heading: IVec2, max_len: u32) -> bool {
        if max_len == 0 {
            return false;
        }
        let reach = (max_len as f32 + 1.0) * 1.5;
        let bank = |dir: IVec2| {
            line_walk(p, dir)
                .take_while(|q| ((*q - p).as_vec2().length()) <= reach)
                .find(|q| self.try_index(*q).is_none_or(|j| !self.water[j]))
                .filter(|q| self.contains(*q))
        };
        match (bank(heading), bank(-heading)) {
            (Some(a), Some(b)) => spans(heading, (a - b).as_vec2().length() - 1.0, max_len),
            _ => false,
        }
    }

    /// The straight bridge from land patch `from` along `heading`: the water
    /// patches a 4-connected line crosses ([`line_walk`]) and the first patch
    /// past them, when there is water to cross and the banks' centres lie at
    /// most `max_len` + 1 patches apart (so along x or y at most `max_len`
    /// water patches, as [`Self::crossing_along`] counts them), and at a
    /// slanting heading at least [`MIN_SLANTING_SPAN`] + 1.
    pub fn straight_crossing(
        &self,
        from: IVec2,
        heading: IVec2,
        max_len: u32,
    ) -> Option<(Vec<IVec2>, IVec2)> {
        let mut wet = Vec::new();
        for q in line_walk(from, heading) {
            let i = self.try_index(q)?;
            if !self.water[i] {
                let span = (q - from).as_vec2().length() - 1.0;
                return (!wet.is_empty() && spans(heading, span, max_len)).then_some((wet, q));
            }
            if (q - from).as_vec2().length() - 1.0 > max_len as f32 + 1e-3 {
                return None;
            }
            wet.push(q);
        }
        None
    }

    /// Stores a new plot and returns its id (reusing the lowest id of a
    /// demolished plot, if there is one).
    pub fn add_plot(&mut self, plot: Plot) -> u32 {
        match self.free_plots.pop() {
            Some(Reverse(id)) => {
                self.plots[id as usize - 1] = plot;
                id
            }
            None => {
                self.plots.push(plot);
                self.plots.len() as u32
            }
        }
    }

    /// Stores a new lot and sets the lot layer under it; returns its id
    /// (the lowest id of a dissolved lot, if there is one).
    pub fn add_lot(&mut self, shape: Shape) -> u32 {
        let id = match self.free_lots.pop() {
            Some(Reverse(id)) => {
                self.lots[id as usize - 1] = shape;
                id
            }
            None => {
                self.lots.push(shape);
                self.lots.len() as u32
            }
        };
        for q in shape.patches() {
            let i = self.index(q);
            self.lot_id[i] = id;
        }
        self.lot_patches += shape.area() as u32;
        id
    }

    /// Dissolves lot `id`: its patches leave the lot layer and its id will
    /// be reused; returns the patches it held (none if already gone).
    pub fn dissolve_lot(&mut self, id: u32) -> Vec<usize> {
        let Some(shape) = id
            .checked_sub(1)
            .and_then(|k| self.lots.get(k as usize))
            .copied()
        else {
            return Vec::new();
        };
        if shape.size == IVec2::ZERO {
            return Vec::new();
        }
        let mut patches = Vec::new();
        for q in shape.patches() {
            let i = self.index(q);
            if self.lot_id[i] == id {
                self.lot_id[i] = 0;
                patches.push(i);
            }
        }
        self.lots[id as usize - 1] = Shape::default();
        self.free_lots.push(Reverse(id));
        self.lot_patches = self.lot_patches.saturating_sub(patches.len() as u32);
        patches
    }

    /// Patches in lots, vacant or built on.
    pub fn lot_patches(&self) -> u32 {
        self.lot_patches
    }

    /// Rebuilds the list of reusable lot ids and the count of lot patches
    /// from the lots (after loading).
    pub fn rebuild_free_lots(&mut self) {
        self.lot_patches = self.lots.iter().map(|s| s.area().max(0) as u32).sum();
        self.free_lots = self
            .lots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.size == IVec2::ZERO)
            .map(|(k, _)| Reverse(k as u32 + 1))
            .collect();
    }

    /// The vacant lot on patch `i` loses its land to a road or public use:
    /// it is dissolved (a built lot stays with its building).
    pub fn release_lot_at(&mut self, i: usize) -> Vec<usize> {
        match self.lot_id[i] {
            0 => Vec::new(),
            id if self.plot_id[i] == 0 => self.dissolve_lot(id),
            _ => Vec::new(),
        }
    }

    /// Marks plot `id` as demolished; its id will be reused. Releasing a
    /// plot that is already gone does nothing.
    pub fn release_plot(&mut self, id: u32) {
        let plot = &mut self.plots[id as usize - 1];
        if plot.land_use == LandUse::Empty {
            return;
        }
        plot.land_use = LandUse::Empty;
        self.free_plots.push(Reverse(id));
    }

    /// Rebuilds the list of reusable plot ids from the plots (after loading).
    pub fn rebuild_free_plots(&mut self) {
        self.free_plots = self
            .plots
            .iter()
            .enumerate()
            .filter(|(_, p)| p.land_use == LandUse::Empty)
            .map(|(k, _)| Reverse(k as u32 + 1))
            .collect();
    }

    /// Recomputes every layer that is derived from others: the distance to
    /// water (from the water layer), the road-distance stamps and road
    /// counts (from [`PatchGrid::road_patches`]) and the developed-distance
    /// stamps (from `developed`, every patch ever stamped as developed: the
    /// city seeds and every patch ever built, demolished or not).
    ///
    /// Stamps keep the smallest distance whatever the order, so the result
    /// equals the layers the running city built up one stamp at a time.
    pub fn rebuild_derived(
        &mut self,
        stamp_radius: i32,
        density_radius: i32,
        developed: impl IntoIterator<Item = IVec2>,
    ) {
        let (w, h) = (self.width, self.height);
        self.water_distance = water_distance(self);
        self.road_distance = vec![UNSTAMPED; self.len()];
        self.road_count = vec![0; self.len()];
        self.developed_distance = vec![UNSTAMPED; self.len()];
        for k in 0..self.road_patches.len() {
            let i = self.road_patches[k] as usize;
            let p = self.position(i);
            // Only streets stamp the road distance (see `roads::lay_road`).
            if self.road[i] == RoadClass::Tertiary {
                Self::stamp_distance(&mut self.road_distance, w, h, p, stamp_radius);
            }
            self.count_road_around(p, density_radius);
        }
        for p in developed {
            Self::stamp_distance(&mut self.developed_distance, w, h, p, stamp_radius);
        }
        self.rebuild_free_plots();
        self.rebuild_use_counts();
        self.primary_distance = vec![UNSTAMPED; self.len()];
        self.access = Default::default();
        self.park_walk = Default::default();
        self.school_walk = Default::default();
    }

    /// Notes that the road on patch `i` was laid, taken up or changed in
    /// class, for the derived structures that follow the roads (the street
    /// graph and the accessibility field).
    pub fn note_road_change(&mut self, i: u32) {
        let k = i as usize;
        if self.is_road(k) {
            // A road over a vacant lot dissolves it.
            self.release_lot_at(k);
        } else {
            // A road taken up: a vacant lot beside it left with no
            // frontage is dissolved.
            let p = self.position(k);
            for d in ORTHOGONAL {
                let Some(j) = self.try_index(p + d) else {
                    continue;
                };
                let id = self.lot_id[j];
                if id != 0
                    && self.plot_id[j] == 0
                    && crate::sim::lots::frontage(self, self.lots[id as usize - 1].patches()) == 0
                {
                    self.dissolve_lot(id);
                }
            }
        }
        self.street_changes.push(i);
        self.access.changes.push(i);
        self.park_walk.changes.push(i);
        self.school_walk.changes.push(i);
    }

    /// Adds one to the road count of every patch in the window of half-size
    /// `radius` around the new road patch `p`.
    pub fn count_road_around(&mut self, p: IVec2, radius: i32) {
        self.change_road_count(p, radius, |c| *c += 1);
    }

    /// Takes one from the road count of every patch in the window of
    /// half-size `radius` around `p`, a road patch being removed.
    pub fn uncount_road_around(&mut self, p: IVec2, radius: i32) {
        self.change_road_count(p, radius, |c| *c -= 1);
    }

    fn change_road_count(&mut self, p: IVec2, radius: i32, change: impl Fn(&mut u16)) {
        let w = self.width as usize;
        let lo = self.clamp(p - IVec2::splat(radius));
        let hi = self.clamp(p + IVec2::splat(radius));
        for y in lo.y..=hi.y {
            let row = y as usize * w;
            for x in lo.x..=hi.x {
                change(&mut self.road_count[row + x as usize]);
            }
        }
    }

    /// The patches ever stamped as developed (stamp centres: distance 0).
    pub fn developed_centres(&self) -> impl Iterator<Item = usize> + '_ {
        self.developed_distance
            .iter()
            .enumerate()
            .filter(|(_, d)| **d == 0)
            .map(|(i, _)| i)
    }

    /// The plot covering patch `i`, if any.
    pub fn plot_at(&self, i: usize) -> Option<&Plot> {
        match self.plot_id[i] {
            0 => None,
            id => self.plots.get(id as usize - 1),
        }
    }

    /// Lowers the distance stamp of `layer` around `centre` to the distance from `centre`.
    ///
    /// Stamps are Euclidean distances rounded up, within `radius` patches; a
    /// patch keeps the smaller of its old stamp and the new one.
    pub fn stamp_distance(layer: &mut [u16], width: u32, height: u32, centre: IVec2, radius: i32) {
        let r2 = radius * radius;
        for dy in -radius..=radius {
            let y = centre.y + dy;
            if y < 0 || y as u32 >= height {
                continue;
            }
            for dx in -radius..=radius {
                let x = centre.x + dx;
                let d2 = dx * dx + dy * dy;
                if x < 0 || x as u32 >= width || d2 > r2 {
                    continue;
                }
                let d = (d2 as f32).sqrt().ceil() as u16;
                let i = y as usize * width as usize + x as usize;
                if d < layer[i] {
                    layer[i] = d;
                }
            }
        }
    }

    /// Patches of the square window of half-size `radius` around `centre` that lie on the grid.
    pub fn window(&self, centre: IVec2, radius: i32) -> impl Iterator<Item = IVec2> + '_ {
        let lo = self.clamp(centre - IVec2::splat(radius));
        let hi = self.clamp(centre + IVec2::splat(radius));
        (lo.y..=hi.y).flat_map(move |y| (lo.x..=hi.x).map(move |x| IVec2::new(x, y)))
    }

    /// A stable 64-bit digest of every layer, for determinism checks.
    pub fn digest(&self) -> u64 {
        let mut h = Fnv64::new();
        h.write_u32(self.width);
        h.write_u32(self.height);
        for v in &self.elevation {
            h.write_u32(v.to_bits());
        }
        for i in 0..self.len() {
            h.write_u8(self.water[i] as u8);
            h.write_u8(self.road[i] as u8);
            h.write_u8(self.land_use[i] as u8);
            h.write_u8(self.zone[i] as u8);
            h.write_u8(self.road_style[i]);
            h.write_u16(self.road_distance[i]);
            h.write_u16(self.road_count[i]);
            h.write_u16(self.developed_distance[i]);
            h.write_u16(self.water_distance[i]);
            h.write_u16(self.density[i]);
            h.write_u32(self.plot_id[i]);
            h.write_u32(self.tick_built[i]);
            h.write_u8(self.honey[0][i]);
            h.write_u8(self.honey[1][i]);
        }
        // Lakes' own surfaces (absent, and not hashed, where all water is sea).
        for v in &self.water_surface {
            h.write_u32(v.to_bits());
        }
        for plot in &self.plots {
            h.write_u32(plot.min.x as u32);
            h.write_u32(plot.min.y as u32);
            h.write_u32(plot.size.x as u32);
            h.write_u32(plot.size.y as u32);
            h.write_u8(plot.land_use as u8);
            h.write_u64(plot.mask);
            h.write_u32(plot.lot);
            h.write_u32(plot.built);
            h.write_u32(plot.rebuilt);
        }
        for (i, id) in self.lot_id.iter().enumerate() {
            if *id != 0 {
                h.write_u32(i as u32);
                h.write_u32(*id);
            }
        }
        for lot in &self.lots {
            h.write_u32(lot.min.x as u32);
            h.write_u32(lot.min.y as u32);
            h.write_u32(lot.size.x as u32);
            h.write_u32(lot.size.y as u32);
            h.write_u64(lot.mask);
        }
        // The town hall (none, and not hashed, before model version 9).
        if self.town_hall != 0 {
            h.write_u32(self.town_hall);
        }
        h.finish()
    }
}

/// Distance (4-connected steps) from every patch to the nearest water
/// patch, capped at [`UNSTAMPED`].
pub fn water_distance(grid: &PatchGrid) -> Vec<u16> {
    let mut dist = vec![UNSTAMPED; grid.len()];
    let mut queue = VecDeque::new();
    for (i, &wet) in grid.water.iter().enumerate() {
        if wet {
            dist[i] = 0;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let p = grid.position(i);
        let next = dist[i].saturating_add(1);
        for d in ORTHOGONAL {
            if let Some(j) = grid.try_index(p + d)
                && dist[j] > next
            {
                dist[j] = next;
                queue.push_back(j);
            }
        }
    }
    dist
}

/// The flat indices of the 4-neighbours of index `i` on a row-major
/// `w` x `h` raster that lie on it, in [`ORTHOGONAL`]'s order (+x, +y,
/// -x, -y): for rasters that are not yet a grid (images, heightfields).
pub fn raster_neighbours(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % w, i / w);
    [
        (x + 1 < w).then(|| i + 1),
        (y + 1 < h).then(|| i + w),
        (x > 0).then(|| i - 1),
        (y > 0).then(|| i - w),
    ]
    .into_iter()
    .flatten()
}

/// The four orthogonal neighbour offsets, in a fixed order.
pub const ORTHOGONAL: [IVec2; 4] = [
    IVec2::new(1, 0),
    IVec2::new(0, 1),
    IVec2::new(-1, 0),
    IVec2::new(0, -1),
];

/// The eight neighbour offsets, in a fixed order.
pub const NEIGHBOURS_8: [IVec2; 8] = [
    IVec2::new(1, 0),
    IVec2::new(1, 1),
    IVec2::new(0, 1),
    IVec2::new(-1, 1),
    IVec2::new(-1, 0),
    IVec2::new(-1, -1),
    IVec2::new(0, -1),
    IVec2::new(1, -1),
];

/// Headings a bridge may take: the eight neighbours and the eight knight's
/// moves, in a fixed order (every 22.5 degrees or so).
pub const BRIDGE_HEADINGS: [IVec2; 16] = [
    IVec2::new(1, 0),
    IVec2::new(2, 1),
    IVec2::new(1, 1),
    IVec2::new(1, 2),
    IVec2::new(0, 1),
    IVec2::new(-1, 2),
    IVec2::new(-1, 1),
    IVec2::new(-2, 1),
    IVec2::new(-1, 0),
    IVec2::new(-2, -1),
    IVec2::new(-1, -1),
    IVec2::new(-1, -2),
    IVec2::new(0, -1),
    IVec2::new(1, -2),
    IVec2::new(1, -1),
    IVec2::new(2, -1),
];

/// Least span of a slanting bridge, patches (its banks' centres apart, less
/// one): a shorter line across water only clips the corner of a shore (on
/// a coast at 45 degrees, one water patch between two land patches 1.4
/// apart), which would let a street run along the shore in hops.
pub const MIN_SLANTING_SPAN: f32 = 2.0;

/// Whether a straight bridge along `heading` whose banks' centres lie
/// `span` + 1 patches apart is within `max_len` (and, at a slanting
/// heading, at least [`MIN_SLANTING_SPAN`]).
fn spans(heading: IVec2, span: f32, max_len: u32) -> bool {
    span <= max_len as f32 + 1e-3 && (!is_slanting(heading) || span >= MIN_SLANTING_SPAN - 1e-3)
}

/// Whether `heading` runs along neither x nor y.
pub fn is_slanting(heading: IVec2) -> bool {
    heading.x != 0 && heading.y != 0
}

/// The patches after `from` that a straight line from its centre along
/// `heading` passes through, 4-connected (where the line meets a corner it
/// steps along x first): a staircase that every orthogonal search can walk.
pub fn line_walk(from: IVec2, heading: IVec2) -> impl Iterator<Item = IVec2> {
    let (a, b) = (heading.x.abs() as i64, heading.y.abs() as i64);
    let step = heading.signum();
    let (mut p, mut ix, mut iy) = (from, 0i64, 0i64);
    std::iter::from_fn(move || {
        if a == 0 && b == 0 {
            return None;
        }
        // The line crosses the next x boundary at (2 ix + 1) / 2a of the
        // heading, the next y boundary at (2 iy + 1) / 2b: the earlier first.
        let along_x = b == 0 || (a != 0 && (2 * ix + 1) * b <= (2 * iy + 1) * a);
        if along_x {
            p.x += step.x;
            ix += 1;
        } else {
            p.y += step.y;
            iy += 1;
        }
        Some(p)
    })
}

/// FNV-1a, 64 bit: a tiny hash whose output never changes between Rust versions.
pub struct Fnv64(u64);

impl Fnv64 {
    /// A fresh hasher.
    pub fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    /// Feeds one byte.
    pub fn write_u8(&mut self, b: u8) {
        self.0 ^= b as u64;
        self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
    }
    /// Feeds a little-endian u16.
    pub fn write_u16(&mut self, v: u16) {
        v.to_le_bytes().into_iter().for_each(|b| self.write_u8(b));
    }
    /// Feeds a little-endian u32.
    pub fn write_u32(&mut self, v: u32) {
        v.to_le_bytes().into_iter().for_each(|b| self.write_u8(b));
    }
    /// Feeds a little-endian u64.
    pub fn write_u64(&mut self, v: u64) {
        v.to_le_bytes().into_iter().for_each(|b| self.write_u8(b));
    }
    /// The digest so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

/// A set of patches hashed by [`PatchHasher`]: for membership tests in
/// flood fills, never iterated (its order would depend on the hasher).
pub type PatchSet = std::collections::HashSet<IVec2, std::hash::BuildHasherDefault<PatchHasher>>;

/// A multiplicative hash of a few integers (the Fx hash's mixing step):
/// several times faster than the standard library's SipHash for a patch's
/// two coordinates, and no worse for sets that are only asked what they
/// hold.
#[derive(Clone, Copy, Default)]
pub struct PatchHasher(u64);

impl PatchHasher {
    const K: u64 = 0x517c_c1b7_2722_0a95;

    fn mix(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(Self::K);
    }
}

impl std::hash::Hasher for PatchHasher {
    fn write(&mut self, bytes: &[u8]) {
        bytes.iter().for_each(|b| self.mix(*b as u64));
    }
    fn write_i32(&mut self, v: i32) {
        self.mix(v as u32 as u64);
    }
    fn write_u32(&mut self, v: u32) {
        self.mix(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.mix(v);
    }
    fn write_usize(&mut self, v: usize) {
        self.mix(v as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}
