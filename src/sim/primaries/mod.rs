//! Primary roads: arterials that tie the city together, as polylines in
//! metres first and raster bands second.
//!
//! The paper's first near-future goal is primary roads that "follow
//! territorial boundaries and provide flow to separate areas of the city".
//! Here a primary is a [`PrimaryRoad`]: a polyline in metres, laid for the
//! agents as a 4-connected band two patches wide ([`band_patches`]), so
//! every agent search, which steps orthogonally, can use it and cross it.
//! Bridges are part of the band (its patches over water), at any angle,
//! with a deck height that is part of the model ([`PrimaryRoad::profile`]).
//!
//! Routes are built by [`PrimaryBuilder`] agents ([`plan`]) and searched
//! in bounded pieces ([`route`]); each piece becomes one `PrimaryRoad` of
//! its route, so a long road is a chain of pieces that share their ends.
//!
//! # Stations
//!
//! The street graph keeps a primary's true geometry. Every road is cut into
//! **stations**: its vertices, and points at most [`STATION_STEP`] metres
//! apart between them. A station's key is its position (to the decimetre),
//! so two roads that meet at a point share the station there and the graph
//! sees one junction. Each band patch belongs to its nearest station (of
//! any road whose band covers it); a street joins a primary at the station
//! of the band patch it touches. [`BandIndex`] keeps this up to date as
//! roads are added and removed, touching only their own bands.

pub mod plan;
pub mod route;

use std::collections::HashMap;

use bevy::math::{IVec2, Vec2};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, RoadClass, Zone};
use crate::sim::roads::{demolish_plot, lay_road};
use crate::sim::setup::CityLayout;
use crate::sim::stats::CityStats;
use crate::sim::units::METRES_PER_PATCH;

pub use plan::{PrimaryBuilder, PrimaryJob, run_primary_builders};

/// Flag bit of a street-graph vertex key that is a primary's station.
pub const STATION_FLAG: u64 = 1 << 62;

/// Longest distance (metres) between two stations of a primary.
pub const STATION_STEP: f32 = 10.0;

/// Height (metres) of a bridge deck above the water surface.
pub const BRIDGE_CLEARANCE: f32 = 4.0;

/// Two street junctions on a primary closer than this (metres) are one
/// junction: the two sides of one crossing.
pub const SAME_JUNCTION: f32 = 12.0;

/// Who made a primary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PrimarySource {
    /// Given by the level file.
    Level,
    /// Drawn by the overseer.
    Drawn,
    /// A builder joining two city seeds.
    Link,
    /// A builder leading out to the map's edge.
    Exit,
    /// A builder serving built land far from every primary.
    Arterial,
}

impl PrimarySource {
    /// Lower-case name for files and the UI.
    pub fn name(self) -> &'static str {
        match self {
            PrimarySource::Level => "level",
            PrimarySource::Drawn => "drawn",
            PrimarySource::Link => "link",
            PrimarySource::Exit => "exit",
            PrimarySource::Arterial => "arterial",
        }
    }
}

/// One primary road, or one piece of a route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimaryRoad {
    /// The centreline, metres from the map's lower-left corner.
    pub points: Vec<Vec2>,
    /// The route this piece belongs to (pieces of one route share it).
    pub route: u32,
    /// Who made it.
    pub source: PrimarySource,
    /// Whether it was routed along the terrain (false: a literal polyline).
    pub routed: bool,
    /// Tick it was laid.
    pub tick: u32,
    /// Stations whose 30 m run is steeper than `max_primary_grade`: a
    /// route that found no gentler way (reported, never hidden).
    pub steep_stations: u32,
    /// Whether it was removed (its id is kept so route ids stay stable).
    pub removed: bool,
}

/// A height profile sample of a primary: distance along it, surface
/// height (deck over water), and whether it is over water.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfilePoint {
    /// Metres from the road's first point.
    pub s: f32,
    /// Road surface height, metres: the ground, or a bridge deck and its ramps.
    pub height: f32,
    /// Whether the station lies over water (on a bridge).
    pub wet: bool,
}

impl PrimaryRoad {
    /// A road through `points` (metres), standing, with no steep stations counted yet.
    pub fn new(
        points: Vec<Vec2>,
        route: u32,
        source: PrimarySource,
        routed: bool,
        tick: u32,
    ) -> Self {
        Self {
            points,
            route,
            source,
            routed,
            tick,
            steep_stations: 0,
            removed: false,
        }
    }

    /// Length of the centreline, metres.
    pub fn length(&self) -> f32 {
        crate::sim::streets::polyline_length(&self.points)
    }

    /// The stations: every vertex, and evenly spaced points at most
    /// [`STATION_STEP`] apart between them, in order.
    pub fn stations(&self) -> Vec<Vec2> {
        let mut out: Vec<Vec2> = Vec::new();
        for (j, w) in self.points.windows(2).enumerate() {
            let n = pieces(w[0], w[1]);
            for k in usize::from(j > 0)..=n {
                out.push(w[0].lerp(w[1], k as f32 / n as f32));
            }
        }
        if self.points.len() == 1 {
            out.push(self.points[0]);
        }
        out.dedup_by(|a, b| station_key(*a) == station_key(*b));
        out
    }

