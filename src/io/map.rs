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

/// Draws the street graph over a pale map of the patches: road patches
/// grey, water blue, buildings tinted; edges as dark lines along their
/// polylines (primaries red), junctions black, dead ends red, other nodes
/// (loop anchors, class changes) orange. `scale` pixels per patch; `crop`
/// (lower corner, size, in patches) limits it to part of the map.
pub fn render_street_graph(
    grid: &PatchGrid,
    graph: &crate::sim::streets::StreetGraph,
    scale: u32,
    crop: Option<(bevy::math::IVec2, bevy::math::IVec2)>,
) -> RgbImage {
    use crate::sim::grid::RoadClass;
    use crate::sim::units::METRES_PER_PATCH;
    use bevy::math::{IVec2, Vec2};
    let scale = scale.max(1);
    let full = IVec2::new(grid.width() as i32, grid.height() as i32);
    let (lo, size) = crop.unwrap_or((IVec2::ZERO, full));
    let lo = lo.clamp(IVec2::ZERO, full - 1);
    let size = size.clamp(IVec2::ONE, full - lo);
    let (w, h) = (size.x as u32 * scale, size.y as u32 * scale);
    let mut img = RgbImage::from_pixel(w, h, Rgb([250, 250, 246]));
    for y in 0..size.y {
        for x in 0..size.x {
            let i = grid.index(lo + IVec2::new(x, y));
            let c = if grid.is_road(i) {
                [196, 196, 196]
            } else if grid.water[i] {
                [200, 222, 240]
            } else if grid.land_use[i] != LandUse::Empty {
                [238, 226, 214]
            } else {
                continue;
            };
            for sy in 0..scale {
                for sx in 0..scale {
                    img.put_pixel(x as u32 * scale + sx, y as u32 * scale + sy, Rgb(c));
                }
            }
        }
    }
    let to_px = |m: Vec2| (m / METRES_PER_PATCH - lo.as_vec2()) * scale as f32;
    let dot = |img: &mut RgbImage, c: Vec2, r: f32, colour: [u8; 3]| {
        let (x0, x1) = ((c.x - r).floor() as i32, (c.x + r).ceil() as i32);
        let (y0, y1) = ((c.y - r).floor() as i32, (c.y + r).ceil() as i32);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let inside = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - c).length() <= r;
                if inside && x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                    img.put_pixel(x as u32, y as u32, Rgb(colour));
                }
            }
        }
    };
    let line_r = (scale as f32 / 10.0).max(0.6);
    for e in graph.edges_in_order() {
        let colour = if e.class == RoadClass::Primary {
            [190, 30, 30]
        } else {
            [40, 40, 60]
        };
        for seg in e.points.windows(2) {
            let (a, b) = (to_px(seg[0]), to_px(seg[1]));
            let steps = ((b - a).length() * 2.0).ceil().max(1.0) as u32;
            for k in 0..=steps {
                dot(
                    &mut img,
                    a + (b - a) * (k as f32 / steps as f32),
                    line_r,
                    colour,
                );
            }
        }
    }
    let node_r = (scale as f32 / 3.0).max(1.5);
    for (k, node) in graph.nodes() {
        let colour = match graph.streets_at(k) {
            1 => [220, 40, 40],
            n if n >= 3 => [0, 0, 0],
            _ => [240, 150, 20],
        };
        dot(&mut img, to_px(node.position), node_r, colour);
    }
    img
}

/// Most pixels a side of an exported map may have.
pub const MAX_MAP_SIDE: u32 = 16_384;

/// Renders the map at `scale` pixels a patch (1/16 to 16; below 1 each
/// pixel averages the patches it covers, above 1 each patch fills its
/// pixels), colouring patch `i` by `colour(i)`.
pub fn render_scaled(grid: &PatchGrid, scale: f32, colour: impl Fn(usize) -> [u8; 3]) -> RgbImage {
    let (w, h) = (grid.width(), grid.height());
    let (pw, ph) = (
        ((w as f32 * scale).ceil() as u32).max(1),
        ((h as f32 * scale).ceil() as u32).max(1),
    );
    let mut img = RgbImage::new(pw, ph);
    for py in 0..ph {
        for px in 0..pw {
            let (x0, y0) = ((px as f32 / scale) as u32, (py as f32 / scale) as u32);
            let (x1, y1) = (
                (((px + 1) as f32 / scale).ceil() as u32).clamp(x0 + 1, w),
                (((py + 1) as f32 / scale).ceil() as u32).clamp(y0 + 1, h),
            );
            let (mut sum, mut n) = ([0u32; 3], 0u32);
            for y in y0.min(h - 1)..y1 {
                for x in x0.min(w - 1)..x1 {
                    let c = colour(grid.index(bevy::math::IVec2::new(x as i32, y as i32)));
                    for k in 0..3 {
                        sum[k] += c[k] as u32;
                    }
                    n += 1;
                }
            }
            let n = n.max(1);
            img.put_pixel(
                px,
                py,
                Rgb([(sum[0] / n) as u8, (sum[1] / n) as u8, (sum[2] / n) as u8]),
            );
        }
    }
    img
}
