//! Building forms, drawn on each plot's footprint by use and storeys:
//! houses with gabled or hipped roofs, terraces and apartment blocks,
//! shops, office blocks, and towers on podiums, with window bands on
//! every storey and seeded variation of colour and roof, so the same
//! building looks the same every time it is drawn. Plain vertex data,
//! like the rest of [`crate::scene`].
//!
//! Far away the view draws [`Detail::Far`]: the plain block of each
//! building (no roof, no windows), a fraction of the triangles.

use bevy::math::{IVec2, Vec3};

use crate::scene::geometry::{MeshData, building_height, corner_height, linear};
use crate::scene::palette::building_colour;
use crate::sim::grid::{LandUse, PatchGrid};

/// Gap left around each building inside its plot, in patches.
pub const PLOT_INSET: f32 = 0.12;
/// Storeys up to which a home is a detached house with a pitched roof.
pub const HOUSE_MAX_STOREYS: u16 = 2;
/// Storeys up to which commerce is a shop (a low box with a shop front).
pub const SHOP_MAX_STOREYS: u16 = 3;
/// Storeys from which a building is a tower on a podium.
pub const TOWER_MIN_STOREYS: u16 = 10;
/// Storeys of a tower's podium.
pub const PODIUM_STOREYS: u16 = 2;
/// World units a storey adds (see [`building_height`]).
const STOREY: f32 = 0.42;
/// Most bands of windows one wall carries (taller walls band every few storeys).
pub const MAX_BANDS: usize = 4;
/// World units of a storey's band of windows.
const WINDOW_BAND: f32 = 0.15;
/// World units of the ground floor's plinth below the first storey.
const PLINTH: f32 = 0.5;

/// How much of a building the view draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Detail {
    /// Its form: roofs, window bands, podium and tower.
    #[default]
    Near,
    /// Its block only, for chunks far from the camera.
    Far,
}

/// The form a building takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// A detached house: walls and a gabled or hipped roof.
    House,
    /// A terrace or apartment block (homes), an office block (commerce):
    /// a flat-roofed block with window bands.
    Block,
    /// A shop: a low flat-roofed box with a shop front.
    Shop,
    /// A tower on a podium that covers the footprint.
    Tower,
}

/// The form of a building of `kind` with `storeys` storeys.
pub fn form(kind: LandUse, storeys: u16) -> Form {
    match kind {
        _ if storeys >= TOWER_MIN_STOREYS => Form::Tower,
        LandUse::Residential if storeys <= HOUSE_MAX_STOREYS => Form::House,
        LandUse::Commercial if storeys <= SHOP_MAX_STOREYS => Form::Shop,
        _ => Form::Block,
    }
}

/// A stable hash of a building's place and use: its seed of variation.
fn seed(min: IVec2, kind: LandUse) -> u64 {
    let mut h = crate::sim::grid::Fnv64::new();
    h.write_u32(min.x as u32);
    h.write_u32(min.y as u32);
    h.write_u8(kind as u8);
    h.finish()
}

/// A number in 0..1 from bits `k` of a seed.
fn unit(seed: u64, k: u32) -> f32 {
    ((seed.rotate_right(k * 8) & 0xff) as f32) / 255.0
}

fn shade(c: [f32; 4], f: f32) -> [f32; 4] {
    [
        (c[0] * f).min(1.0),
        (c[1] * f).min(1.0),
        (c[2] * f).min(1.0),
        1.0,
    ]
}

/// Roof colours of pitched roofs: terracotta, slate, brown tile (sRGB).
const PITCHED_ROOFS: [[u8; 3]; 3] = [[156, 78, 56], [78, 84, 96], [120, 92, 70]];
/// Window glass of homes and of commerce (sRGB).
const WINDOWS: [[u8; 3]; 2] = [[58, 66, 82], [84, 112, 140]];

/// A flat roof: the use's own colour, lightened, so that the city seen
/// from above still reads by use (the overseer's map, in 3D).
fn flat_roof(base: [f32; 4], seed: u64) -> [f32; 4] {
    shade(base, 1.1 + 0.1 * unit(seed, 1))
}