    /// The surface profile at every station: ground height (the water
    /// surface at least), and over water a deck [`BRIDGE_CLEARANCE`] above
    /// the water or level with the higher bank, on ramps that climb to it at
    /// `max_grade` percent.
    pub fn profile(&self, grid: &PatchGrid, water_level: f32, max_grade: f32) -> Vec<ProfilePoint> {
        let stations = self.stations();
        let mut s = 0.0;
        let mut out: Vec<ProfilePoint> = Vec::with_capacity(stations.len());
        for (k, p) in stations.iter().enumerate() {
            if k > 0 {
                s += (*p - stations[k - 1]).length();
            }
            let wet = grid.try_index(patch_of(*p)).is_some_and(|i| grid.water[i]);
            out.push(ProfilePoint {
                s,
                height: surface_at(grid, *p, water_level),
                wet,
            });
        }
        // Each run of wet stations is a bridge: its deck, then ramps.
        let slope = max_grade.max(0.1) / 100.0;
        let mut k = 0;
        let mut decks: Vec<(f32, f32, f32)> = Vec::new();
        while k < out.len() {
            if !out[k].wet {
                k += 1;
                continue;
            }
            let start = k;
            while k < out.len() && out[k].wet {
                k += 1;
            }
            let before = start.checked_sub(1).map(|b| out[b]);
            let after = out.get(k).copied();
            // The water it spans: the sea, or a lake or river at its own height.
            let water = stations[start..k]
                .iter()
                .filter_map(|p| grid.try_index(patch_of(*p)))
                .map(|i| grid.surface(i, water_level))
                .fold(f32::MIN, f32::max);
            let bank = before
                .map(|b| b.height)
                .into_iter()
                .chain(after.map(|a| a.height))
                .fold(water, f32::max);
            let deck = bank.max(water + BRIDGE_CLEARANCE);
            let from = before.map_or(out[start].s, |b| b.s);
            let to = after.map_or(out[k - 1].s, |a| a.s);
            decks.push((from, to, deck));
        }
        for point in &mut out {
            for &(from, to, deck) in &decks {
                let off = if point.s < from {
                    from - point.s
                } else if point.s > to {
                    point.s - to
                } else {
                    0.0
                };
                point.height = point.height.max(deck - off * slope);
            }
        }
        out
    }
}

/// Pieces a segment is cut into so stations lie at most [`STATION_STEP`] apart.
fn pieces(a: Vec2, b: Vec2) -> usize {
    ((b - a).length() / STATION_STEP).ceil().max(1.0) as usize
}

/// The street-graph key of a station at `p` (metres): its position to the decimetre.
pub fn station_key(p: Vec2) -> u64 {
    let q = |v: f32| ((v * 10.0).round().max(0.0) as u64) & 0xff_ffff;
    STATION_FLAG | (q(p.y) << 24) | q(p.x)
}

/// The position (metres) a station key stands for: the station's point
/// to the decimetre, whichever road made it first.
pub fn key_position(key: u64) -> Vec2 {
    let x = (key & 0xff_ffff) as f32 / 10.0;
    let y = ((key >> 24) & 0xff_ffff) as f32 / 10.0;
    Vec2::new(x, y)
}

/// Whether a street-graph key is a primary's station.
pub fn is_station(key: u64) -> bool {
    key & STATION_FLAG != 0
}

/// The patch containing point `p` (metres).
pub fn patch_of(p: Vec2) -> IVec2 {
    (p / METRES_PER_PATCH).floor().as_ivec2()
}

/// The centre of patch `p`, metres.
pub fn centre_of(p: IVec2) -> Vec2 {
    (p.as_vec2() + 0.5) * METRES_PER_PATCH
}

/// The ground surface (the water surface at least) at point `p` (metres),
/// interpolated between the patch centres around it.
pub fn surface_at(grid: &PatchGrid, p: Vec2, water_level: f32) -> f32 {
    let u = p / METRES_PER_PATCH - 0.5;
    let base = u.floor();
    let f = u - base;
    let at = |dx: i32, dy: i32| {
        let q = grid.clamp(base.as_ivec2() + IVec2::new(dx, dy));
        grid.surface(grid.index(q), water_level)
    };
    let bottom = at(0, 0) * (1.0 - f.x) + at(1, 0) * f.x;
    let top = at(0, 1) * (1.0 - f.x) + at(1, 1) * f.x;
    bottom * (1.0 - f.y) + top * f.y
}

/// The patches of the band a polyline (metres) is laid as: along each
/// segment's major axis, the two patches whose centres bracket the line in
/// every column (or row), plus the 2x2 block at every vertex. Each
/// segment's cross-sections step by at most one patch, so the band is
/// 4-connected and two patches wide. Each patch comes with the segment it
/// was found on and its parameter along it (0 to 1). On-grid patches only.
pub fn band_patches(grid: &PatchGrid, points: &[Vec2]) -> Vec<(IVec2, usize, f32)> {
    let mut out: Vec<(IVec2, usize, f32)> = Vec::new();
    let m = METRES_PER_PATCH;
    let mut push = |p: IVec2, seg: usize, t: f32| {
        if grid.contains(p) {
            out.push((p, seg, t));
        }
    };
    for (j, w) in points.windows(2).enumerate() {
        let (a, b) = (w[0] / m, w[1] / m);
        let d = b - a;
        let x_major = d.x.abs() >= d.y.abs();
        let (major, minor) = if x_major { (0, 1) } else { (1, 0) };
        let (lo, hi) = (a[major].min(b[major]), a[major].max(b[major]));
        let first = (lo - 0.5).floor() as i32;
        let last = (hi - 0.5).ceil() as i32;
        for c in first..=last {
            let centre = (c as f32 + 0.5).clamp(lo, hi);
            let t = if d[major] == 0.0 {
                0.0
            } else {
                ((centre - a[major]) / d[major]).clamp(0.0, 1.0)
            };
            let across = a[minor] + d[minor] * t;
            let r = (across - 0.5).floor() as i32;
            for rr in [r, r + 1] {
                let p = if x_major {
                    IVec2::new(c, rr)
                } else {
                    IVec2::new(rr, c)
                };
                push(p, j, t);
            }
        }
        for (end, t) in [(a, 0.0), (b, 1.0)] {
            let corner = (end - 0.5).floor().as_ivec2();
            for q in [IVec2::ZERO, IVec2::X, IVec2::Y, IVec2::ONE] {
                push(corner + q, j, t);
            }
        }
    }
    if points.len() == 1 {
        let corner = (points[0] / m - 0.5).floor().as_ivec2();
        for q in [IVec2::ZERO, IVec2::X, IVec2::Y, IVec2::ONE] {
            push(corner + q, 0, 0.0);
        }
    }
    out
}

