//! Building forms, drawn on each plot's footprint by use and storeys:
//! houses with gabled or hipped roofs, terraces and apartment blocks,
//! shops, office blocks, and towers on podiums, with window bands on
//! every storey and seeded variation of colour and roof, so the same
//! building looks the same every time it is drawn. Plain vertex data,
//! like the rest of [`crate::scene`].
//!
//! Industry stands as sheds with sawtooth or low-pitched roofs; the town
//! hall as a block with a clock tower, schools as a low building beside
//! its yard; parks and cemeteries as ground laid over the terrain, a
//! cemetery's with rows of stones.
//!
//! Far away the view draws [`Detail::Far`]: the plain block of each
//! building (no roof, no windows), a fraction of the triangles.

use bevy::math::{IVec2, Vec2, Vec3};

use crate::scene::cache::Key;
use crate::scene::geometry::{
    Look, MeshData, PLINTH, STOREY, building_height, corner_height, linear,
};
use crate::scene::palette::building_colour;
use crate::scene::streets::RoadBuffer;
use crate::sim::grid::{LandUse, PatchGrid, Plot};
use crate::sim::lot_metrics::FootprintFigures;
use crate::sim::streets::StreetGraph;

/// Setback of a building from its lot's lines, by use, in patches (homes
/// and works 2 m, commerce 0.8 m, civic buildings 1.5 m): the footprint is
/// the lot's rectangle inset by it, then clipped clear of the road buffer.
pub fn setback(kind: LandUse) -> f32 {
    match kind {
        LandUse::Commercial => 0.08,
        LandUse::Civic => 0.15,
        _ => 0.2,
    }
}
/// The model's steps of form (see [`crate::sim::lots::form_of`]).
pub use crate::sim::lots::{HOUSE_MAX_STOREYS, SHOP_MAX_STOREYS, TOWER_MIN_STOREYS};
/// Storeys of a tower's podium.
pub const PODIUM_STOREYS: u16 = 2;
/// Most bands of windows one wall carries (taller walls band every few storeys).
pub const MAX_BANDS: usize = 4;
/// World units of a storey's band of windows.
const WINDOW_BAND: f32 = 0.15;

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
    /// Works: a wide low shed with a sawtooth or low-pitched roof.
    Shed,
    /// A civic building (a school): a low block beside its yard.
    School,
    /// The town hall: a block with a clock tower.
    TownHall,
    /// Open ground (parks, cemeteries): laid over the terrain.
    Ground,
}

