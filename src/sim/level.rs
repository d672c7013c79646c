//! The description of a city to found: grid size, terrain, city seeds,
//! painted regions and model parameters, with the one check of every value.
//!
//! This is the model's type; `io::level` reads and writes it as the RON
//! files in `levels/` (and reads heightmap images into it).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::sim::grid::{MAX_GRID_SIDE, Zone};
use crate::sim::params::{MAX_CITY_SEEDS, MAX_COORDINATE, RoadStyle, SimParams, check_coordinate};

/// A whole level as written in a `.ron` file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Level {
    /// Display name. Default: "Untitled".
    pub name: String,
    /// Grid size in patches, (width, height). Default (256, 256); each side 8 to 4096.
    pub size: (u32, u32),
    /// Seed of every random choice the agents make. Default 1.
    pub seed: u64,
    /// Where the terrain comes from. Default: generated hills with a coast.
    pub terrain: TerrainSource,
    /// Where cities start growing, as (x, y) patches. Default: the middle of the map.
    pub city_seeds: Vec<(i32, i32)>,
    /// Model parameters; any left out keep their defaults.
    pub params: SimParams,
    /// Regions with their own road style (e.g. a gridded downtown in an organic city).
    pub road_regions: Vec<RoadRegion>,
    /// Regions painted with a land-use zone or as no-build.
    pub zones: Vec<ZoneRegion>,
    /// Primary roads the level lays (or routes) when the city is founded.
    /// Default: none.
    pub primary_roads: Vec<LevelPrimary>,
    /// What loading changed in the file's fields (an older field migrated),
    /// for the player; never written.
    #[serde(skip)]
    pub notes: Vec<String>,
}

impl Default for Level {
    fn default() -> Self {
        Self {
            name: "Untitled".into(),
            size: (256, 256),
            seed: 1,
            terrain: TerrainSource::Generated(GeneratedTerrain::default()),
            city_seeds: Vec::new(),
            params: SimParams::default(),
            road_regions: Vec::new(),
            zones: Vec::new(),
            primary_roads: Vec::new(),
            notes: Vec::new(),
        }
    }
}

/// Most primary roads a level may give, and most points in one.
pub const MAX_LEVEL_PRIMARIES: usize = 64;
/// Most points of one level primary.
pub const MAX_PRIMARY_POINTS: usize = 1000;

/// A primary road given by the level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct LevelPrimary {
    /// Its points, (x, y) in metres from the map's lower-left corner (10 m
    /// a patch): at least two.
    pub points: Vec<(f32, f32)>,
    /// false: laid as the literal polyline through the points; true:
    /// routed along the terrain from each point to the next by a builder.
    /// Default false.
    pub routed: bool,
}

/// The terrain of a level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TerrainSource {
    /// Terrain generated from fractal noise.
    Generated(GeneratedTerrain),
    /// Terrain read from a grayscale PNG heightmap.
    Heightmap(HeightmapTerrain),
}

/// Fractal-noise terrain, with optional coast, lakes and river.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratedTerrain {
    /// Noise seed. Default 7.
    pub seed: u32,
    /// Octaves of fractal noise, 1 to 12. Default 5.
    pub octaves: u32,
    /// Base frequency: hills across the map. Default 3.0.
    pub frequency: f64,
    /// Height (0..1 of the relief) below which land is water. Default 0.3.
    pub water_level: f32,
    /// Height in metres of the highest point. Default 60.
    pub relief: f32,
    /// Which edge of the map slopes down into the sea, if any. Default: none.
    pub coast: Option<Edge>,
    /// A river carved across the map, if any. Default: none.
    pub river: Option<River>,
}

impl Default for GeneratedTerrain {
    fn default() -> Self {
        Self {
            seed: 7,
            octaves: 5,
            frequency: 3.0,
            water_level: 0.3,
            relief: 60.0,
            coast: None,
            river: None,
        }
    }
}

/// A map edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Edge {
    /// The edge at y = 0.
    North,
    /// The edge at y = height - 1.
    South,
    /// The edge at x = width - 1.
    East,
    /// The edge at x = 0.
    West,
}

/// A meandering river across the map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct River {
    /// Width of the channel in patches. Default 4.
    pub width: f32,
    /// Whether it flows north to south (true) or west to east (false). Default true.
    pub north_south: bool,
    /// How far it meanders, as a fraction of the map size. Default 0.15.
    pub meander: f32,
    /// Whether it runs diagonally, from the map's corner at (0, 0) to the
    /// opposite one (then `north_south` is ignored). Default false.
    pub diagonal: bool,
}

