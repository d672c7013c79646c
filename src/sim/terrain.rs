//! Terrain: elevation and water from fractal noise or an elevation image
//! (cropped, resampled and scaled to real units), with sea, masked water
//! and filled basins.
//!
//! Runs once when a city is founded; it is the only code allowed to touch
//! every patch, because it creates them.

use bevy::math::IVec2;
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};

use crate::sim::grid::PatchGrid;
use crate::sim::grid::{MAX_GRID_SIDE, raster_neighbours};
use crate::sim::level::{
    Edge, GeneratedTerrain, HeightSamples, HeightmapTerrain, Lakes, River, Rivers, TerrainSource,
};
use crate::sim::units::METRES_PER_PATCH;

/// The terrain a level asks for, in metres, with its water.
pub struct Heightfield {
    /// Ground height of each patch, metres, row-major.
    pub elevation: Vec<f32>,
    /// Whether each patch is water.
    pub water: Vec<bool>,
    /// Water surface of each patch, metres, where lakes stand at their own
    /// heights; empty when all water is the sea.
    pub water_surface: Vec<f32>,
    /// The sea's surface, metres: land below it is sea.
    pub sea_level: f32,
    /// Metres of the terrain's height range (the elevation term's scale).
    pub relief: f32,
    /// Height the range starts from, metres (0, or the data's lowest point).
    pub datum: f32,
    /// What building it found worth saying (a water mask, lakes).
    pub notes: Vec<String>,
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
    grid.elevation.copy_from_slice(&field.elevation);
    grid.water.copy_from_slice(&field.water);
    grid.water_surface = field.water_surface.clone();
    grid.water_distance = crate::sim::grid::water_distance(grid);
}

