//! The one palette of the city: land uses, roads, land and water, read by
//! the top-down map (`io::map`) and the 3D view alike.

use crate::sim::grid::{LandUse, PatchGrid, RoadClass};

/// Colour of residential buildings at the lowest density.
pub const RESIDENTIAL: [u8; 3] = [178, 34, 34];
/// Colour of commercial buildings at the lowest density.
pub const COMMERCIAL: [u8; 3] = [40, 80, 220];
/// Colour of industrial buildings at the lowest density.
pub const INDUSTRIAL: [u8; 3] = [140, 90, 170];
/// Colour of parks.
pub const PARK: [u8; 3] = [110, 200, 70];
/// Colour of civic buildings (the town hall, schools).
pub const CIVIC: [u8; 3] = [235, 185, 40];
/// Colour of cemeteries.
pub const CEMETERY: [u8; 3] = [150, 160, 140];
/// Colour of tertiary roads.
pub const ROAD: [u8; 3] = [118, 118, 118];
/// Colour of primary roads.
pub const PRIMARY_ROAD: [u8; 3] = [70, 70, 70];
/// Colour of pavements (and kerbs) either side of a carriageway.
pub const PAVEMENT: [u8; 3] = [172, 168, 158];
/// Colour of a primary road's centre line.
pub const CENTRE_LINE: [u8; 3] = [236, 232, 214];
/// Colour of bridge decks' sides, ramps' walls and piers (concrete).
pub const BRIDGE: [u8; 3] = [150, 146, 138];
/// Colour of tree trunks.
pub const TRUNK: [u8; 3] = [92, 70, 50];
/// Colour of broadleaf crowns.
pub const BROADLEAF: [u8; 3] = [58, 122, 46];
/// Colour of conifer crowns.
pub const CONIFER: [u8; 3] = [34, 84, 44];
/// Colour of low land.
pub const LAND_LOW: [u8; 3] = [62, 110, 48];
/// Colour of high land.
pub const LAND_HIGH: [u8; 3] = [168, 196, 128];
/// Colour of shallow water.
pub const WATER_SHALLOW: [u8; 3] = [52, 92, 150];
/// Colour of deep water.
pub const WATER_DEEP: [u8; 3] = [14, 34, 78];

/// Linear blend of two sRGB colours, `t` in 0..1.
pub fn lerp(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * t).round() as u8)
}

/// The one colour of each use (empty land: the low land's), the legend's.
pub fn use_colour(kind: LandUse) -> [u8; 3] {
    match kind {
        LandUse::Empty => LAND_LOW,
        LandUse::Residential => RESIDENTIAL,
        LandUse::Commercial => COMMERCIAL,
        LandUse::Industrial => INDUSTRIAL,
        LandUse::Park => PARK,
        LandUse::Civic => CIVIC,
        LandUse::Cemetery => CEMETERY,
    }
}

/// Colour of a building of `kind` at `density`: lighter (towards white)
/// when denser; open public land (parks, cemeteries) in its one colour.
pub fn building_colour(kind: LandUse, density: u16, max_density: u16) -> [u8; 3] {
    let base = use_colour(kind);
    if kind.is_open() {
        return base;
    }
    let t = density.saturating_sub(1) as f32 / (max_density.max(2) - 1) as f32;
    lerp(base, [250, 244, 244], t * 0.9)
}

/// Colour of patch `i` seen from above, before hill shading.
pub fn patch_colour(
    grid: &PatchGrid,
    i: usize,
    relief: f32,
    water_level: f32,
    max_density: u16,
) -> [u8; 3] {
    match grid.road[i] {
        RoadClass::Tertiary => return ROAD,
        RoadClass::Primary => return PRIMARY_ROAD,
        RoadClass::None => {}
    }
    if grid.land_use[i] != LandUse::Empty {
        return building_colour(grid.land_use[i], grid.density[i], max_density);
    }
    let e = grid.elevation[i];
    if grid.water[i] {
        let depth = (water_level - e) / (0.3 * relief.max(1e-3));
        return lerp(WATER_SHALLOW, WATER_DEEP, depth);
    }
    let t = (e - water_level) / (relief - water_level).max(1e-3);
    lerp(LAND_LOW, LAND_HIGH, t)
}