/// Draws the building on plot (`min`, `size`) whose patch `i` holds its
/// use and density into `mesh`.
pub fn draw(
    mesh: &mut MeshData,
    grid: &PatchGrid,
    i: usize,
    min: IVec2,
    size: IVec2,
    max_density: u16,
    detail: Detail,
) {
    let (mut low, mut high) = (f32::MAX, f32::MIN);
    for dy in 0..=size.y {
        for dx in 0..=size.x {
            let e = corner_height(grid, min.x + dx, min.y + dy);
            low = low.min(e);
            high = high.max(e);
        }
    }
    let kind = grid.land_use[i];
    let storeys = grid.density[i];
    let base = linear(building_colour(kind, storeys, max_density));
    let lo = Vec3::new(
        min.x as f32 + PLOT_INSET,
        low - 0.1,
        min.y as f32 + PLOT_INSET,
    );
    let hi = Vec3::new(
        (min.x + size.x) as f32 - PLOT_INSET,
        high + building_height(storeys),
        (min.y + size.y) as f32 - PLOT_INSET,
    );
    let s = seed(min, kind);
    // Walls: the use's colour, toned towards plaster and concrete (the
    // map's palette is brighter than buildings are), varied per building.
    let grey = (base[0] + base[1] + base[2]) / 3.0;
    let tone = 0.25 + 0.25 * unit(s, 4);
    let toned = [0, 1, 2].map(|k| base[k] + (grey - base[k]) * tone);
    let wall = shade(
        [toned[0], toned[1], toned[2], 1.0],
        0.88 + 0.24 * unit(s, 0),
    );
    // Window bands: the glass, half seen through the wall's colour.
    let pane = linear(WINDOWS[usize::from(kind == LandUse::Commercial)]);
    let glass = [0, 1, 2].map(|k| 0.55 * pane[k] + 0.45 * wall[k] * 0.7);
    let glass = [glass[0], glass[1], glass[2], 1.0];
    if detail == Detail::Far {
        // The same walls and roof colours, so nothing changes hue as a
        // chunk switches detail; the roof reads lighter from afar.
        let roof = match form(kind, storeys) {
            Form::House => shade(
                linear(PITCHED_ROOFS[(s % 3) as usize]),
                0.9 + 0.2 * unit(s, 2),
            ),
            _ => flat_roof(base, s),
        };
        mesh.block(lo, hi, wall, roof);
        return;
    }
    let flat = flat_roof(base, s);
    // The first storey's floor: storeys stack from here.
    let floor = high + PLINTH - STOREY;
    match form(kind, storeys) {
        Form::House => {
            banded_walls(mesh, lo, hi, wall, glass, floor, storeys);
            let roof = shade(
                linear(PITCHED_ROOFS[(s % 3) as usize]),
                0.9 + 0.2 * unit(s, 2),
            );
            pitched_roof(mesh, lo, hi, roof, unit(s, 3) < 0.5);
        }
        Form::Shop => {
            // A shop front: one deep band of glass on the ground floor.
            banded_walls(mesh, lo, hi, wall, glass, floor, storeys.max(1));
            mesh.quad(top(lo, hi), Vec3::Y, flat);
        }
        Form::Block => {
            banded_walls(mesh, lo, hi, wall, glass, floor, storeys);
            mesh.quad(top(lo, hi), Vec3::Y, flat);
        }
        Form::Tower => {
            let podium_top = floor + STOREY * (PODIUM_STOREYS as f32 + 1.0);
            let podium = Vec3::new(hi.x, podium_top, hi.z);
            banded_walls(mesh, lo, podium, wall, glass, floor, PODIUM_STOREYS);
            mesh.quad(top(lo, podium), Vec3::Y, flat);
            // The tower stands back from the podium's edge.
            let inset = 0.18 * (hi.x - lo.x).min(hi.z - lo.z);
            let t_lo = Vec3::new(lo.x + inset, podium_top, lo.z + inset);
            let t_hi = Vec3::new(hi.x - inset, hi.y, hi.z - inset);
            let tower_wall = shade(wall, 1.06);
            banded_walls(mesh, t_lo, t_hi, tower_wall, glass, floor, storeys);
            mesh.quad(top(t_lo, t_hi), Vec3::Y, flat);
        }
    }
}