/// Heights in 0..1 scaled by `relief`, water below `water_level` (0..1):
/// the fraction is compared before scaling, so the water line is exact.
fn scaled(heights: &[f32], water_level: f32, relief: f32) -> Heightfield {
    Heightfield {
        elevation: heights.iter().map(|h| h * relief).collect(),
        water: heights.iter().map(|&h| h < water_level).collect(),
        water_surface: Vec::new(),
        sea_level: water_level * relief,
        relief,
        datum: 0.0,
        notes: Vec::new(),
    }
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
    scaled(&heights, g.water_level, g.relief)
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

/// Ground metres per pixel of a heightmap (across, down), and where that
/// figure came from: the level's `metres_per_pixel`, its `tile`, the
/// file's own pixel scale, or one pixel a patch.
pub fn pixel_metres(hm: &HeightmapTerrain) -> ((f64, f64), &'static str) {
    if let Some(m) = hm.metres_per_pixel {
        ((m as f64, m as f64), "metres_per_pixel")
    } else if let Some(tile) = &hm.tile {
        let m = tile.metres_per_pixel();
        ((m, m), "tile")
    } else if let Some(pm) = hm.samples.as_ref().and_then(|s| s.pixel_metres) {
        (pm, "the file's pixel scale")
    } else {
        let m = METRES_PER_PATCH as f64;
        ((m, m), "one pixel a patch")
    }
}

/// The pixels of the image a heightmap uses, (x0, y0, x1, y1) with x1 and
/// y1 exclusive: its `crop`, checked against the image, or all of it.
pub fn crop_rect(hm: &HeightmapTerrain, s: &HeightSamples) -> Result<(u32, u32, u32, u32), String> {
    let Some((x0, y0, x1, y1)) = hm.crop else {
        return Ok((0, 0, s.width, s.height));
    };
    if x0 >= x1 || y0 >= y1 || x1 > s.width || y1 > s.height {
        return Err(format!(
            "terrain.crop = ({x0}, {y0}, {x1}, {y1}) is not inside the {}x{} image (expected x0 < x1 <= {}, y0 < y1 <= {})",
            s.width, s.height, s.width, s.height
        ));
    }
    Ok((x0, y0, x1, y1))
}

/// The map size a heightmap fills when its level gives none: the extent of
/// its (cropped) image in metres over the model's 10 m a patch, keeping
/// the aspect; an extent beyond the largest map is resampled down to it,
/// which the notes say.
pub fn heightmap_size(hm: &HeightmapTerrain) -> Result<((u32, u32), Vec<String>), String> {
    let s = hm.samples.as_ref().ok_or_else(|| unread(hm))?;
    let (x0, y0, x1, y1) = crop_rect(hm, s)?;
    let ((mx, my), _) = pixel_metres(hm);
    let (ex, ey) = ((x1 - x0) as f64 * mx, (y1 - y0) as f64 * my);
    let per = METRES_PER_PATCH as f64;
    let (w, h) = (ex / per, ey / per);
    let mut notes = Vec::new();
    let largest = w.max(h);
    let shrink = if largest > MAX_GRID_SIDE as f64 {
        let f = MAX_GRID_SIDE as f64 / largest;
        notes.push(format!(
            "heightmap {}: its {:.1} x {:.1} km need {:.0} x {:.0} patches, more than the largest map ({MAX_GRID_SIDE}); resampled to {} m a patch, so its slopes read {:.1} times steeper (give terrain.crop to keep 10 m a patch)",
            hm.path.display(),
            ex / 1000.0,
            ey / 1000.0,
            w,
            h,
            (per / f).round(),
            1.0 / f
        ));
        f
    } else {
        1.0
    };
    let side = |v: f64| ((v * shrink).round() as u32).clamp(8, MAX_GRID_SIDE);
    Ok(((side(w), side(h)), notes))
}

/// What a heightmap of `width` x `height` patches departs from, in words:
/// a level size that stretches the image or changes its metres a patch.
pub fn stretch_notes(hm: &HeightmapTerrain, width: u32, height: u32) -> Vec<String> {
    let Some(s) = hm.samples.as_ref() else {
        return Vec::new();
    };
    let Ok((x0, y0, x1, y1)) = crop_rect(hm, s) else {
        return Vec::new();
    };
    let ((mx, my), from) = pixel_metres(hm);
    if from == "one pixel a patch" {
        // No scale: only a change of aspect can be told.
        let aspect = (x1 - x0) as f64 / (y1 - y0) as f64 * height as f64 / width as f64;
        if (aspect - 1.0).abs() <= 0.02 {
            return Vec::new();
        }
        return vec![format!(
            "heightmap {}: its {}x{} pixels are stretched onto the level's {width}x{height} patches ({aspect:.2} times wider across than down); give terrain.metres_per_pixel and leave size out to keep its aspect",
            hm.path.display(),
            x1 - x0,
            y1 - y0,
        )];
    }
    let across = (x1 - x0) as f64 * mx / width as f64;
    let down = (y1 - y0) as f64 * my / height as f64;
    let per = METRES_PER_PATCH as f64;
    if (across / per - 1.0).abs() < 0.02 && (down / per - 1.0).abs() < 0.02 {
        return Vec::new();
    }
    vec![format!(
        "heightmap {}: the level's size {width}x{height} draws {across:.1} m of ground a patch across and {down:.1} m down (the model's patch is {per} m), so the terrain is {} and its slopes are off by those factors; leave size out to keep the image's extent",
        hm.path.display(),
        if (across / down - 1.0).abs() > 0.02 {
            "stretched"
        } else {
            "rescaled"
        },
    )]
}

fn unread(hm: &HeightmapTerrain) -> String {
    format!(
        "heightmap {} has not been read (levels with heightmaps are loaded by io::level)",
        hm.path.display()
    )
}

/// Depth of the bed below the surface of water a mask draws, metres.
pub const MASK_WATER_DEPTH: f32 = 2.0;

fn heightmap(hm: &HeightmapTerrain, width: u32, height: u32) -> Result<Heightfield, String> {
    let image = hm.samples.as_ref().ok_or_else(|| unread(hm))?;
    let (iw, ih) = (image.width, image.height);
    if iw == 0 || ih == 0 || image.values.len() != (iw as usize) * (ih as usize) {
        return Err(format!(
            "heightmap {}: image has no pixels",
            hm.path.display()
        ));
    }
    let (cx0, cy0, cx1, cy1) = crop_rect(hm, image)?;
    let (cw, ch) = (cx1 - cx0, cy1 - cy0);
    let sample = |x: u32, y: u32| image.values[(y.min(cy1 - 1) * iw + x.min(cx1 - 1)) as usize];
    // Patch centres mapped onto pixel space, within the crop.
    let pixel_x =
        |x: u32| (cx0 as f32 + ((x as f32 + 0.5) * cw as f32 / width as f32 - 0.5)).max(cx0 as f32);
    let pixel_y = |y: u32| {
        (cy0 as f32 + ((y as f32 + 0.5) * ch as f32 / height as f32 - 0.5)).max(cy0 as f32)
    };
    // Images coarser than the grid (a pixel over 1.5 patches, as real DEMs
    // are) are resampled by a cubic B-spline: smooth ground whose slopes
    // and hollows do not follow the pixel grid's facets. Others bilinearly.
    let cubic = cw as f32 * 1.5 < width as f32 || ch as f32 * 1.5 < height as f32;
    let signed = |v: u32, d: i32, lo: u32| (v as i64 + d as i64).max(lo as i64) as u32;
    let mut raw = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let (fx, fy) = (pixel_x(x), pixel_y(y));
            let (x0, y0) = (fx.floor() as u32, fy.floor() as u32);
            let (tx, ty) = (fx.fract(), fy.fract());
            if cubic {
                let (wx, wy) = (b_spline(tx), b_spline(ty));
                let mut v = 0.0;
                for (j, wyj) in wy.iter().enumerate() {
                    let sy = signed(y0, j as i32 - 1, cy0);
                    let row: f32 = wx
                        .iter()
                        .enumerate()
                        .map(|(k, wxk)| wxk * sample(signed(x0, k as i32 - 1, cx0), sy))
                        .sum();
                    v += wyj * row;
                }
                raw.push(v);
            } else {
                let top = sample(x0, y0) * (1.0 - tx) + sample(x0 + 1, y0) * tx;
                let bottom = sample(x0, y0 + 1) * (1.0 - tx) + sample(x0 + 1, y0 + 1) * tx;
                raw.push(top * (1.0 - ty) + bottom * ty);
            }
        }
    }
    let mut field = if hm.in_metres() {
        let (lo, hi) = raw
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), &e| (lo.min(e), hi.max(e)));
        let range = (hi - lo).max(1.0);
        let sea = match (hm.sea_level, hm.water_level) {
            (Some(m), _) => m,
            (None, Some(f)) => lo + f * (hi - lo),
            (None, None) => 0.0,
        };
        Heightfield {
            water: raw.iter().map(|&e| e < sea).collect(),
            elevation: raw,
            water_surface: Vec::new(),
            sea_level: sea,
            relief: range,
            datum: lo,
            notes: Vec::new(),
        }
    } else {
        let heights: Vec<f32> = raw.iter().map(|v| v / 65535.0).collect();
        scaled(
            &heights,
            hm.water_level.unwrap_or(DEFAULT_WATER_LEVEL),
            hm.relief.unwrap_or(DEFAULT_RELIEF),
        )
    };
    if let Some(mask) = &hm.mask {
        let (mw, mh) = (mask.width as f32, mask.height as f32);
        let mut surface = vec![field.sea_level; field.elevation.len()];
        let mut drawn = 0u32;
        for y in 0..height {
            for x in 0..width {
                // The mask covers the whole image: the same pixel, scaled.
                let mx = ((pixel_x(x) + 0.5) * mw / iw as f32) as u32;
                let my = ((pixel_y(y) + 0.5) * mh / ih as f32) as u32;
                let m = (my.min(mask.height - 1) * mask.width + mx.min(mask.width - 1)) as usize;
                let i = (y * width + x) as usize;
                if mask.water[m] && !field.water[i] {
                    field.water[i] = true;
                    surface[i] = field.elevation[i];
                    field.elevation[i] -= MASK_WATER_DEPTH;
                    drawn += 1;
                }
            }
        }
        field.notes.push(format!(
            "water mask: {drawn} patches of water above the sea, at the heights the elevation data gives"
        ));
        if drawn > 0 {
            field.water_surface = surface;
        }
    }
    if let Some(lakes) = &hm.lakes {
        fill_lakes(&mut field, width, height, lakes);
    }
    if let Some(rivers) = &hm.rivers {
        draw_rivers(&mut field, width, height, rivers);
    }
    Ok(field)
}