/// A station of the street graph: where it is, the stations next to it
/// along every road through it, and the band patches nearest it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Station {
    /// Position, metres.
    pub position: Vec2,
    /// (road, index among that road's stations) of every road through it.
    on: Vec<(u32, u32)>,
    /// Band patches whose nearest station this is, sorted.
    patches: Vec<u32>,
}

/// Which band patch belongs to which station (see the module docs):
/// derived from the roads, updated road by road.
#[derive(Clone, Debug, Default)]
pub struct BandIndex {
    /// Per band patch: (distance to the station, station key, road) of
    /// every road whose band covers it.
    candidates: HashMap<u32, Vec<(f32, u64, u32)>>,
    stations: HashMap<u64, Station>,
    road_stations: Vec<Vec<u64>>,
}

impl BandIndex {
    /// The station band patch `i` belongs to, if it is a band patch.
    pub fn station_of(&self, i: usize) -> Option<u64> {
        self.candidates.get(&(i as u32)).and_then(|c| choose(c))
    }

    /// The station with key `k`.
    pub fn station(&self, k: u64) -> Option<&Station> {
        self.stations.get(&k)
    }

    /// The band patches of station `k`, sorted.
    pub fn patches_of(&self, k: u64) -> &[u32] {
        self.stations.get(&k).map_or(&[], |s| &s.patches)
    }

    /// The stations next to `k` along every road through it, sorted.
    pub fn along(&self, k: u64) -> Vec<u64> {
        let mut out = Vec::new();
        if let Some(s) = self.stations.get(&k) {
            for &(r, idx) in &s.on {
                let list = &self.road_stations[r as usize];
                if idx > 0 {
                    out.push(list[idx as usize - 1]);
                }
                if let Some(next) = list.get(idx as usize + 1) {
                    out.push(*next);
                }
            }
        }
        out.retain(|n| *n != k);
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The roads through station `k`.
    pub fn roads_at(&self, k: u64) -> impl Iterator<Item = u32> + '_ {
        self.stations
            .get(&k)
            .into_iter()
            .flat_map(|s| s.on.iter().map(|(r, _)| *r))
    }

