//! The top-down map image in the paper's palette: red residential, blue
//! commercial (lighter means denser), gray roads, green terrain and blue
//! water shaded by elevation.

use std::path::Path;

use image::{ImageEncoder, Rgb, RgbImage};

use crate::io::atomic::{WriteError, write_atomic};
use crate::scene::palette::patch_colour;
use crate::sim::grid::{LandUse, PatchGrid};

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