/// Weights of the uniform cubic B-spline at `t` (0..1) for the samples at
/// -1, 0, 1 and 2: they sum to one and reproduce straight slopes exactly.
fn b_spline(t: f32) -> [f32; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        (1.0 - t) * (1.0 - t) * (1.0 - t) / 6.0,
        (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t3 / 6.0,
    ]
}

/// Draws the rivers the elevation data's drainage makes: each patch drains
/// to the patch the priority flood reached it from (so water crosses flats
/// and filled basins towards their outlet), a patch whose catchment (the
/// patches draining through it, 100 m² each) reaches `min_catchment_km2` is
/// river, at its own height (its spill level), its bed `depth` below the
/// ground.
fn draw_rivers(field: &mut Heightfield, width: u32, height: u32, rivers: &Rivers) {
    let f = flood(field, width, height);
    let n = field.elevation.len();
    let mut catchment = vec![1u32; n];
    for &i in f.order.iter().rev() {
        let p = f.parent[i as usize];
        if p != u32::MAX {
            catchment[p as usize] = catchment[p as usize].saturating_add(catchment[i as usize]);
        }
    }
    let patch_m2 = (METRES_PER_PATCH * METRES_PER_PATCH) as f64;
    let threshold = (rivers.min_catchment_km2 as f64 * 1e6 / patch_m2).ceil() as u32;
    let mut surface = if field.water_surface.is_empty() {
        vec![field.sea_level; n]
    } else {
        field.water_surface.clone()
    };
    let mut drawn = 0u32;
    let largest = catchment
        .iter()
        .zip(&field.water)
        .filter(|(_, w)| !**w)
        .map(|(c, _)| *c)
        .max()
        .unwrap_or(0);
    for i in 0..n {
        if field.water[i] || catchment[i] < threshold {
            continue;
        }
        field.water[i] = true;
        surface[i] = f.level[i];
        field.elevation[i] = field.elevation[i].min(f.level[i]) - rivers.depth;
        drawn += 1;
    }
    if drawn > 0 {
        field.water_surface = surface;
    }
    field.notes.push(format!(
        "rivers: {drawn} patches drain at least {} km² (the largest catchment on land: {:.1} km²)",
        rivers.min_catchment_km2,
        largest as f64 * patch_m2 / 1e6
    ));
}