impl Default for River {
    fn default() -> Self {
        Self {
            width: 4.0,
            north_south: true,
            meander: 0.15,
            diagonal: false,
        }
    }
}

/// Terrain from a grayscale heightmap image (8 or 16 bit PNG), resampled to
/// the grid size. The model never reads files: `io::level` reads the image
/// into [`HeightmapTerrain::samples`] when it loads the level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightmapTerrain {
    /// Path of the image, relative to the level file.
    pub path: PathBuf,
    /// The image's heights, once read (not part of the level file).
    #[serde(skip)]
    pub samples: Option<HeightSamples>,
    /// Height (0..1 of the relief) below which land is water.
    pub water_level: f32,
    /// Height in metres of white. Default 60.
    #[serde(default = "default_relief")]
    pub relief: f32,
}

fn default_relief() -> f32 {
    60.0
}

/// Heights of a heightmap image, row by row, 0 (black) to 65535 (white).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightSamples {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// One height per pixel, row-major.
    pub pixels: Vec<u16>,
}

/// An area of the map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Area {
    /// Patches with min <= (x, y) <= max.
    Rect {
        /// Lowest corner, inclusive.
        min: (i32, i32),
        /// Highest corner, inclusive.
        max: (i32, i32),
    },
    /// Patches within `radius` of `centre`.
    Circle {
        /// Centre patch.
        centre: (i32, i32),
        /// Radius in patches.
        radius: f32,
    },
}

impl Area {
    /// Patches of the area's bounding box that lie on a `w` x `h` map.
    pub fn box_on_map(&self, w: u32, h: u32) -> u64 {
        let (lo, hi) = match self {
            Area::Rect { min, max } => (*min, *max),
            Area::Circle { centre, radius } => {
                let r = radius.ceil() as i32;
                ((centre.0 - r, centre.1 - r), (centre.0 + r, centre.1 + r))
            }
        };
        let span = |a: i32, b: i32, side: u32| {
            let (a, b) = (a.max(0) as i64, b.min(side as i32 - 1) as i64);
            (b - a + 1).max(0) as u64
        };
        span(lo.0, hi.0, w) * span(lo.1, hi.1, h)
    }

    /// Whether patch (x, y) lies in the area.
    pub fn contains(&self, x: i32, y: i32) -> bool {
        match self {
            Area::Rect { min, max } => x >= min.0 && y >= min.1 && x <= max.0 && y <= max.1,
            Area::Circle { centre, radius } => {
                let (dx, dy) = ((x - centre.0) as f32, (y - centre.1) as f32);
                dx * dx + dy * dy <= radius * radius
            }
        }
    }
}

/// A region of the map with its own road style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadRegion {
    /// Where the style applies.
    pub area: Area,
    /// The style there.
    pub style: RoadStyle,
}

/// A region painted with a zone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneRegion {
    /// Where the zone applies.
    pub area: Area,
    /// The zone painted there.
    pub zone: Zone,
}

impl Level {
    /// The city seeds, or the middle of the map when the level gives none.
    pub fn seeds(&self) -> Vec<(i32, i32)> {
        if self.city_seeds.is_empty() {
            vec![(self.size.0 as i32 / 2, self.size.1 as i32 / 2)]
        } else {
            self.city_seeds.clone()
        }
    }