    /// The roads whose band covers patch `i`.
    pub fn roads_covering(&self, i: usize) -> impl Iterator<Item = u32> + '_ {
        self.candidates
            .get(&(i as u32))
            .into_iter()
            .flat_map(|c| c.iter().map(|x| x.2))
    }

    fn add(&mut self, grid: &PatchGrid, r: u32, road: &PrimaryRoad) -> Vec<IVec2> {
        if self.road_stations.len() <= r as usize {
            self.road_stations.resize(r as usize + 1, Vec::new());
        }
        let keys: Vec<u64> = road.stations().iter().map(|p| station_key(*p)).collect();
        // Positions from the keys, so two roads sharing a station agree on
        // it to the bit, in whatever order they were laid.
        let stations: Vec<Vec2> = keys.iter().map(|k| key_position(*k)).collect();
        for (idx, k) in keys.iter().enumerate() {
            let s = self.stations.entry(*k).or_insert_with(|| Station {
                position: key_position(*k),
                ..Default::default()
            });
            s.on.push((r, idx as u32));
            s.on.sort_unstable();
        }
        // The first station of each segment, to find a band patch's nearest.
        let mut seg_first = Vec::new();
        let mut at = 0;
        for w in road.points.windows(2) {
            seg_first.push(at);
            at += pieces(w[0], w[1]);
        }
        let mut band: Vec<IVec2> = Vec::new();
        let mut best: HashMap<IVec2, (f32, u64)> = HashMap::new();
        for (p, seg, _) in band_patches(grid, &road.points) {
            let c = centre_of(p);
            let near = if road.points.len() < 2 {
                0
            } else {
                let (a, b) = (road.points[seg], road.points[seg + 1]);
                let n = pieces(a, b);
                let ab = b - a;
                let t = if ab.length_squared() == 0.0 {
                    0.0
                } else {
                    ((c - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                };
                // Station indices after dedup can shift by the dropped
                // duplicates; search the neighbourhood of the estimate.
                (seg_first[seg] + (t * n as f32).round() as usize).min(keys.len() - 1)
            };
            let lo = near.saturating_sub(2);
            let hi = (near + 2).min(keys.len() - 1);
            let (d, k) = (lo..=hi)
                .map(|s| ((stations[s] - c).length(), keys[s]))
                .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
                .expect("a road has a station");
            match best.get(&p) {
                Some(&(bd, bk)) if (bd, bk) <= (d, k) => {}
                _ => {
                    if !best.contains_key(&p) {
                        band.push(p);
                    }
                    best.insert(p, (d, k));
                }
            }
        }
        for p in &band {
            let i = grid.index(*p) as u32;
            let (d, k) = best[p];
            let old = self.station_of(i as usize);
            self.candidates.entry(i).or_default().push((d, k, r));
            self.moved(i, old);
        }
        self.road_stations[r as usize] = keys;
        band
    }

    fn remove(&mut self, grid: &PatchGrid, r: u32, road: &PrimaryRoad) -> Vec<IVec2> {
        let mut band: Vec<IVec2> = band_patches(grid, &road.points)
            .into_iter()
            .map(|b| b.0)
            .collect();
        band.sort_unstable_by_key(|p| (p.y, p.x));
        band.dedup();
        for p in &band {
            let i = grid.index(*p) as u32;
            let old = self.station_of(i as usize);
            if let Some(list) = self.candidates.get_mut(&i) {
                list.retain(|c| c.2 != r);
                if list.is_empty() {
                    self.candidates.remove(&i);
                }
            }
            self.moved(i, old);
        }
        let keys = std::mem::take(&mut self.road_stations[r as usize]);
        for k in keys {
            if let Some(s) = self.stations.get_mut(&k) {
                s.on.retain(|(road, _)| *road != r);
                if s.on.is_empty() && s.patches.is_empty() {
                    self.stations.remove(&k);
                }
            }
        }
        band
    }

    /// Moves band patch `i` from station `old` to the one it belongs to now.
    fn moved(&mut self, i: u32, old: Option<u64>) {
        let new = self.station_of(i as usize);
        if new == old {
            return;
        }
        if let Some(o) = old
            && let Some(s) = self.stations.get_mut(&o)
        {
            if let Ok(at) = s.patches.binary_search(&i) {
                s.patches.remove(at);
            }
            if s.on.is_empty() && s.patches.is_empty() {
                self.stations.remove(&o);
            }
        }
        if let Some(n) = new
            && let Some(s) = self.stations.get_mut(&n)
            && let Err(at) = s.patches.binary_search(&i)
        {
            s.patches.insert(at, i);
        }
    }
}

fn choose(c: &[(f32, u64, u32)]) -> Option<u64> {
    c.iter()
        .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|x| x.1)
}

/// Every primary road, the builders' plan, and the band index.
#[derive(Resource, Clone, Debug, Default, Serialize, Deserialize)]
pub struct PrimaryNetwork {
    /// Every road piece ever laid, by id (removed ones keep their place).
    pub roads: Vec<PrimaryRoad>,
    /// The builders' plan: jobs waiting, seeds joined so far.
    pub plan: plan::Planner,
    /// Routes started so far (the next route id).
    pub routes: u32,
    /// Derived from the roads; rebuilt on load.
    #[serde(skip)]
    index: BandIndex,
}

/// Why a primary could not be laid where it was asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LayError {
    /// Fewer than two points.
    #[error("a primary road needs at least two points")]
    TooShort,
    /// A point off the map.
    #[error("point ({x:.0}, {y:.0}) m lies off the map")]
    OffMap {
        /// Metres.
        x: f32,
        /// Metres.
        y: f32,
    },
    /// A building denser than the limit stands in the way.
    #[error(
        "a building of density {density} at patch ({x}, {y}) is denser than max_demolish_density ({limit})"
    )]
    Dense {
        /// Patch.
        x: i32,
        /// Patch.
        y: i32,
        /// Its density.
        density: u16,
        /// The limit.
        limit: u16,
    },
    /// Public land (a park, a civic building, a cemetery) lies in the way.
    #[error("patch ({x}, {y}) is {kind} land, which no road demolishes")]
    Public {
        /// Patch.
        x: i32,
        /// Patch.
        y: i32,
        /// Its use's name.
        kind: &'static str,
    },
    /// A no-build zone lies in the way.
    #[error("patch ({x}, {y}) is in a no-build zone")]
    NoBuild {
        /// Patch.
        x: i32,
        /// Patch.
        y: i32,
    },
    /// A stretch of water longer than the longest bridge.
    #[error(
        "a bridge of {length:.0} m near patch ({x}, {y}) is longer than max_primary_bridge ({limit:.0} m)"
    )]
    Bridge {
        /// Patch.
        x: i32,
        /// Patch.
        y: i32,
        /// Metres of water.
        length: f32,
        /// The limit, metres.
        limit: f32,
    },
}

impl PrimaryNetwork {
    /// The band index (stations and their patches).
    pub fn index(&self) -> &BandIndex {
        &self.index
    }