/// The top face of the box `lo`..`hi`.
fn top(lo: Vec3, hi: Vec3) -> [Vec3; 4] {
    [
        Vec3::new(lo.x, hi.y, lo.z),
        Vec3::new(hi.x, hi.y, lo.z),
        Vec3::new(hi.x, hi.y, hi.z),
        Vec3::new(lo.x, hi.y, hi.z),
    ]
}

/// The four walls of the box `lo`..`hi`, with a band of windows on each
/// storey from `floor` up (storey k's band from `floor + STOREY k`), cut
/// to the box: wall, glass, wall, glass, ..., wall.
fn banded_walls(
    mesh: &mut MeshData,
    lo: Vec3,
    hi: Vec3,
    wall: [f32; 4],
    glass: [f32; 4],
    floor: f32,
    storeys: u16,
) {
    // Heights where the colour changes, bottom to top (on the stack: this
    // runs for every wall of every building a chunk holds).
    let mut cuts = [0.0f32; 2 * MAX_BANDS + 2];
    let mut len = 0;
    let mut push = |v: f32| {
        cuts[len] = v;
        len += 1;
    };
    push(lo.y);
    // Tall walls band every few storeys, so no wall carries more than
    // MAX_BANDS bands (a chunk's mesh stays quick to rebuild).
    let step = (storeys as usize).div_ceil(MAX_BANDS).max(1);
    for k in (0..storeys).step_by(step) {
        let b = floor + STOREY * (k as f32 + 1.0) + 0.14;
        let t = b + WINDOW_BAND;
        if b > lo.y + 0.02 && t < hi.y - 0.02 {
            push(b);
            push(t);
        }
    }
    push(hi.y);
    for (n, pair) in cuts[..len].windows(2).enumerate() {
        let colour = if n % 2 == 1 { glass } else { wall };
        mesh.walls(lo, hi, pair[0], pair[1], colour);
    }
}

/// A pitched roof over the box `lo`..`hi`, its ridge along the longer
/// side: gabled (two slopes and two gable ends) or hipped (four slopes).
fn pitched_roof(mesh: &mut MeshData, lo: Vec3, hi: Vec3, colour: [f32; 4], hipped: bool) {
    let along_x = hi.x - lo.x >= hi.z - lo.z;
    // Work in (u along the ridge, w across it), then map back.
    let (u0, u1, w0, w1) = if along_x {
        (lo.x, hi.x, lo.z, hi.z)
    } else {
        (lo.z, hi.z, lo.x, hi.x)
    };
    let half = (w1 - w0) / 2.0;
    let rise = 0.7 * half;
    let wm = (w0 + w1) / 2.0;
    let (r0, r1) = if hipped {
        let back = half.min((u1 - u0) / 2.0 - 0.01);
        (u0 + back, u1 - back)
    } else {
        (u0, u1)
    };
    let y = hi.y;
    let p = |u: f32, w: f32, h: f32| {
        if along_x {
            Vec3::new(u, h, w)
        } else {
            Vec3::new(w, h, u)
        }
    };
    let (a, b, c, d) = (p(u0, w0, y), p(u1, w0, y), p(u1, w1, y), p(u0, w1, y));
    let (ra, rb) = (p(r0, wm, y + rise), p(r1, wm, y + rise));
    let inside = p((u0 + u1) / 2.0, wm, y + 0.01);
    // The two long slopes.
    mesh.quad_facing([a, b, rb, ra], inside, colour);
    mesh.quad_facing([c, d, ra, rb], inside, colour);
    // The ends: gables (upright) or hipped slopes.
    mesh.tri_facing([b, c, rb], inside, colour);
    mesh.tri_facing([d, a, ra], inside, colour);
}
