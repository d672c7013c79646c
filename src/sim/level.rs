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
    /// Grid size in patches, (width, height); each side 8 to 4096. Default
    /// (256, 256), or for a heightmap its extent in metres over 10 m a
    /// patch, keeping its aspect.
    #[serde(default = "size_from_terrain")]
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
            size: DEFAULT_SIZE,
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

/// The size a level file leaves out: filled in from the terrain when the
/// level is read ([`DEFAULT_SIZE`] for generated terrain, the image's
/// extent for a heightmap).
pub const SIZE_FROM_TERRAIN: (u32, u32) = (0, 0);

/// Map size of a level with generated terrain that gives none.
pub const DEFAULT_SIZE: (u32, u32) = (256, 256);

fn size_from_terrain() -> (u32, u32) {
    SIZE_FROM_TERRAIN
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
    /// Terrain read from an elevation image (boxed: it is much the larger).
    Heightmap(Box<HeightmapTerrain>),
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

/// Terrain from an elevation image: a grayscale or RGB picture, a web
/// elevation tile (Terrarium or Mapbox Terrain-RGB) or a 32-bit float
/// GeoTIFF, in its own units, cropped and resampled to the grid. The model
/// never reads files: `io::dem` reads the image (and the water mask) into
/// [`HeightmapTerrain::samples`] when `io::level` loads the level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightmapTerrain {
    /// Path of the image, relative to the level file.
    pub path: PathBuf,
    /// How the pixels encode height. Default `Auto`: a TIFF is read as a
    /// GeoTIFF, any other image as grayscale (RGB by luminance).
    #[serde(default)]
    pub encoding: HeightEncoding,
    /// Metres of white in a plain grayscale image (black is 0 m): its
    /// relief scale. Leave it out for data in metres (Terrarium,
    /// Terrain-RGB, GeoTIFF, or `metres: true`). Default 60 for plain images.
    #[serde(default)]
    pub relief: Option<f32>,
    /// A grayscale image whose values are metres (one unit, one metre)
    /// rather than a picture scaled by `relief`. Default false.
    #[serde(default)]
    pub metres: bool,
    /// Ground size of one pixel, metres. Default: from the GeoTIFF's pixel
    /// scale, or from `tile`, or 10 (one pixel a patch).
    #[serde(default)]
    pub metres_per_pixel: Option<f32>,
    /// The web map tile the image is (Terrarium and Terrain-RGB tiles): its
    /// zoom and latitude give the metres per pixel.
    #[serde(default)]
    pub tile: Option<WebTile>,
    /// The part of the image to use, in pixels: (x0, y0, x1, y1), x1 and y1
    /// exclusive. Default: the whole image.
    #[serde(default)]
    pub crop: Option<(u32, u32, u32, u32)>,
    /// Sea level as a fraction of the height range: of the relief for plain
    /// images (0 black, 1 white), of the lowest to highest point for data
    /// in metres. Give this or `sea_level`. Default 0.3 for plain images.
    #[serde(default)]
    pub water_level: Option<f32>,
    /// Sea level in metres (data in metres only). Default 0 m for data in
    /// metres: land below it is sea.
    #[serde(default)]
    pub sea_level: Option<f32>,
    /// A water mask image (any size; resampled by nearest pixel; light is
    /// water), relative to the level file: its water stands at the height
    /// the elevation data gives there (the surface, as real DEMs record
    /// it), above the sea or not. Default: none.
    #[serde(default)]
    pub water_mask: Option<PathBuf>,
    /// Fill the elevation data's closed basins with lakes at their spill
    /// height. Default: none.
    #[serde(default)]
    pub lakes: Option<Lakes>,
    /// Draw the rivers the elevation data's drainage makes, at their own
    /// heights. Default: none.
    #[serde(default)]
    pub rivers: Option<Rivers>,
    /// The image's samples, once read (not part of the level file).
    #[serde(skip)]
    pub samples: Option<HeightSamples>,
    /// The water mask's samples, once read (not part of the level file).
    #[serde(skip)]
    pub mask: Option<MaskSamples>,
}