    /// Roads that stand, with their ids.
    pub fn live(&self) -> impl Iterator<Item = (u32, &PrimaryRoad)> + '_ {
        self.roads
            .iter()
            .enumerate()
            .filter(|(_, r)| !r.removed)
            .map(|(i, r)| (i as u32, r))
    }

    /// Rebuilds what derives from the roads after loading: the band index
    /// and the distance-to-a-primary layer. Fails, with a one-line reason,
    /// when the roads do not fit the grid (a point off the map, a band patch
    /// that is not primary road, a primary patch no band covers).
    pub fn rebuild(
        &mut self,
        grid: &mut PatchGrid,
        params: &crate::sim::params::SimParams,
    ) -> Result<(), String> {
        let (w, h) = (
            grid.width() as f32 * METRES_PER_PATCH,
            grid.height() as f32 * METRES_PER_PATCH,
        );
        for (r, road) in self.roads.iter().enumerate() {
            if road.points.len() < 2 {
                return Err(format!("primaries.roads[{r}] has fewer than two points"));
            }
            for (k, p) in road.points.iter().enumerate() {
                if !(p.x.is_finite()
                    && p.y.is_finite()
                    && p.x >= 0.0
                    && p.y >= 0.0
                    && p.x < w
                    && p.y < h)
                {
                    return Err(format!(
                        "primaries.roads[{r}].points[{k}] = ({}, {}) lies off the {w} m x {h} m map",
                        p.x, p.y
                    ));
                }
            }
            if road.route >= self.routes {
                return Err(format!(
                    "primaries.roads[{r}].route {} is not below primaries.routes {}",
                    road.route, self.routes
                ));
            }
        }
        self.reindex(grid);
        let mut band = Vec::new();
        for i in 0..grid.len() {
            let covered = self.index.candidates.contains_key(&(i as u32));
            let primary = grid.road[i] == RoadClass::Primary;
            if covered != primary {
                let p = grid.position(i);
                return Err(if primary {
                    format!(
                        "layers.road: patch ({}, {}) is primary road that no primary covers",
                        p.x, p.y
                    )
                } else {
                    format!(
                        "primaries: the band at patch ({}, {}) is not primary road in layers.road",
                        p.x, p.y
                    )
                });
            }
            if primary {
                band.push(grid.position(i));
            }
        }
        relax_primary_distance(grid, &band, primary_reach(params));
        Ok(())
    }

    /// Rebuilds the band index from the roads.
    pub fn reindex(&mut self, grid: &PatchGrid) {
        self.index = BandIndex::default();
        for r in 0..self.roads.len() {
            if !self.roads[r].removed {
                let road = self.roads[r].clone();
                self.index.add(grid, r as u32, &road);
            }
        }
    }

    /// A 64-bit digest of the roads and the plan, for determinism checks.
    pub fn digest(&self) -> u64 {
        let mut h = crate::sim::grid::Fnv64::new();
        let text = format!("{:?}|{:?}|{}", self.roads, self.plan, self.routes);
        text.bytes().for_each(|b| h.write_u8(b));
        h.finish()
    }

    /// A new route id.
    pub fn new_route(&mut self) -> u32 {
        self.routes += 1;
        self.routes - 1
    }

    /// Checks that `points` could be laid as a hand-drawn or level primary:
    /// on the map, with no no-build patch, no building denser than `limit`
    /// and no stretch of water longer than `max_bridge` metres in its band.
    pub fn check_literal(
        grid: &PatchGrid,
        points: &[Vec2],
        limit: u16,
        max_bridge: f32,
    ) -> Result<(), LayError> {
        if points.len() < 2 {
            return Err(LayError::TooShort);
        }
        let w = grid.width() as f32 * METRES_PER_PATCH;
        let h = grid.height() as f32 * METRES_PER_PATCH;
        for p in points {
            if !(p.x >= 0.0 && p.y >= 0.0 && p.x < w && p.y < h) {
                return Err(LayError::OffMap { x: p.x, y: p.y });
            }
        }
        let mut band: Vec<IVec2> = band_patches(grid, points)
            .into_iter()
            .map(|b| b.0)
            .collect();
        band.sort_unstable_by_key(|p| (p.y, p.x));
        band.dedup();
        for p in &band {
            let i = grid.index(*p);
            if grid.zone[i] == Zone::NoBuild {
                return Err(LayError::NoBuild { x: p.x, y: p.y });
            }
            if grid.land_use[i].is_public() {
                return Err(LayError::Public {
                    x: p.x,
                    y: p.y,
                    kind: grid.land_use[i].name(),
                });
            }
            if grid.land_use[i] != LandUse::Empty && grid.density[i] > limit {
                return Err(LayError::Dense {
                    x: p.x,
                    y: p.y,
                    density: grid.density[i],
                    limit,
                });
            }
        }
        // Water along the centreline, in runs.
        for w in points.windows(2) {
            let len = (w[1] - w[0]).length();
            let steps = (len / (METRES_PER_PATCH * 0.25)).ceil().max(1.0) as usize;
            let mut run = 0.0;
            for k in 0..=steps {
                let p = w[0].lerp(w[1], k as f32 / steps as f32);
                let wet = grid.try_index(patch_of(p)).is_some_and(|i| grid.water[i]);
                if wet {
                    run += len / steps as f32;
                    if run > max_bridge {
                        let q = patch_of(p);
                        return Err(LayError::Bridge {
                            x: q.x,
                            y: q.y,
                            length: run,
                            limit: max_bridge,
                        });
                    }
                } else {
                    run = 0.0;
                }
            }
        }
        Ok(())
    }

    /// Lays a road piece: records it, splits every other road it crosses
    /// or ends on (so they share a station there), and paves its band:
    /// buildings under it are demolished, tertiary roads become primary.
    /// Returns its id.
    #[allow(clippy::too_many_arguments)]
    pub fn lay(
        &mut self,
        grid: &mut PatchGrid,
        layout: &CityLayout,
        stats: &mut CityStats,
        mut road: PrimaryRoad,
        params: &crate::sim::params::SimParams,
    ) -> u32 {
        let id = self.roads.len() as u32;
        // Where it crosses or touches other roads, both get the point.
        let mut splits: Vec<(u32, usize, Vec2)> = Vec::new();
        let mut own: Vec<(usize, Vec2)> = Vec::new();
        for (r, other) in self.live() {
            for (j, w) in road.points.windows(2).enumerate() {
                for (k, v) in other.points.windows(2).enumerate() {
                    if let Some(x) = crossing(w[0], w[1], v[0], v[1]) {
                        splits.push((r, k, x));
                        own.push((j, x));
                    }
                }
            }
            // Ends of the new road on another's segment (a T-junction).
            for end in [road.points[0], road.points[road.points.len() - 1]] {
                for (k, v) in other.points.windows(2).enumerate() {
                    let d = crate::sim::streets::distance_to_segment(end, v[0], v[1]);
                    if d < 0.01 && (end - v[0]).length() > 0.01 && (end - v[1]).length() > 0.01 {
                        splits.push((r, k, end));
                    }
                }
            }
        }
        insert_points(&mut road.points, own);
        let mut by_road: HashMap<u32, Vec<(usize, Vec2)>> = HashMap::new();
        for (r, k, x) in splits {
            by_road.entry(r).or_default().push((k, x));
        }
        let mut split_roads: Vec<u32> = by_road.keys().copied().collect();
        split_roads.sort_unstable();
        for r in split_roads {
            let old = self.roads[r as usize].clone();
            let changed = self.index.remove(grid, r, &old);
            for p in changed {
                grid.note_road_change(grid.index(p) as u32);
            }
            insert_points(
                &mut self.roads[r as usize].points,
                by_road.remove(&r).unwrap_or_default(),
            );
            let new = self.roads[r as usize].clone();
            for p in self.index.add(grid, r, &new) {
                grid.note_road_change(grid.index(p) as u32);
            }
        }
        self.roads.push(road.clone());
        let band = self.index.add(grid, id, &road);
        // Streets raised or taken up here are restamped once, at the end.
        let mut unstamped = Vec::new();
        pave_band(grid, layout, stats, &band, road.tick, &mut unstamped);
        self.thin_junctions(grid, layout, params, &band, &mut unstamped);
        // Streets the band cut short leave stubs; they are taken up.
        for q in crate::sim::roads::stubs_left(grid, &band, stub_spacing(params), true) {
            if crate::sim::roads::take_up_street_unstamped(grid, layout, q) {
                unstamped.push(q);
            }
        }
        // Buildings whose lots lost their only street go with it.
        crate::sim::roads::demolish_stranded(grid, stats, &unstamped);
        crate::sim::roads::restamp_many(grid, layout, &unstamped);
        stats.road_patches = grid.road_patches.len() as u32;
        relax_primary_distance(grid, &band, primary_reach(params));
        id
    }

    /// Streets a new band runs into or alongside join it only at junctions
    /// the junction spacing apart: of the street patches touching the band,
    /// in a fixed order, each whose station lies closer than the spacing to
    /// one kept before (and is not the other side of the same crossing) is
    /// taken up, so the street ends short of the primary.
    fn thin_junctions(
        &mut self,
        grid: &mut PatchGrid,
        layout: &CityLayout,
        params: &crate::sim::params::SimParams,
        band: &[IVec2],
        unstamped: &mut Vec<IVec2>,
    ) {
        let mut contacts: Vec<(u64, u32, IVec2, Vec2)> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for b in band {
            for d in ORTHOGONAL {
                let t = *b + d;
                let Some(i) = grid.try_index(t) else { continue };
                if grid.road[i] != RoadClass::Tertiary || !seen.insert(i) {
                    continue;
                }
                if let Some(s) = contact_station(grid, self, t) {
                    contacts.push((station_key(s), i as u32, t, s));
                }
            }
        }
        contacts.sort_unstable_by_key(|c| (c.0, c.1));
        // Junctions that stand: every street patch touching a primary but
        // those still to be judged.
        let mut pending: std::collections::HashSet<IVec2> = contacts.iter().map(|c| c.2).collect();
        // A town's first streets (its seed cross) stay joined to the
        // primaries that start there.
        let reach = params.seed_road_length as i32 + 2;
        let at_seed = |t: IVec2| {
            layout
                .spawn_points
                .iter()
                .any(|s| (t - *s).abs().max_element() <= reach)
        };
        let mut cut: Vec<IVec2> = Vec::new();
        for (_, _, t, s) in contacts {
            if at_seed(t) {
                pending.remove(&t);
                continue;
            }
            let spacing = junction_spacing_at(grid, layout, params, t);
            let r = (spacing / METRES_PER_PATCH).ceil() as i32 + 4;
            let crowded = spacing > 0.0
                && grid.window(t, r).any(|q| {
                    q != t
                        && !pending.contains(&q)
                        && grid.road[grid.index(q)] == RoadClass::Tertiary
                        && contact_station(grid, self, q).is_some_and(|o| {
                            let d = (o - s).length();
                            d > SAME_JUNCTION && d < spacing - 0.5
                        })
                });
            pending.remove(&t);
            if crowded && crate::sim::roads::take_up_street_unstamped(grid, layout, t) {
                unstamped.push(t);
                cut.push(t);
                // A street that met the primary only there is cut off: it goes.
                for d in ORTHOGONAL {
                    for q in cut_off_street(grid, t + d) {
                        if crate::sim::roads::take_up_street_unstamped(grid, layout, q) {
                            unstamped.push(q);
                        }
                    }
                }
            }
        }
        // A street cut short may leave a stub past its last junction.
        let spacing = stub_spacing(params);
        if spacing > 0 && !cut.is_empty() {
            let near: Vec<IVec2> = cut
                .iter()
                .flat_map(|t| grid.window(*t, 2).collect::<Vec<_>>())
                .filter(|q| grid.road[grid.index(*q)] == RoadClass::Tertiary)
                .collect();
            for q in crate::sim::roads::stubs_left(grid, &near, spacing, false) {
                if crate::sim::roads::take_up_street_unstamped(grid, layout, q) {
                    unstamped.push(q);
                }
            }
        }
    }

    /// Removes road `r` and takes up the band patches no other road covers
    /// (the overseer's remove-road tool). Returns the patches freed.
    pub fn remove(&mut self, grid: &mut PatchGrid, layout: &CityLayout, r: u32) -> Vec<IVec2> {
        let Some(road) = self.roads.get(r as usize).filter(|x| !x.removed).cloned() else {
            return Vec::new();
        };
        let band = self.index.remove(grid, r, &road);
        self.roads[r as usize].removed = true;
        let mut freed = Vec::new();
        for p in band {
            let i = grid.index(p);
            grid.note_road_change(i as u32);
            if self.index.station_of(i).is_none() && grid.road[i] == RoadClass::Primary {
                crate::sim::roads::take_up_road(grid, layout, p);
                freed.push(p);
            }
        }
        freed
    }
}