/// Default sea level of a plain image, as a fraction of its relief.
pub const DEFAULT_WATER_LEVEL: f32 = 0.3;
/// Default metres of white in a plain image.
pub const DEFAULT_RELIEF: f32 = 60.0;

/// Fills closed basins with lakes at their spill height (a priority flood
/// from the map's edge and the sea, Barnes et al. 2014): a dry patch whose
/// basin's spill height stands `min_depth` above it is lake, in connected
/// lakes of at least `min_patches`.
/// A priority flood of the terrain (Barnes et al. 2014) from the map's
/// edge and its water: each patch's spill level (the lowest height water
/// standing there would drain at), the patch it drains to, and the order
/// the flood reached them (outlets first).
struct Flood {
    level: Vec<f32>,
    parent: Vec<u32>,
    order: Vec<u32>,
}

fn flood(field: &Heightfield, width: u32, height: u32) -> Flood {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let e = &field.elevation;
    let mut level = vec![f32::NAN; n];
    let mut parent = vec![u32::MAX; n];
    let mut order = Vec::with_capacity(n);
    let mut heap = BinaryHeap::new();
    // Ordered by height then index: one order on every machine.
    let key = |v: f32| {
        let b = v.to_bits() as i32;
        (b ^ (((b >> 31) as u32) >> 1) as i32) as i64
    };
    for i in 0..n {
        let (x, y) = (i % w, i / w);
        let edge = x == 0 || y == 0 || x == w - 1 || y == h - 1;
        if edge || field.water[i] {
            // Water floods from its surface: the sea's, or a masked lake's own.
            let surface = field
                .water_surface
                .get(i)
                .copied()
                .unwrap_or(field.sea_level);
            let v = e[i].max(if field.water[i] { surface } else { e[i] });
            level[i] = v;
            heap.push(Reverse((key(v), i)));
        }
    }
    while let Some(Reverse((_, i))) = heap.pop() {
        order.push(i as u32);
        for j in raster_neighbours(i, w, h) {
            if level[j].is_nan() {
                level[j] = e[j].max(level[i]);
                parent[j] = i as u32;
                heap.push(Reverse((key(level[j]), j)));
            }
        }
    }
    Flood {
        level,
        parent,
        order,
    }
}

