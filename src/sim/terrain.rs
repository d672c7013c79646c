//! Terrain: elevation and water from fractal noise or a PNG heightmap.
//!
//! Runs once when a city is founded; it is the only code allowed to touch
//! every patch, because it creates them.

use bevy::math::IVec2;
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};

use crate::sim::grid::PatchGrid;
use crate::sim::level::{Edge, GeneratedTerrain, HeightmapTerrain, River, TerrainSource};

/// Terrain heights normalised to 0..1, row-major, plus what 1.0 means in metres.
pub struct Heightfield {
    /// Heights in 0..1.
    pub heights: Vec<f32>,
    /// Height below which a patch is water, in 0..1.
    pub water_level: f32,
    /// Metres per unit of height.
    pub relief: f32,
}

/// Builds the heightfield a level asks for; the error is a one-line reason.
pub fn heightfield(source: &TerrainSource, width: u32, height: u32) -> Result<Heightfield, String> {
    match source {
        TerrainSource::Generated(g) => Ok(generated(g, width, height)),
        TerrainSource::Heightmap(h) => heightmap(h, width, height),
    }
}

/// Writes elevation, water and distance-to-water into the grid.
pub fn apply(grid: &mut PatchGrid, field: &Heightfield) {
    for (i, &h) in field.heights.iter().enumerate() {
        grid.elevation[i] = h * field.relief;
        grid.water[i] = h < field.water_level;
    }
    grid.water_distance = crate::sim::grid::water_distance(grid);
}

fn generated(g: &GeneratedTerrain, width: u32, height: u32) -> Heightfield {
    let fbm = Fbm::<Perlin>::new(g.seed)
        .set_octaves(g.octaves as usize)
        .set_frequency(g.frequency);
    let side = width.max(height) as f64;
    let mut heights: Vec<f32> = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| fbm.get([x as f64 / side, y as f64 / side]) as f32)
        .collect();
    normalise(&mut heights);
    if let Some(edge) = g.coast {
        carve_coast(&mut heights, width, height, edge);
    }
    if let Some(river) = &g.river {
        carve_river(&mut heights, width, height, river, g.water_level, g.seed);
    }
    Heightfield {
        heights,
        water_level: g.water_level,
        relief: g.relief,
    }
}

/// Stretches values to span exactly 0..1 (a flat field becomes 0.5).
fn normalise(v: &mut [f32]) {
    let (lo, hi) = v
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    let span = hi - lo;
    for x in v.iter_mut() {
        *x = if span > 1e-9 { (*x - lo) / span } else { 0.5 };
    }
}

/// Sinks the land towards one edge so that a sea forms along it.
fn carve_coast(h: &mut [f32], width: u32, height: u32, edge: Edge) {
    let band = 0.4;
    for y in 0..height {
        for x in 0..width {
            let t = match edge {
                Edge::North => y as f32 / height as f32,
                Edge::South => 1.0 - y as f32 / height as f32,
                Edge::West => x as f32 / width as f32,
                Edge::East => 1.0 - x as f32 / width as f32,
            };
            let sink = ((band - t) / band).clamp(0.0, 1.0);
            let i = (y * width + x) as usize;
            h[i] = (h[i] * (1.0 - 0.9 * sink) - 0.35 * sink * sink).clamp(0.0, 1.0);
        }
    }
}

/// Carves a meandering channel below the water level across the map.
fn carve_river(h: &mut [f32], width: u32, height: u32, river: &River, water: f32, seed: u32) {
    let meander = Perlin::new(seed.wrapping_add(101));
    let (along, across) = if river.north_south {
        (height, width)
    } else {
        (width, height)
    };
    let half = river.width / 2.0;
    let bank = half + 6.0;
    let bed = (water - 0.04).max(0.0);
    let carve = |h: &mut f32, d: f32| {
        if d <= half {
            *h = h.min(bed);
        } else {
            // Banks slope smoothly from the bed up to the surrounding land.
            let s = (d - half) / (bank - half);
            let target = bed + (*h - bed) * s * s;
            *h = h.min(target.max(water + 0.01 * s));
        }
    };
    if river.diagonal {
        // From the map's lower-left corner to its upper-right one.
        let (w, hgt) = (width as f32, height as f32);
        let len = (w * w + hgt * hgt).sqrt();
        let (ux, uy) = (w / len, hgt / len);
        for y in 0..height {
            for x in 0..width {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let t = (px * ux + py * uy) / len;
                let wiggle = meander.get([t as f64 * 3.0, 0.5]) as f32;
                let off = len * 0.5 * river.meander * wiggle;
                let d = (px * uy - py * ux - off).abs();
                if d <= bank {
                    carve(&mut h[(y * width + x) as usize], d);
                }
            }
        }
        return;
    }
    for a in 0..along {
        let t = a as f64 / along as f64;
        let wiggle = meander.get([t * 3.0, 0.5]) as f32;
        let centre = across as f32 * (0.5 + river.meander * wiggle);
        for c in 0..across {
            let d = (c as f32 - centre).abs();
            if d > bank {
                continue;
            }
            let (x, y) = if river.north_south { (c, a) } else { (a, c) };
            carve(&mut h[(y * width + x) as usize], d);
        }
    }
}

fn heightmap(hm: &HeightmapTerrain, width: u32, height: u32) -> Result<Heightfield, String> {
    let image = hm.samples.as_ref().ok_or_else(|| {
        format!(
            "heightmap {} has not been read (levels with heightmaps are loaded by io::level)",
            hm.path.display()
        )
    })?;
    let (iw, ih) = (image.width, image.height);
    if iw == 0 || ih == 0 || image.pixels.len() != (iw as usize) * (ih as usize) {
        return Err(format!(
            "heightmap {}: image has no pixels",
            hm.path.display()
        ));
    }
    let sample =
        |x: u32, y: u32| image.pixels[(y.min(ih - 1) * iw + x.min(iw - 1)) as usize] as f32;
    let mut heights = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            // Bilinear resampling: patch centres mapped onto pixel space.
            let fx = ((x as f32 + 0.5) * iw as f32 / width as f32 - 0.5).max(0.0);
            let fy = ((y as f32 + 0.5) * ih as f32 / height as f32 - 0.5).max(0.0);
            let (x0, y0) = (fx.floor() as u32, fy.floor() as u32);
            let (tx, ty) = (fx.fract(), fy.fract());
            let top = sample(x0, y0) * (1.0 - tx) + sample(x0 + 1, y0) * tx;
            let bottom = sample(x0, y0 + 1) * (1.0 - tx) + sample(x0 + 1, y0 + 1) * tx;
            heights.push((top * (1.0 - ty) + bottom * ty) / 65535.0);
        }
    }
    Ok(Heightfield {
        heights,
        water_level: hm.water_level,
        relief: hm.relief,
    })
}

/// Mean elevation of the land patches within `radius` (a square window) of
/// any of `centres`, each patch counted once: the elevation term's fixed
/// reference, taken when a city is founded.
pub fn mean_land_elevation(grid: &PatchGrid, centres: &[IVec2], radius: i32) -> f32 {
    let mut seen = std::collections::HashSet::new();
    let (mut sum, mut n) = (0.0f64, 0u32);
    for &c in centres {
        for p in grid.window(c, radius) {
            let i = grid.index(p);
            if !grid.water[i] && seen.insert(i) {
                sum += grid.elevation[i] as f64;
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
}