    /// Checks sizes, seeds and every parameter; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let (w, h) = self.size;
        for (name, side) in [("width", w), ("height", h)] {
            if !(8..=MAX_GRID_SIDE).contains(&side) {
                return Err(format!(
                    "size {name} = {side} is out of range (expected 8 to {MAX_GRID_SIDE})"
                ));
            }
        }
        if self.city_seeds.len() > MAX_CITY_SEEDS {
            return Err(format!(
                "city_seeds lists {} seeds (expected at most {MAX_CITY_SEEDS})",
                self.city_seeds.len()
            ));
        }
        for (i, &(x, y)) in self.seeds().iter().enumerate() {
            if x < 0 || y < 0 || x as u32 >= w || y as u32 >= h {
                return Err(format!(
                    "city_seeds[{i}] = ({x}, {y}) is outside the {w}x{h} map"
                ));
            }
        }
        match &self.terrain {
            TerrainSource::Generated(g) => {
                if !(1..=12).contains(&g.octaves) {
                    return Err(format!(
                        "terrain.octaves = {} is out of range (expected 1 to 12)",
                        g.octaves
                    ));
                }
                if !g.frequency.is_finite() || g.frequency <= 0.0 || g.frequency > 1000.0 {
                    return Err(format!(
                        "terrain.frequency = {} is out of range (expected above 0, at most 1000)",
                        g.frequency
                    ));
                }
                check_water_level(g.water_level)?;
                check_relief(g.relief)?;
                if let Some(r) = &g.river {
                    if !r.width.is_finite() || r.width <= 0.0 || r.width > 256.0 {
                        return Err(format!(
                            "terrain.river.width = {} is out of range (expected above 0, at most 256 patches)",
                            r.width
                        ));
                    }
                    if !r.meander.is_finite() || r.meander.abs() > 1.0 {
                        return Err(format!(
                            "terrain.river.meander = {} is out of range (expected -1 to 1)",
                            r.meander
                        ));
                    }
                }
            }
            TerrainSource::Heightmap(hm) => {
                check_water_level(hm.water_level)?;
                check_relief(hm.relief)?;
            }
        }
        if self.primary_roads.len() > MAX_LEVEL_PRIMARIES {
            return Err(format!(
                "primary_roads lists {} roads (expected at most {MAX_LEVEL_PRIMARIES})",
                self.primary_roads.len()
            ));
        }
        let (wm, hm) = (w as f32 * 10.0, h as f32 * 10.0);
        for (i, road) in self.primary_roads.iter().enumerate() {
            if !(2..=MAX_PRIMARY_POINTS).contains(&road.points.len()) {
                return Err(format!(
                    "primary_roads[{i}].points has {} points (expected 2 to {MAX_PRIMARY_POINTS})",
                    road.points.len()
                ));
            }
            for (k, &(x, y)) in road.points.iter().enumerate() {
                if !(x.is_finite() && y.is_finite() && x >= 0.0 && y >= 0.0 && x < wm && y < hm) {
                    return Err(format!(
                        "primary_roads[{i}].points[{k}] = ({x}, {y}) is outside the map (expected 0 to {wm} m across, 0 to {hm} m down)"
                    ));
                }
            }
        }
        for (i, region) in self.road_regions.iter().enumerate() {
            region.style.validate(&format!("road_regions[{i}].style"))?;
            check_area(&region.area, &format!("road_regions[{i}]"))?;
        }
        if self.road_regions.len() > 250 {
            return Err("at most 250 road_regions are supported".into());
        }
        for (i, region) in self.zones.iter().enumerate() {
            check_area(&region.area, &format!("zones[{i}]"))?;
        }
        if self.zones.len() > MAX_ZONES {
            return Err(format!("at most {MAX_ZONES} zones are supported"));
        }
        // Painting the regions at founding visits each one's box on the map:
        // bound the sum, so no level takes long to found.
        let painted: u64 = self
            .road_regions
            .iter()
            .map(|r| &r.area)
            .chain(self.zones.iter().map(|z| &z.area))
            .map(|a| a.box_on_map(w, h))
            .sum();
        let limit = MAX_PAINTED_MAPS * w as u64 * h as u64;
        if painted > limit {
            return Err(format!(
                "road_regions and zones cover {painted} patches in all (expected at most {MAX_PAINTED_MAPS} times the map, {limit})"
            ));
        }
        self.params.validate()
    }
}

fn check_water_level(level: f32) -> Result<(), String> {
    if !level.is_finite() || !(0.0..=1.0).contains(&level) {
        return Err(format!(
            "terrain.water_level = {level} is outside the terrain (expected 0.0 to 1.0)"
        ));
    }
    Ok(())
}

fn check_relief(relief: f32) -> Result<(), String> {
    if !relief.is_finite() || relief <= 0.0 || relief > 10_000.0 {
        return Err(format!(
            "terrain.relief = {relief} is out of range (expected above 0, at most 10000 metres)"
        ));
    }
    Ok(())
}

/// Most zone regions a level may give.
pub const MAX_ZONES: usize = 1000;

/// Road regions and zones together may cover at most this many times the map.
pub const MAX_PAINTED_MAPS: u64 = 16;

fn check_area(area: &Area, name: &str) -> Result<(), String> {
    match area {
        Area::Circle { centre, radius } => {
            if !radius.is_finite() || *radius < 0.0 || *radius > MAX_COORDINATE as f32 {
                return Err(format!(
                    "{name}.area radius = {radius} must be a number from 0 to {MAX_COORDINATE}"
                ));
            }
            check_coordinate(&format!("{name}.area centre"), *centre)
        }
        Area::Rect { min, max } => {
            check_coordinate(&format!("{name}.area min"), *min)?;
            check_coordinate(&format!("{name}.area max"), *max)
        }
    }
}
