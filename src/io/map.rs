//! The top-down map image in the paper's palette: red residential, blue
//! commercial (lighter means denser), gray roads, green terrain and blue
//! water shaded by elevation.

use std::path::Path;

use image::{ImageEncoder, Rgb, RgbImage};

use crate::io::atomic::{WriteError, write_atomic};
use crate::sim::grid::{LandUse, PatchGrid, RoadClass};

/// Colour of residential buildings at the lowest density.
pub const RESIDENTIAL: [u8; 3] = [178, 34, 34];
/// Colour of commercial buildings at the lowest density.
pub const COMMERCIAL: [u8; 3] = [40, 80, 220];
/// Colour of tertiary roads.
pub const ROAD: [u8; 3] = [118, 118, 118];
/// Colour of primary roads.
pub const PRIMARY_ROAD: [u8; 3] = [70, 70, 70];
/// Colour of low land.
pub const LAND_LOW: [u8; 3] = [62, 110, 48];
/// Colour of high land.
pub const LAND_HIGH: [u8; 3] = [168, 196, 128];
/// Colour of shallow water.
pub const WATER_SHALLOW: [u8; 3] = [52, 92, 150];
/// Colour of deep water.
pub const WATER_DEEP: [u8; 3] = [14, 34, 78];

fn lerp(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * t).round() as u8)
}

/// Colour of a building of `kind` at `density`: lighter (towards white) when denser.
pub fn building_colour(kind: LandUse, density: u16, max_density: u16) -> [u8; 3] {
    let base = match kind {
        LandUse::Commercial => COMMERCIAL,
        _ => RESIDENTIAL,
    };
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

/// Renders the grid, `scale` pixels per patch, with hill shading on bare land.
pub fn render_map(
    grid: &PatchGrid,
    relief: f32,
    water_level: f32,
    max_density: u16,
    scale: u32,
) -> RgbImage {
    let scale = scale.max(1);
    let (w, h) = (grid.width(), grid.height());
    let mut img = RgbImage::new(w * scale, h * scale);
    for y in 0..h {
        for x in 0..w {
            let p = bevy::math::IVec2::new(x as i32, y as i32);
            let i = grid.index(p);
            let mut c = patch_colour(grid, i, relief, water_level, max_density);
            if grid.land_use[i] == LandUse::Empty && !grid.is_road(i) && !grid.water[i] {
                // Light from the north-west: slopes facing it are brighter.
                let up = grid.elevation[grid.index(grid.clamp(p - bevy::math::IVec2::ONE))];
                let down = grid.elevation[grid.index(grid.clamp(p + bevy::math::IVec2::ONE))];
                let shade = (1.0 + (up - down) * 10.0 / relief.max(1e-3)).clamp(0.75, 1.25);
                c = c.map(|v| (v as f32 * shade).clamp(0.0, 255.0) as u8);
            }
            for sy in 0..scale {
                for sx in 0..scale {
                    img.put_pixel(x * scale + sx, y * scale + sy, Rgb(c));
                }
            }
        }
    }
    img
}

/// Encodes an image as PNG bytes.
pub fn encode_png(img: &RgbImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .expect("encoding an in-memory RGB image as PNG cannot fail");
    bytes
}

/// Writes the map image to `path` atomically.
pub fn write_map(
    path: &Path,
    grid: &PatchGrid,
    relief: f32,
    water_level: f32,
    max_density: u16,
    scale: u32,
) -> Result<(), WriteError> {
    write_atomic(
        path,
        &encode_png(&render_map(grid, relief, water_level, max_density, scale)),
    )
}