impl HeightmapTerrain {
    /// A plain grayscale image scaled by `relief`, sea at `water_level`.
    pub fn plain(path: PathBuf, water_level: f32, relief: f32) -> Self {
        Self {
            path,
            encoding: HeightEncoding::Auto,
            relief: Some(relief),
            metres: false,
            metres_per_pixel: None,
            tile: None,
            crop: None,
            water_level: Some(water_level),
            sea_level: None,
            water_mask: None,
            lakes: None,
            rivers: None,
            samples: None,
            mask: None,
        }
    }

    /// Whether the elevations are metres as stored, not a picture scaled by a relief.
    pub fn in_metres(&self) -> bool {
        self.metres
            || matches!(
                self.encoding,
                HeightEncoding::Terrarium | HeightEncoding::TerrainRgb | HeightEncoding::GeoTiff
            )
            || self.samples.as_ref().is_some_and(|s| s.metres)
    }
}

/// How an elevation image stores height.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum HeightEncoding {
    /// A TIFF is a GeoTIFF; any other image is `Gray`.
    #[default]
    Auto,
    /// Grayscale (8 or 16 bit), or RGB by luminance: black 0, white the relief.
    Gray,
    /// Mapzen Terrarium tiles: metres = R × 256 + G + B / 256 − 32768.
    Terrarium,
    /// Mapbox Terrain-RGB tiles: metres = −10000 + (R × 65536 + G × 256 + B) × 0.1.
    TerrainRgb,
    /// A single-band GeoTIFF of elevations in metres (32-bit float, or integers).
    GeoTiff,
}

/// A web mercator map tile: its zoom and latitude give its ground resolution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebTile {
    /// Zoom level, 0 to 24.
    pub zoom: u32,
    /// Latitude of the tile's centre, degrees (−85 to 85).
    pub latitude: f64,
    /// Pixels across the tile: 256 or 512. Default 256.
    #[serde(default = "default_tile_pixels")]
    pub pixels: u32,
}

fn default_tile_pixels() -> u32 {
    256
}

impl WebTile {
    /// Ground metres per pixel: the equator's 40,075,016.686 m over the
    /// tile pixels at this zoom, times the cosine of the latitude.
    pub fn metres_per_pixel(&self) -> f64 {
        // libm: the same figure on every platform (it sets the map's size).
        40_075_016.686 * libm::cos(self.latitude.to_radians())
            / (self.pixels as f64 * (1u64 << self.zoom) as f64)
    }
}

/// Which closed basins of the elevation data become lakes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Lakes {
    /// A patch is lake where its basin's spill height stands at least this
    /// many metres above it. Default 1.
    pub min_depth: f32,
    /// Lakes smaller than this many patches stay dry. Default 20 (0.2 ha).
    pub min_patches: u32,
}

impl Default for Lakes {
    fn default() -> Self {
        Self {
            min_depth: 1.0,
            min_patches: 20,
        }
    }
}

/// Which patches of the elevation data's drainage become rivers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rivers {
    /// A patch is river where at least this many km² drain through it.
    /// Default 2.
    pub min_catchment_km2: f32,
    /// Depth of a river's bed below the ground, metres. Default 1.5.
    pub depth: f32,
}

impl Default for Rivers {
    fn default() -> Self {
        Self {
            min_catchment_km2: 2.0,
            depth: 1.5,
        }
    }
}

/// The elevation image's samples, as read: raw values (0 to 65535 for
/// plain images, metres otherwise), with what the file said of itself.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightSamples {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// One value per pixel, row-major, the top row first (north).
    pub values: Vec<f32>,
    /// Whether the values are metres (Terrarium, Terrain-RGB, GeoTIFF).
    pub metres: bool,
    /// Ground metres per pixel (across, down) that the file gives (a
    /// GeoTIFF's pixel scale, converted from degrees at its latitude when
    /// its coordinates are geographic).
    pub pixel_metres: Option<(f64, f64)>,
    /// What reading found worth saying (voids filled, degrees converted).
    pub notes: Vec<String>,
}

/// A water mask's samples, as read.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskSamples {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Whether each pixel is water, row-major.
    pub water: Vec<bool>,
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
        if self.size == SIZE_FROM_TERRAIN {
            return Err(
                "size is left to the heightmap, which has not been read (levels with heightmaps are loaded by io::level)"
                    .into(),
            );
        }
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
            TerrainSource::Heightmap(hm) => check_heightmap(hm)?,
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