/// Most patches of a street [`cut_off_street`] looks at: a piece larger
/// than this is taken to reach the rest of the city.
pub const CUT_OFF_LIMIT: usize = 400;

/// The street patches reached from street patch `from` (4-connected,
/// streets only) when none of them touches a primary and they number fewer
/// than [`CUT_OFF_LIMIT`]: a piece of street joined to nothing. Empty
/// otherwise. In a fixed order.
pub fn cut_off_street(grid: &PatchGrid, from: IVec2) -> Vec<IVec2> {
    let street = |p: IVec2| {
        grid.try_index(p)
            .is_some_and(|i| grid.road[i] == RoadClass::Tertiary)
    };
    if !street(from) {
        return Vec::new();
    }
    let mut seen = std::collections::HashSet::from([from]);
    let mut out = vec![from];
    let mut k = 0;
    while k < out.len() {
        let p = out[k];
        k += 1;
        for d in ORTHOGONAL {
            let q = p + d;
            if grid.is_primary_at(q) {
                return Vec::new();
            }
            if street(q) && seen.insert(q) {
                out.push(q);
                if out.len() >= CUT_OFF_LIMIT {
                    return Vec::new();
                }
            }
        }
    }
    out
}

/// Inserts points into a polyline on the segments given (segment index,
/// point), in order along each segment, skipping points at a vertex.
fn insert_points(points: &mut Vec<Vec2>, mut at: Vec<(usize, Vec2)>) {
    let base = points.clone();
    at.sort_by(|x, y| {
        x.0.cmp(&y.0).then_with(|| {
            let a = base[x.0];
            (x.1 - a).length().total_cmp(&(y.1 - a).length())
        })
    });
    let mut out = Vec::with_capacity(points.len() + at.len());
    let mut next = at.into_iter().peekable();
    for (j, p) in base.iter().enumerate() {
        out.push(*p);
        while let Some(&(seg, x)) = next.peek() {
            if seg != j {
                break;
            }
            next.next();
            let last = *out.last().expect("pushed");
            let end = base.get(j + 1).copied().unwrap_or(last);
            if (x - last).length() > 0.01 && (x - end).length() > 0.01 {
                out.push(x);
            }
        }
    }
    *points = out;
}