fn fill_lakes(field: &mut Heightfield, width: u32, height: u32, lakes: &Lakes) {
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let level = flood(field, width, height).level;
    let e = &field.elevation;
    let candidate: Vec<bool> = (0..n)
        .map(|i| !field.water[i] && level[i] - e[i] >= lakes.min_depth)
        .collect();
    let mut seen = vec![false; n];
    let mut surface = if field.water_surface.is_empty() {
        vec![field.sea_level; n]
    } else {
        field.water_surface.clone()
    };
    let (mut count, mut patches) = (0u32, 0u32);
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for start in 0..n {
        if !candidate[start] || seen[start] {
            continue;
        }
        let mut part = vec![start];
        seen[start] = true;
        let mut k = 0;
        while k < part.len() {
            let i = part[k];
            k += 1;
            for j in raster_neighbours(i, w, h) {
                if candidate[j] && !seen[j] {
                    seen[j] = true;
                    part.push(j);
                }
            }
        }
        if part.len() < lakes.min_patches as usize {
            continue;
        }
        count += 1;
        patches += part.len() as u32;
        for &i in &part {
            field.water[i] = true;
            surface[i] = level[i];
            lo = lo.min(level[i]);
            hi = hi.max(level[i]);
        }
    }
    if count > 0 {
        field.water_surface = surface;
        field.notes.push(format!(
            "lakes: {count} basins filled ({patches} patches), surfaces {lo:.1} to {hi:.1} m"
        ));
    } else {
        field
            .notes
            .push("lakes: no basin deep and large enough to fill".into());
    }
}

/// The mean elevation of the square window of half-size `r` around each
/// patch (clipped at the map's edge), metres: what a valley floor lies
/// below. Linear in the map (a summed-area table).
pub fn local_mean_elevation(grid: &PatchGrid, r: usize) -> Vec<f32> {
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    let mut sum = vec![0.0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        for x in 0..w {
            let v = grid.elevation[y * w + x] as f64;
            sum[(y + 1) * (w + 1) + x + 1] =
                v + sum[y * (w + 1) + x + 1] + sum[(y + 1) * (w + 1) + x] - sum[y * (w + 1) + x];
        }
    }
    let mut local_mean = vec![0.0; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            let s = sum[y1 * (w + 1) + x1] - sum[y0 * (w + 1) + x1] - sum[y1 * (w + 1) + x0]
                + sum[y0 * (w + 1) + x0];
            local_mean[y * w + x] = (s / ((y1 - y0) * (x1 - x0)) as f64) as f32;
        }
    }
    local_mean
}

/// Ground slope at patch `i`, percent: the central difference of the
/// elevation across its neighbours (one-sided at the map's edge).
pub fn slope_at(grid: &PatchGrid, i: usize) -> f32 {
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    let (x, y) = (i % w, i / w);
    let e = &grid.elevation;
    let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
    let (yu, yd) = (y.saturating_sub(1), (y + 1).min(h - 1));
    let run = |a: usize, b: usize| ((b - a).max(1) as f32) * METRES_PER_PATCH;
    let gx = (e[y * w + xr] - e[y * w + xl]) / run(xl, xr);
    let gy = (e[yd * w + x] - e[yu * w + x]) / run(yu, yd);
    100.0 * (gx * gx + gy * gy).sqrt()
}

/// [`slope_at`] for every patch.
pub fn slope_percent(grid: &PatchGrid) -> Vec<f32> {
    (0..grid.len()).map(|i| slope_at(grid, i)).collect()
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