fn check_heightmap(hm: &HeightmapTerrain) -> Result<(), String> {
    if let Some(f) = hm.water_level {
        check_water_level(f)?;
    }
    if let Some(r) = hm.relief {
        check_relief(r)?;
    }
    let metres = hm.in_metres();
    if hm.water_level.is_some() && hm.sea_level.is_some() {
        return Err(
            "terrain gives both water_level and sea_level (expected one: a fraction or metres)"
                .into(),
        );
    }
    if let Some(m) = hm.sea_level
        && (!m.is_finite() || m.abs() > MAX_ELEVATION_METRES)
    {
        return Err(format!(
            "terrain.sea_level = {m} is out of range (expected -{MAX_ELEVATION_METRES} to {MAX_ELEVATION_METRES} metres)"
        ));
    }
    // Until the image is read, an `Auto` encoding may yet prove to be metres.
    let known = hm.encoding != HeightEncoding::Auto || hm.samples.is_some() || hm.metres;
    if metres && hm.relief.is_some() {
        return Err(
            "terrain.relief scales plain images; this heightmap's values are metres (leave relief out)"
                .into(),
        );
    }
    if known && !metres && hm.sea_level.is_some() {
        return Err(
            "terrain.sea_level is in metres, but this heightmap is a plain image scaled by relief (give water_level, 0.0 to 1.0)"
                .into(),
        );
    }
    if hm.metres && hm.encoding != HeightEncoding::Auto && hm.encoding != HeightEncoding::Gray {
        return Err(format!(
            "terrain.metres applies to grayscale images, not {:?} (whose values are metres already)",
            hm.encoding
        ));
    }
    if let Some(m) = hm.metres_per_pixel
        && (!m.is_finite() || !(0.01..=100_000.0).contains(&m))
    {
        return Err(format!(
            "terrain.metres_per_pixel = {m} is out of range (expected 0.01 to 100000)"
        ));
    }
    if let Some(t) = &hm.tile {
        if hm.metres_per_pixel.is_some() {
            return Err("terrain gives both tile and metres_per_pixel (expected one)".into());
        }
        if t.zoom > 24 {
            return Err(format!(
                "terrain.tile.zoom = {} is out of range (expected 0 to 24)",
                t.zoom
            ));
        }
        if !t.latitude.is_finite() || t.latitude.abs() > 85.0 {
            return Err(format!(
                "terrain.tile.latitude = {} is out of range (expected -85 to 85 degrees)",
                t.latitude
            ));
        }
        if t.pixels != 256 && t.pixels != 512 {
            return Err(format!(
                "terrain.tile.pixels = {} is out of range (expected 256 or 512)",
                t.pixels
            ));
        }
    }
    if let Some((x0, y0, x1, y1)) = hm.crop
        && (x0 >= x1 || y0 >= y1)
    {
        return Err(format!(
            "terrain.crop = ({x0}, {y0}, {x1}, {y1}) is empty (expected x0 < x1 and y0 < y1)"
        ));
    }
    if let Some(r) = &hm.rivers {
        if !r.min_catchment_km2.is_finite() || !(0.01..=100_000.0).contains(&r.min_catchment_km2) {
            return Err(format!(
                "terrain.rivers.min_catchment_km2 = {} is out of range (expected 0.01 to 100000)",
                r.min_catchment_km2
            ));
        }
        if !r.depth.is_finite() || !(0.0..=100.0).contains(&r.depth) {
            return Err(format!(
                "terrain.rivers.depth = {} is out of range (expected 0 to 100 metres)",
                r.depth
            ));
        }
    }
    if let Some(l) = &hm.lakes {
        if !l.min_depth.is_finite() || !(0.01..=1000.0).contains(&l.min_depth) {
            return Err(format!(
                "terrain.lakes.min_depth = {} is out of range (expected 0.01 to 1000 metres)",
                l.min_depth
            ));
        }
        if l.min_patches > 1_000_000 {
            return Err(format!(
                "terrain.lakes.min_patches = {} is out of range (expected 0 to 1000000)",
                l.min_patches
            ));
        }
    }
    Ok(())
}

/// Largest height, either sign, a level's sea level may stand at, metres.
pub const MAX_ELEVATION_METRES: f32 = 20_000.0;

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