/// Where segments `a`-`b` and `c`-`d` cross, strictly inside both.
fn crossing(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> Option<Vec2> {
    let r = b - a;
    let s = d - c;
    let den = r.perp_dot(s);
    if den.abs() < 1e-6 {
        return None;
    }
    let t = (c - a).perp_dot(s) / den;
    let u = (c - a).perp_dot(r) / den;
    let eps = 1e-4;
    (t > eps && t < 1.0 - eps && u > eps && u < 1.0 - eps).then(|| a + r * t)
}

/// Paves band patches as primary road: demolishes what stands there,
/// raises tertiary patches to primary, lays the rest.
fn pave_band(
    grid: &mut PatchGrid,
    layout: &CityLayout,
    stats: &mut CityStats,
    band: &[IVec2],
    tick: u32,
    unstamped: &mut Vec<IVec2>,
) {
    for &p in band {
        let i = grid.index(p);
        if grid.land_use[i] != LandUse::Empty {
            demolish_plot(grid, stats, i);
        }
        match grid.road[i] {
            RoadClass::Primary => {}
            RoadClass::Tertiary => {
                crate::sim::roads::raise_to_primary_unstamped(grid, p);
                unstamped.push(p);
            }
            RoadClass::None => lay_road(grid, layout, p, RoadClass::Primary, tick),
        }
    }
    stats.road_patches = grid.road_patches.len() as u32;
}

/// Lowers the distance-to-a-primary layer around new band patches (an
/// 8-connected chamfer distance in tenths of a patch, up to `reach`).
pub fn relax_primary_distance(grid: &mut PatchGrid, band: &[IVec2], reach: u16) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let mut heap: BinaryHeap<Reverse<(u16, u32)>> = BinaryHeap::new();
    for p in band {
        let i = grid.index(*p);
        if grid.primary_distance[i] > 0 {
            grid.primary_distance[i] = 0;
        }
        heap.push(Reverse((0, i as u32)));
    }
    while let Some(Reverse((d, i))) = heap.pop() {
        if d > grid.primary_distance[i as usize] {
            continue;
        }
        let p = grid.position(i as usize);
        for dir in crate::sim::grid::NEIGHBOURS_8 {
            let step = if dir.x != 0 && dir.y != 0 { 14 } else { 10 };
            let nd = d.saturating_add(step);
            if nd > reach {
                continue;
            }
            if let Some(j) = grid.try_index(p + dir)
                && nd < grid.primary_distance[j]
            {
                grid.primary_distance[j] = nd;
                heap.push(Reverse((nd, j as u32)));
            }
        }
    }
}