/// The form of a building of `kind` with `storeys` storeys (civic
/// buildings are schools; the town hall is told apart by its plot, see
/// [`draw`]).
pub fn form(kind: LandUse, storeys: u16) -> Form {
    use crate::sim::lots::{BuildingForm, form_of};
    match form_of(kind, storeys) {
        BuildingForm::House => Form::House,
        BuildingForm::Terrace | BuildingForm::Block => Form::Block,
        BuildingForm::Shop => Form::Shop,
        BuildingForm::Tower => Form::Tower,
        BuildingForm::Shed => Form::Shed,
        BuildingForm::Civic => Form::School,
        BuildingForm::Open => Form::Ground,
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
pub(crate) fn unit(seed: u64, k: u32) -> f32 {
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
/// Roofs of sheds: corrugated grey, rust-red (sRGB).
const SHED_ROOFS: [[u8; 3]; 2] = [[150, 154, 156], [140, 86, 66]];
/// A school's yard (sRGB).
const YARD: [u8; 3] = [176, 168, 150];
/// Headstones (sRGB).
const STONE: [u8; 3] = [196, 196, 188];
/// Lift of open ground over the terrain, world units.
const GROUND_LIFT: f32 = 0.05;

/// A flat roof: the use's own colour, lightened, so that the city seen
/// from above still reads by use (the overseer's map, in 3D).
fn flat_roof(base: [f32; 4], seed: u64) -> [f32; 4] {
    shade(base, 1.1 + 0.1 * unit(seed, 1))
}

/// The footprint of a `kind` building on the rectangle (`min`, `size`) of
/// its lot: the rectangle inset by the use's [`setback`], clipped clear of
/// the road buffer (see [`RoadBuffer::clip`]); `None` when too little of it
/// is left to build on.
pub fn footprint(
    kind: LandUse,
    min: IVec2,
    size: IVec2,
    buffer: &RoadBuffer,
) -> Option<(Vec2, Vec2)> {
    let inset = setback(kind);
    let lo = min.as_vec2() + Vec2::splat(inset);
    let hi = (min + size).as_vec2() - Vec2::splat(inset);
    buffer.clip(lo, hi)
}

/// The footprint of the building on `plot`: on the largest rectangle of
/// its lot ([`Plot::rect_of_building`]; lots follow the patch raster, so
/// a lot's oriented rectangle is axis-aligned), see [`footprint`].
pub fn plot_footprint(plot: &Plot, buffer: &RoadBuffer) -> Option<(Vec2, Vec2)> {
    let (min, size) = plot.rect_of_building();
    footprint(plot.land_use, min, size, buffer)
}

/// The footprint figures of every building on a lot (see
/// [`crate::sim::lot_metrics::FootprintFigures`]): each clipped against
/// the road buffer near it, as the view draws it.
pub fn footprint_figures(grid: &PatchGrid, graph: &StreetGraph) -> FootprintFigures {
    use crate::sim::units::square_metres;
    let mut out = FootprintFigures::default();
    let mut areas: [Vec<f64>; 3] = Default::default();
    let mut cover: [Vec<f64>; 3] = Default::default();
    for plot in &grid.plots {
        let Some(k) = crate::sim::lot_metrics::private_slot(plot.land_use) else {
            continue;
        };
        if plot.lot == 0 {
            continue;
        }
        out.buildings += 1;
        let lo = plot.min - IVec2::ONE;
        let hi = plot.min + plot.size + IVec2::ONE;
        let buffer = RoadBuffer::near(graph, grid, lo, hi);
        match plot_footprint(plot, &buffer) {
            Some((a, b)) => {
                let area = square_metres(((b - a).x * (b - a).y) as f64);
                areas[k].push(area);
                cover[k].push(area / square_metres(plot.area() as f64));
            }
            None => out.dropped += 1,
        }
    }
    for k in 0..3 {
        out.median_area_m2[k] = crate::sim::city_metrics::median(std::mem::take(&mut areas[k]));
        out.median_coverage[k] = crate::sim::city_metrics::median(std::mem::take(&mut cover[k]));
    }
    out
}

/// Ticks of age a step of weathering takes.
pub const WEATHER_STEP_TICKS: u32 = 2000;
/// Steps of weathering a building can reach: older buildings look no older.
pub const WEATHER_STEPS: u32 = 8;
/// How far a wall's colour moves towards grime at the last step of
/// weathering (roofs: two thirds of it).
const WEATHER_MIX: f32 = 0.22;
/// Grime: the dull, darker colour old walls tend to (linear RGB).
const GRIME: [f32; 3] = [0.16, 0.15, 0.13];

/// The step of weathering, 0 to [`WEATHER_STEPS`], of a building last
/// replaced at tick `rebuilt` when the city stands at `now`: its age in
/// whole steps of the city's clock ([`WEATHER_STEP_TICKS`]), so every
/// building's step changes at the same ticks and a view redraws them then.
pub fn weathering(rebuilt: u32, now: u32) -> u32 {
    (now / WEATHER_STEP_TICKS)
        .saturating_sub(rebuilt / WEATHER_STEP_TICKS)
        .min(WEATHER_STEPS)
}

/// `c` weathered by `step` (see [`weathering`]), `share` of the full mix.
fn weathered(c: [f32; 4], step: u32, share: f32) -> [f32; 4] {
    let t = WEATHER_MIX * share * step as f32 / WEATHER_STEPS as f32;
    [
        c[0] + (GRIME[0] - c[0]) * t,
        c[1] + (GRIME[1] - c[1]) * t,
        c[2] + (GRIME[2] - c[2]) * t,
        c[3],
    ]
}

/// The key of the building on plot (`min`, `size`) whose patch `i` holds
/// its use and density, on `footprint`, as [`draw`] draws it with `look`:
/// a hash of everything its geometry and colours depend on (see
/// [`crate::scene::cache`]; the terrain under it does not change).
pub fn key(
    grid: &PatchGrid,
    i: usize,
    min: IVec2,
    size: IVec2,
    (f_lo, f_hi): (Vec2, Vec2),
    look: Look,
) -> u64 {
    let rebuilt = grid.plot_at(i).map_or(0, |p| p.rebuilt);
    let hall =
        grid.land_use[i] == LandUse::Civic && crate::sim::land_use_metrics::is_town_hall(grid, min);
    Key::new()
        .u32(grid.land_use[i] as u32)
        .u32(grid.density[i] as u32)
        .u32(look.max_density as u32)
        .u32(look.detail as u32)
        .u32(weathering(rebuilt, look.now))
        .u32(u32::from(hall))
        .u32(min.x as u32)
        .u32(min.y as u32)
        .u32(size.x as u32)
        .u32(size.y as u32)
        .f32(f_lo.x)
        .f32(f_lo.y)
        .f32(f_hi.x)
        .f32(f_hi.y)
        .finish()
}

/// Draws the building on plot (`min`, `size`) whose patch `i` holds its
/// use and density into `mesh`, on its `footprint` (see [`footprint`]),
/// weathered by its age at `look.now`.
pub fn draw(
    mesh: &mut MeshData,
    grid: &PatchGrid,
    i: usize,
    min: IVec2,
    size: IVec2,
    (f_lo, f_hi): (Vec2, Vec2),
    look: Look,
) {
    let kind = grid.land_use[i];
    let (max_density, detail) = (look.max_density, look.detail);
    let age = weathering(grid.plot_at(i).map_or(0, |p| p.rebuilt), look.now);
    let (mut low, mut high) = (f32::MAX, f32::MIN);
    for dy in 0..=size.y {
        for dx in 0..=size.x {
            let e = corner_height(grid, min.x + dx, min.y + dy);
            low = low.min(e);
            high = high.max(e);
        }
    }
    let storeys = grid.density[i];
    let base = linear(building_colour(kind, storeys, max_density));
    let mut shape = form(kind, storeys);
    if shape == Form::School && crate::sim::land_use_metrics::is_town_hall(grid, min) {
        shape = Form::TownHall;
    }
    let lo = Vec3::new(f_lo.x, low - 0.1, f_lo.y);
    let hi = Vec3::new(f_hi.x, high + building_height(storeys), f_hi.y);
    let s = seed(min, kind);
    // Walls: the use's colour, toned towards plaster and concrete (the
    // map's palette is brighter than buildings are), varied per building.
    let grey = (base[0] + base[1] + base[2]) / 3.0;
    let tone = 0.25 + 0.25 * unit(s, 4);
    let toned = [0, 1, 2].map(|k| base[k] + (grey - base[k]) * tone);
    let wall = weathered(
        shade(
            [toned[0], toned[1], toned[2], 1.0],
            0.88 + 0.24 * unit(s, 0),
        ),
        age,
        1.0,
    );
    // Roofs weather less than walls (they are re-laid more often).
    let roofed = |c: [f32; 4]| weathered(c, age, 2.0 / 3.0);
    // Window bands: the glass, half seen through the wall's colour.
    let pane = linear(WINDOWS[usize::from(kind == LandUse::Commercial)]);
    let glass = [0, 1, 2].map(|k| 0.55 * pane[k] + 0.45 * wall[k] * 0.7);
    let glass = [glass[0], glass[1], glass[2], 1.0];
    if detail == Detail::Far {
        // The same walls and roof colours, so nothing changes hue as a
        // chunk switches detail; the roof reads lighter from afar.
        let roof = roofed(match shape {
            Form::House => shade(
                linear(PITCHED_ROOFS[(s % 3) as usize]),
                0.9 + 0.2 * unit(s, 2),
            ),
            _ => flat_roof(base, s),
        });
        mesh.block(lo, hi, wall, roof);
        return;
    }
    let flat = roofed(flat_roof(base, s));
    // The first storey's floor: storeys stack from here.
    let floor = high + PLINTH - STOREY;
    match shape {
        Form::Ground => {}
        Form::Shed => {
            banded_walls(mesh, lo, hi, wall, glass, floor, 1);
            let roof = roofed(shade(
                linear(SHED_ROOFS[(s % 2) as usize]),
                0.9 + 0.2 * unit(s, 2),
            ));
            if unit(s, 3) < 0.5 && (hi.x - lo.x).max(hi.z - lo.z) > 1.2 {
                sawtooth_roof(mesh, lo, hi, roof, glass);
            } else {
                pitched_roof_with(mesh, lo, hi, roof, false, 0.25);
            }
        }
        Form::School => {
            // The building on the longer side's first two thirds, the yard
            // on the rest.
            let along_x = hi.x - lo.x >= hi.z - lo.z;
            let (b_hi, yard_lo) = if along_x {
                let cut = lo.x + (hi.x - lo.x) * 0.62;
                (
                    Vec3::new(cut, hi.y, hi.z),
                    Vec3::new(cut + 0.08, lo.y, lo.z),
                )
            } else {
                let cut = lo.z + (hi.z - lo.z) * 0.62;
                (
                    Vec3::new(hi.x, hi.y, cut),
                    Vec3::new(lo.x, lo.y, cut + 0.08),
                )
            };
            banded_walls(mesh, lo, b_hi, wall, glass, floor, storeys);
            pitched_roof_with(
                mesh,
                lo,
                b_hi,
                roofed(shade(linear(PITCHED_ROOFS[0]), 0.95)),
                true,
                0.35,
            );
            let yard = Vec3::new(hi.x, high + 0.08, hi.z);
            mesh.quad(top(yard_lo, yard), Vec3::Y, linear(YARD));
        }
        Form::TownHall => {
            banded_walls(mesh, lo, hi, wall, glass, floor, storeys);
            mesh.quad(top(lo, hi), Vec3::Y, flat);
            // A clock tower at the middle of the front.
            let c = (lo + hi) / 2.0;
            let w = 0.22 * (hi.x - lo.x).min(hi.z - lo.z);
            let t_lo = Vec3::new(c.x - w, hi.y, lo.z + 0.05);
            let t_hi = Vec3::new(
                c.x + w,
                hi.y + 2.2 * STOREY * storeys.max(1) as f32,
                lo.z + 0.05 + 2.0 * w,
            );
            mesh.walls(t_lo, t_hi, t_lo.y, t_hi.y, shade(wall, 1.08));
            pitched_roof_with(
                mesh,
                t_lo,
                t_hi,
                roofed(shade(linear(PITCHED_ROOFS[1]), 0.9)),
                true,
                1.6,
            );
        }
        Form::House => {
            banded_walls(mesh, lo, hi, wall, glass, floor, storeys);
            let roof = roofed(shade(
                linear(PITCHED_ROOFS[(s % 3) as usize]),
                0.9 + 0.2 * unit(s, 2),
            ));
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
    pitched_roof_with(mesh, lo, hi, colour, hipped, 0.7);
}

/// [`pitched_roof`] rising `rise` times its half-width.
fn pitched_roof_with(
    mesh: &mut MeshData,
    lo: Vec3,
    hi: Vec3,
    colour: [f32; 4],
    hipped: bool,
    rise: f32,
) {
    // Work in (u along the ridge, w across it), then map back.
    let RidgeFrame {
        u0,
        u1,
        w0,
        w1,
        along_x,
    } = RidgeFrame::of(lo, hi);
    let half = (w1 - w0) / 2.0;
    let rise = rise * half;
    let wm = (w0 + w1) / 2.0;
    let (r0, r1) = if hipped {
        let back = half.min((u1 - u0) / 2.0 - 0.01);
        (u0 + back, u1 - back)
    } else {
        (u0, u1)
    };
    let y = hi.y;
    let p = |u: f32, w: f32, h: f32| RidgeFrame::point(along_x, u, w, h);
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

/// A sawtooth roof over the box `lo`..`hi`: teeth across the longer side,
/// each a slope rising to a glazed upright face (north lights).
fn sawtooth_roof(mesh: &mut MeshData, lo: Vec3, hi: Vec3, colour: [f32; 4], glass: [f32; 4]) {
    let RidgeFrame {
        u0,
        u1,
        w0,
        w1,
        along_x,
    } = RidgeFrame::of(lo, hi);
    let teeth = ((u1 - u0) / 0.7).round().clamp(2.0, 6.0) as usize;
    let step = (u1 - u0) / teeth as f32;
    let rise = 0.3;
    let y = hi.y;
    let p = |u: f32, w: f32, h: f32| RidgeFrame::point(along_x, u, w, h);
    let below = p((u0 + u1) / 2.0, (w0 + w1) / 2.0, y - 1.0);
    for k in 0..teeth {
        let (a, b) = (u0 + step * k as f32, u0 + step * (k + 1) as f32);
        // The slope, from the eaves at `a` up to the ridge at `b`.
        mesh.quad_facing(
            [
                p(a, w0, y),
                p(a, w1, y),
                p(b, w1, y + rise),
                p(b, w0, y + rise),
            ],
            below,
            colour,
        );
        // The upright glazed face at `b`, and the gable ends.
        let behind = p(b + 0.5 * step, (w0 + w1) / 2.0, y);
        mesh.quad_facing(
            [
                p(b, w0, y),
                p(b, w1, y),
                p(b, w1, y + rise),
                p(b, w0, y + rise),
            ],
            behind,
            glass,
        );
        let mid = p((a + b) / 2.0, (w0 + w1) / 2.0, y + 0.01);
        mesh.tri_facing([p(a, w0, y), p(b, w0, y), p(b, w0, y + rise)], mid, colour);
        mesh.tri_facing([p(a, w1, y), p(b, w1, y), p(b, w1, y + rise)], mid, colour);
    }
}

/// Open public land on patch `p` (a park's grass, a cemetery's lawn with
/// rows of stones): ground laid over the terrain's corners, varied per
/// patch; stones only near, and none in the road buffer.
pub fn draw_open(
    mesh: &mut MeshData,
    grid: &PatchGrid,
    p: IVec2,
    detail: Detail,
    buffer: &RoadBuffer,
) {
    let i = grid.index(p);
    let kind = grid.land_use[i];
    let s = seed(p, kind);
    let base = linear(crate::scene::palette::use_colour(kind));
    let tone = shade(base, 0.82 + 0.14 * unit(s, 0));
    let corner = |dx: i32, dy: i32| {
        Vec3::new(
            (p.x + dx) as f32,
            corner_height(grid, p.x + dx, p.y + dy) + GROUND_LIFT,
            (p.y + dy) as f32,
        )
    };
    let (a, b, c, d) = (corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1));
    let under = (a + b + c + d) / 4.0 - Vec3::Y;
    mesh.quad_facing([a, b, c, d], under, tone);
    if kind != LandUse::Cemetery || detail == Detail::Far {
        return;
    }
    // Two rows of three headstones, across the patch.
    let stone = shade(linear(STONE), 0.9 + 0.15 * unit(s, 1));
    let ground = (a.y + b.y + c.y + d.y) / 4.0;
    for row in 0..2 {
        for col in 0..3 {
            let x = p.x as f32 + 0.2 + 0.3 * col as f32;
            let z = p.y as f32 + 0.3 + 0.4 * row as f32;
            let lo = Vec3::new(x - 0.06, ground - 0.05, z - 0.02);
            let hi = Vec3::new(x + 0.06, ground + 0.14, z + 0.02);
            if !buffer.rect_clear(Vec2::new(lo.x, lo.z), Vec2::new(hi.x, hi.z), 0.0) {
                continue;
            }
            mesh.block(lo, hi, stone, stone);
        }
    }
}

/// The box `lo`..`hi` seen along its longer side, for roofs: `u` runs
/// along the ridge (x or z), `w` across it.
struct RidgeFrame {
    u0: f32,
    u1: f32,
    w0: f32,
    w1: f32,
    along_x: bool,
}

impl RidgeFrame {
    fn of(lo: Vec3, hi: Vec3) -> Self {
        let along_x = hi.x - lo.x >= hi.z - lo.z;
        let (u0, u1, w0, w1) = if along_x {
            (lo.x, hi.x, lo.z, hi.z)
        } else {
            (lo.z, hi.z, lo.x, hi.x)
        };
        Self {
            u0,
            u1,
            w0,
            w1,
            along_x,
        }
    }

    /// The point at `u` along the ridge, `w` across it and height `h`.
    fn point(along_x: bool, u: f32, w: f32, h: f32) -> Vec3 {
        if along_x {
            Vec3::new(u, h, w)
        } else {
            Vec3::new(w, h, u)
        }
    }
}