/// How long a stub the laying of a primary takes up (0: none), as
/// `stubs_pruned` and `min_intersection_spacing` say.
pub fn stub_spacing(params: &crate::sim::params::SimParams) -> i32 {
    if params.stubs_pruned {
        params.min_intersection_spacing as i32
    } else {
        0
    }
}

/// The reach of the distance-to-a-primary layer, tenths of a patch: the
/// whole `primary_spacing`.
pub fn primary_reach(params: &crate::sim::params::SimParams) -> u16 {
    ((params.primary_spacing / METRES_PER_PATCH) * 10.0)
        .ceil()
        .clamp(10.0, 60_000.0) as u16
}

/// Whether a street junction at contact patch `c` (a tertiary patch, laid
/// or about to be, next to a band patch) would lie within `spacing` metres
/// along a primary of another junction (closer than [`SAME_JUNCTION`] is
/// the other side of the same crossing), or of one of the patches `also`.
pub fn junction_crowded(
    grid: &PatchGrid,
    network: &PrimaryNetwork,
    c: IVec2,
    spacing: f32,
    also: &[IVec2],
) -> bool {
    let Some(key) = contact_key(grid, network, c) else {
        return false;
    };
    let here = key_position(key);
    let near = |s: Vec2| {
        let d = (s - here).length();
        d > SAME_JUNCTION && d < spacing - 0.5
    };
    // Every street patch in reach, whatever road its band patch is of (the
    // exact test; the path search's quicker walk is [`junction_near`]).
    let r = (spacing / METRES_PER_PATCH).ceil() as i32 + 4;
    grid.window(c, r).any(|q| {
        q != c
            && grid.road[grid.index(q)] == RoadClass::Tertiary
            && contact_station(grid, network, q).is_some_and(near)
    }) || also
        .iter()
        .filter_map(|q| contact_key(grid, network, *q))
        .any(|k| near(key_position(k)))
}

/// Whether a street junction stands within `spacing` metres of station
/// `key` (and farther than [`SAME_JUNCTION`]), but at patch `skip`: the
/// stations within that distance along the primaries through `key` are
/// walked, and the street patches touching their band patches looked at.
/// Quick, for the path search's goal test; a junction at a band patch of a
/// road not joined to these within reach is left to [`junction_crowded`].
pub fn junction_near(
    grid: &PatchGrid,
    network: &PrimaryNetwork,
    key: u64,
    spacing: f32,
    skip: IVec2,
) -> bool {
    let here = key_position(key);
    let index = &network.index;
    let mut seen: std::collections::HashSet<u64> = std::collections::HashSet::from([key]);
    let mut stack = vec![key];
    while let Some(k) = stack.pop() {
        for &b in index.patches_of(k) {
            let b = grid.position(b as usize);
            for d in ORTHOGONAL {
                let t = b + d;
                if t == skip
                    || grid
                        .try_index(t)
                        .is_none_or(|i| grid.road[i] != RoadClass::Tertiary)
                {
                    continue;
                }
                if let Some(o) = contact_key(grid, network, t) {
                    let dist = (key_position(o) - here).length();
                    if dist > SAME_JUNCTION && dist < spacing - 0.5 {
                        return true;
                    }
                }
            }
        }
        for n in index.along(k) {
            if (key_position(n) - here).length() < spacing + STATION_STEP && seen.insert(n) {
                stack.push(n);
            }
        }
    }
    false
}

/// The station (key) a street at patch `c` meets a primary at: the nearest
/// station of the band patches 4-adjacent to it (lowest key on ties).
pub fn contact_key(grid: &PatchGrid, network: &PrimaryNetwork, c: IVec2) -> Option<u64> {
    let centre = centre_of(c);
    ORTHOGONAL
        .iter()
        .filter_map(|d| grid.try_index(c + *d))
        .filter(|j| grid.road[*j] == RoadClass::Primary)
        .filter_map(|j| network.index.station_of(j))
        .map(|k| ((key_position(k) - centre).length(), k))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, k)| k)
}

/// The station (position) a street at patch `c` meets a primary at (see [`contact_key`]).
pub fn contact_station(grid: &PatchGrid, network: &PrimaryNetwork, c: IVec2) -> Option<Vec2> {
    contact_key(grid, network, c).map(key_position)
}

/// The spacing (metres) street junctions keep along a primary at patch
/// `p`: `primary_junction_spacing`, or the grid spacing on grid-styled land.
pub fn junction_spacing_at(
    grid: &PatchGrid,
    layout: &CityLayout,
    params: &crate::sim::params::SimParams,
    p: IVec2,
) -> f32 {
    let style = crate::sim::roads::style_at(grid, layout, params, grid.index(p));
    if style.is_organic() {
        params.primary_junction_spacing
    } else {
        params
            .primary_junction_spacing
            .min(style.grid_spacing as f32 * METRES_PER_PATCH)
    }
}
