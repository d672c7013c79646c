//! Lots: the city's land cut into parcels, each with a street frontage,
//! after the paper's third near-future goal ("plots still tend to be
//! single patches ... the addition of multiple-patched plots will make our
//! results look more convincing") and Vanegas et al. 2012, *Procedural
//! Generation of Parcels in Urban Modeling*.
//!
//! A lot is a polygon in metres whose edges follow the patch raster: the
//! set of patches whose centres it holds ([`Shape`], at most
//! [`LOT_SIDE`] patches on a side), rasterised to [`PatchGrid::lot_id`].
//! Lots are cut from the street graph's blocks, the faces its roads close:
//! on the raster the graph is built from, a block is a 4-connected region
//! of open land bounded by road patches (and water, no-build zones and the
//! lots already cut), of at most [`MAX_BLOCK_PATCHES`] patches.
//!
//! * A **block** is split by the recursive oriented-bounding-box split:
//!   while a part's area or frontage exceed the coarse limits
//!   (`SimParams::block_lot_max`), it is cut across the long side of its
//!   minimum rotated rectangle, at the middle offset by up to
//!   `lot_irregularity` of the side (a hash of the part, so the same block
//!   is always cut the same way). A cut that would leave a part without a
//!   patch 4-adjacent to a road is not made (other offsets and the other
//!   axis are tried); a piece that has no frontage at all is left uncut
//!   as backland, never a lot.
//! * On the **frontier**, where the open land is not closed by roads
//!   within [`MAX_BLOCK_PATCHES`] (along edges that close no face: the
//!   growing edge, dead-end spurs), a street-side lot of the use's
//!   frontage and depth ([`LOT_SIZES`]) is cut from the road inwards, so
//!   the frontier still grows as in the paper.
//! * When a developer chooses a lot for its use, a lot larger than the
//!   use's largest is split again with the use's limits, and one smaller
//!   than its smallest is merged with the vacant lots beside it.
//! * A road laid over a vacant lot dissolves it (only the lots a new
//!   street touches change); its land is cut again when next wanted.
//!
//! Everything here reads the grid; [`apply`] writes a plan's lots.

use bevy::math::{IVec2, Vec2};
use serde::{Deserialize, Serialize};

use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, PatchSet};

/// Longest side of a lot, in patches: a lot's patches are a bit mask of
/// its bounding box (80 m x 80 m at most).
pub const LOT_SIDE: i32 = 8;
/// The mask of a full rectangle of any size (public land may be larger
/// than [`LOT_SIDE`]).
pub const FULL: u64 = u64::MAX;
/// Largest region of open land the lot cutter treats as a closed block,
/// in patches (4 ha); beyond it the land is frontier.
pub const MAX_BLOCK_PATCHES: usize = 400;

/// Lot sizes by use, in patches of 10 m x 10 m (a model parameter table):
/// the smallest and largest area, the longest frontage (patch edges on a
/// road), and the frontage and depth of a street-side lot on the
/// frontier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LotSize {
    /// Smallest area (patches).
    pub min_area: u32,
    /// Largest area (patches).
    pub max_area: u32,
    /// Longest frontage (patch edges along roads).
    pub max_frontage: u32,
    /// Frontage of a frontier lot (patches).
    pub frontier_frontage: i32,
    /// Depth of a frontier lot (patches).
    pub frontier_depth: i32,
}

/// Lot sizes of homes, commerce and industry: homes 200 to 800 m² on a
/// frontage of up to 30 m (a frontier home 20 m x 40 m); commerce 500 to
/// 2,000 m² on up to 60 m (frontier 40 m x 40 m); industry 2,000 to
/// 4,800 m² on up to 100 m (frontier 60 m x 60 m). Chosen from a sweep of
/// twelve tables (default level, seeds 1 to 4, 6000 ticks; the README's
/// Lots has the trade-offs) as the one that kept the most of the value
/// terms' ablations beyond twice their spread (24 of 28 seed-figures).
pub const LOT_SIZES: [LotSize; 3] = [
    LotSize {
        min_area: 2,
        max_area: 8,
        max_frontage: 3,
        frontier_frontage: 2,
        frontier_depth: 4,
    },
    LotSize {
        min_area: 5,
        max_area: 20,
        max_frontage: 6,
        frontier_frontage: 4,
        frontier_depth: 4,
    },
    LotSize {
        min_area: 20,
        max_area: 48,
        max_frontage: 10,
        frontier_frontage: 6,
        frontier_depth: 6,
    },
];

/// The lot sizes of a developed use (homes' for any other).
pub fn lot_size(kind: LandUse) -> LotSize {
    match kind {
        LandUse::Commercial => LOT_SIZES[1],
        LandUse::Industrial => LOT_SIZES[2],
        _ => LOT_SIZES[0],
    }
}

/// Longest frontage (patch edges on roads) of the lots a block is first
/// cut into: 60 m.
pub const COARSE_FRONTAGE: u32 = 6;

/// The form of a building (a model parameter table the 3D view draws):
/// the steps of density at which one form gives way to the next. Raising
/// a building past a step replaces it, and its age starts again.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BuildingForm {
    /// A detached house (homes up to [`HOUSE_MAX_STOREYS`]).
    House,
    /// A terrace of homes (up to [`TERRACE_MAX_STOREYS`]).
    Terrace,
    /// An apartment block (homes), an office block (commerce).
    Block,
    /// A shop: a low box with a shop front (commerce up to
    /// [`SHOP_MAX_STOREYS`]).
    Shop,
    /// A tower on a podium (from [`TOWER_MIN_STOREYS`]).
    Tower,
    /// Works: a shed.
    Shed,
    /// A civic building (a school, the town hall).
    Civic,
    /// Open ground: parks and cemeteries.
    Open,
}

/// Storeys up to which a home is a detached house.
pub const HOUSE_MAX_STOREYS: u16 = 2;
/// Storeys up to which homes stand as a terrace.
pub const TERRACE_MAX_STOREYS: u16 = 4;
/// Storeys up to which commerce is a shop.
pub const SHOP_MAX_STOREYS: u16 = 3;
/// Storeys from which homes and commerce stand as a tower.
pub const TOWER_MIN_STOREYS: u16 = 10;

/// The form of a building of `kind` at `storeys` (its density).
pub fn form_of(kind: LandUse, storeys: u16) -> BuildingForm {
    match kind {
        LandUse::Industrial => BuildingForm::Shed,
        LandUse::Civic => BuildingForm::Civic,
        LandUse::Park | LandUse::Cemetery | LandUse::Empty => BuildingForm::Open,
        _ if storeys >= TOWER_MIN_STOREYS => BuildingForm::Tower,
        LandUse::Residential if storeys <= HOUSE_MAX_STOREYS => BuildingForm::House,
        LandUse::Residential if storeys <= TERRACE_MAX_STOREYS => BuildingForm::Terrace,
        LandUse::Commercial if storeys <= SHOP_MAX_STOREYS => BuildingForm::Shop,
        _ => BuildingForm::Block,
    }
}

/// A set of patches: a bounding box and a mask of the patches it holds
/// (bit `y * LOT_SIDE + x` of the box), or [`FULL`] for the whole box.
/// The mask is canonical: a full box is always [`FULL`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Shape {
    /// Lowest corner, patches.
    pub min: IVec2,
    /// Size of the bounding box, patches (0 x 0: no shape).
    pub size: IVec2,
    /// Patches of the box it holds.
    pub mask: u64,
}

impl Shape {
    /// The full rectangle at `min` of `size`.
    pub fn rect(min: IVec2, size: IVec2) -> Self {
        Self {
            min,
            size,
            mask: FULL,
        }
    }

    /// The shape of `patches` (any order), if they fit a box of
    /// [`LOT_SIDE`] patches a side; `None` when empty or too wide.
    pub fn from_patches(patches: &[IVec2]) -> Option<Self> {
        let first = *patches.first()?;
        let (mut lo, mut hi) = (first, first);
        for &p in patches {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let size = hi - lo + IVec2::ONE;
        if size.x > LOT_SIDE || size.y > LOT_SIDE {
            return None;
        }
        let mut mask = 0u64;
        for &p in patches {
            let r = p - lo;
            mask |= 1 << (r.y * LOT_SIDE + r.x);
        }
        let full = if size.x * size.y == 64 {
            u64::MAX
        } else {
            rect_mask(size)
        };
        Some(Self {
            min: lo,
            size,
            mask: if mask == full { FULL } else { mask },
        })
    }

    /// Whether the shape holds patch `p`.
    pub fn contains(&self, p: IVec2) -> bool {
        let r = p - self.min;
        if r.x < 0 || r.y < 0 || r.x >= self.size.x || r.y >= self.size.y {
            return false;
        }
        self.mask == FULL || self.mask & (1 << (r.y * LOT_SIDE + r.x)) != 0
    }

    /// Every patch of the shape, row by row.
    pub fn patches(&self) -> impl Iterator<Item = IVec2> + use<> {
        let shape = *self;
        (0..shape.size.y).flat_map(move |dy| {
            (0..shape.size.x)
                .map(move |dx| shape.min + IVec2::new(dx, dy))
                .filter(move |p| shape.contains(*p))
        })
    }

    /// Number of patches.
    pub fn area(&self) -> i32 {
        if self.mask == FULL {
            self.size.x * self.size.y
        } else {
            self.mask.count_ones() as i32
        }
    }

    /// Whether the shape is its whole bounding box.
    pub fn is_rect(&self) -> bool {
        self.mask == FULL
    }

    /// The largest rectangle of patches inside the shape (lowest corner
    /// and size; the first found, scanning row by row, of the largest
    /// area): the rectangle a building stands on.
    pub fn largest_rect(&self) -> (IVec2, IVec2) {
        if self.is_rect() {
            return (self.min, self.size);
        }
        let (w, h) = (self.size.x, self.size.y);
        let has = |x: i32, y: i32| self.mask & (1 << (y * LOT_SIDE + x)) != 0;
        let mut best = (0, IVec2::ZERO, IVec2::ZERO);
        for y0 in 0..h {
            for x0 in 0..w {
                if !has(x0, y0) {
                    continue;
                }
                let mut max_x = w;
                for y1 in y0..h {
                    let mut x1 = x0;
                    while x1 < max_x && has(x1, y1) {
                        x1 += 1;
                    }
                    max_x = x1;
                    if max_x == x0 {
                        break;
                    }
                    let area = (max_x - x0) * (y1 - y0 + 1);
                    if area > best.0 {
                        best = (
                            area,
                            IVec2::new(x0, y0),
                            IVec2::new(max_x - x0, y1 - y0 + 1),
                        );
                    }
                }
            }
        }
        (self.min + best.1, best.2)
    }

    /// The outline of the shape in metres: closed rings (first point not
    /// repeated) along patch edges, outer rings counter-clockwise with x
    /// east and y along the patch rows, holes clockwise.
    pub fn rings(&self, patch_m: f32) -> Vec<Vec<Vec2>> {
        outline(self, patch_m)
    }
}

/// The mask of a full box of `size` (at most [`LOT_SIDE`] a side).
pub fn rect_mask(size: IVec2) -> u64 {
    let row = (1u64 << size.x.clamp(0, LOT_SIDE)) - 1;
    (0..size.y).fold(0, |m, y| m | row << (y * LOT_SIDE))
}

/// Traces the outline of `shape` as rings of patch corners.
fn outline(shape: &Shape, patch_m: f32) -> Vec<Vec<Vec2>> {
    // Directed boundary edges, keeping the inside on the left.
    let mut edges: Vec<(IVec2, IVec2)> = Vec::new();
    for p in shape.patches() {
        let corners = [p, p + IVec2::X, p + IVec2::ONE, p + IVec2::Y];
        // Sides facing -y, +x, +y, -x.
        let outside = [-IVec2::Y, IVec2::X, IVec2::Y, -IVec2::X];
        for k in 0..4 {
            if !shape.contains(p + outside[k]) {
                edges.push((corners[k], corners[(k + 1) % 4]));
            }
        }
    }
    let mut used = vec![false; edges.len()];
    let mut rings = Vec::new();
    for start in 0..edges.len() {
        if used[start] {
            continue;
        }
        let mut ring = Vec::new();
        let mut k = start;
        loop {
            used[k] = true;
            let (a, b) = edges[k];
            ring.push(a);
            // The next edge starts where this one ends; where two do (two
            // patches touching at a corner), turn left to keep rings simple.
            let dir = b - a;
            let left = IVec2::new(-dir.y, dir.x);
            let next = (0..edges.len())
                .filter(|&j| !used[j] && edges[j].0 == b)
                .min_by_key(|&j| {
                    let d = edges[j].1 - edges[j].0;
                    if d == left {
                        0
                    } else if d == dir {
                        1
                    } else {
                        2
                    }
                });
            match next {
                Some(j) => k = j,
                None => break,
            }
        }
        // Drop the corners where the ring runs straight on.
        let n = ring.len();
        let simplified: Vec<Vec2> = (0..n)
            .filter(|&k| {
                let (a, b, c) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
                (b - a).perp_dot(c - b) != 0
            })
            .map(|k| ring[k].as_vec2() * patch_m)
            .collect();
        rings.push(simplified);
    }
    rings
}

/// Signed area of a ring (positive counter-clockwise).
pub fn ring_area(ring: &[Vec2]) -> f32 {
    let n = ring.len();
    (0..n)
        .map(|k| ring[k].perp_dot(ring[(k + 1) % n]))
        .sum::<f32>()
        / 2.0
}

/// Whether patch `i` may become part of a lot: open buildable land, no
/// road, not already in a lot.
pub fn lottable(grid: &PatchGrid, i: usize) -> bool {
    grid.lot_id[i] == 0
        && grid.land_use[i] == LandUse::Empty
        && !grid.is_road(i)
        && grid.is_buildable_land(i)
}

/// Patch edges of `patches` that face a road patch (4-adjacent).
pub fn frontage(grid: &PatchGrid, patches: impl Iterator<Item = IVec2>) -> u32 {
    patches
        .map(|p| {
            ORTHOGONAL
                .iter()
                .filter(|d| grid.is_road_at(p + **d))
                .count() as u32
        })
        .sum()
}

/// Coarse limits of a block's first split, and a use's limits.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Largest area, patches.
    pub max_area: u32,
    /// Longest frontage, patch edges.
    pub max_frontage: u32,
    /// Offset of a cut from the middle, as a fraction of the side (0 to 0.5).
    pub irregularity: f32,
}

/// A lot plan: the lots to remove and to add, and the lot built on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LotPlan {
    /// Ids of the lots it removes.
    pub remove: Vec<u32>,
    /// Shapes of the lots it adds (in this order).
    pub add: Vec<Shape>,
    /// The lot built on: an index into `add`, or `None` for an existing
    /// lot (`existing`).
    pub take: Option<usize>,
    /// The existing lot built on when `take` is `None`.
    pub existing: u32,
    /// Lowest and highest patch the plan read (inclusive).
    pub window: (IVec2, IVec2),
}

impl LotPlan {
    /// The shape of the lot built on.
    pub fn shape(&self, grid: &PatchGrid) -> Shape {
        match self.take {
            Some(k) => self.add[k],
            None => grid.lots[self.existing as usize - 1],
        }
    }
}

/// The lot a developer of `kind` would build on at `p` (open land):
/// the lot there, split or merged to the use's sizes, or one cut from the
/// block or frontier around `p`; `None` when `p` is in no lot that can be
/// cut (backland, or too little land for the use). With it, the window of
/// patches the search read (inclusive corners), plan or not.
pub fn plan_lot(
    grid: &PatchGrid,
    coarse: Limits,
    p: IVec2,
    kind: LandUse,
) -> (Option<LotPlan>, (IVec2, IVec2)) {
    let here = (p - IVec2::ONE, p + IVec2::ONE);
    let Some(i) = grid.try_index(p) else {
        return (None, here);
    };
    let size = lot_size(kind);
    let own = Limits {
        max_area: size.max_area,
        max_frontage: size.max_frontage,
        irregularity: coarse.irregularity,
    };
    let id = grid.lot_id[i];
    if id != 0 {
        if grid.plot_id[i] != 0 {
            return (None, here);
        }
        let shape = grid.lots[id as usize - 1];
        let window = (shape.min - IVec2::ONE, shape.min + shape.size);
        let mut plan = LotPlan {
            existing: id,
            window,
            ..Default::default()
        };
        let fitted = fit(grid, &mut plan, shape, Some(id), p, own, size);
        let window = plan.window;
        return (fitted.map(|()| plan), window);
    }
    if !lottable(grid, i) {
        return (None, here);
    }
    let (region, closed) = fill(grid, p, MAX_BLOCK_PATCHES);
    let (lo, hi) = bounds(&region);
    let mut plan = LotPlan {
        window: (lo - IVec2::ONE, hi + IVec2::ONE),
        ..Default::default()
    };
    let found = if closed {
        let mut parts = Vec::new();
        split(grid, region, coarse, &mut parts);
        let mut shapes: Vec<Shape> = parts
            .iter()
            .filter_map(|ps| Shape::from_patches(ps))
            .collect();
        match shapes.iter().position(|s| s.contains(p)) {
            Some(k) => {
                let mine = shapes.remove(k);
                plan.add = shapes;
                fit(grid, &mut plan, mine, None, p, own, size)
            }
            None => None,
        }
    } else {
        let (shape, (lo, hi)) = frontier_lot(grid, p, size);
        plan.window = (plan.window.0.min(lo), plan.window.1.max(hi));
        shape.map(|shape| {
            plan.add.push(shape);
            plan.take = Some(plan.add.len() - 1);
        })
    };
    let window = plan.window;
    (found.map(|()| plan), window)
}

/// Fits `shape` (the lot `id`, or a new part) to a use's sizes: splits it
/// when too large and takes the part holding `p`, merges it with vacant
/// lots beside it when too small. Adds the result to `plan`.
fn fit(
    grid: &PatchGrid,
    plan: &mut LotPlan,
    shape: Shape,
    id: Option<u32>,
    p: IVec2,
    own: Limits,
    size: LotSize,
) -> Option<()> {
    let area = shape.area() as u32;
    let front = frontage(grid, shape.patches());
    if area > own.max_area || front > own.max_frontage {
        let mut parts = Vec::new();
        split(grid, shape.patches().collect(), own, &mut parts);
        let shapes: Vec<Shape> = parts
            .iter()
            .filter_map(|ps| Shape::from_patches(ps))
            .collect();
        if shapes.len() > 1 {
            let k = shapes.iter().position(|s| s.contains(p))?;
            let mine = shapes[k];
            if (mine.area() as u32) < size.min_area {
                return None;
            }
            plan.remove.extend(id);
            let base = plan.add.len();
            plan.add.extend(shapes);
            plan.take = Some(base + k);
            return Some(());
        }
    }
    if area < size.min_area {
        let merged = merge(grid, plan, shape, size)?;
        plan.remove.extend(id);
        let (lo, hi) = (merged.min, merged.min + merged.size);
        plan.window = (plan.window.0.min(lo - IVec2::ONE), plan.window.1.max(hi));
        plan.add.push(merged);
        plan.take = Some(plan.add.len() - 1);
        return Some(());
    }
    match id {
        Some(id) => plan.existing = id,
        None => {
            plan.add.push(shape);
            plan.take = Some(plan.add.len() - 1);
        }
    }
    Some(())
}

/// Merges `shape` with the vacant lots beside it (existing ones, lowest
/// id first, then the plan's new parts) while the whole fits a lot box
/// and the use's largest area, until it reaches the use's smallest area.
/// The lots merged in are removed from the plan (or marked for removal).
fn merge(grid: &PatchGrid, plan: &mut LotPlan, shape: Shape, size: LotSize) -> Option<Shape> {
    let mut patches: Vec<IVec2> = shape.patches().collect();
    let mut read = plan.window;
    let result = merge_reading(grid, plan, &mut patches, size, &mut read);
    plan.window = read;
    result
}

fn merge_reading(
    grid: &PatchGrid,
    plan: &mut LotPlan,
    patches: &mut Vec<IVec2>,
    size: LotSize,
    read: &mut (IVec2, IVec2),
) -> Option<Shape> {
    let mut taken_ids: Vec<u32> = Vec::new();
    let mut taken_parts: Vec<usize> = Vec::new();
    loop {
        if patches.len() as u32 >= size.min_area {
            break;
        }
        let current = Shape::from_patches(patches)?;
        let mut best: Option<(u32, Option<usize>, Shape)> = None;
        let mut consider = |cand: Shape, id: u32, part: Option<usize>| {
            let mut all = patches.clone();
            all.extend(cand.patches());
            if all.len() as u32 > size.max_area {
                return;
            }
            if let Some(s) = Shape::from_patches(&all)
                && best.is_none()
            {
                best = Some((id, part, s));
            }
        };
        let mut ids: Vec<u32> = Vec::new();
        for q in current.patches() {
            for d in ORTHOGONAL {
                if let Some(j) = grid.try_index(q + d) {
                    let lot = grid.lot_id[j];
                    if lot != 0
                        && grid.plot_id[j] == 0
                        && !taken_ids.contains(&lot)
                        && !plan.remove.contains(&lot)
                        && plan.existing != lot
                    {
                        ids.push(lot);
                    }
                }
            }
        }
        ids.sort_unstable();
        ids.dedup();
        for id in ids {
            // Every lot looked at is read: the plan's window holds it.
            let cand = grid.lots[id as usize - 1];
            *read = (
                read.0.min(cand.min - IVec2::ONE),
                read.1.max(cand.min + cand.size),
            );
            consider(cand, id, None);
        }
        for (k, part) in plan.add.iter().enumerate() {
            if taken_parts.contains(&k) {
                continue;
            }
            let touches = part
                .patches()
                .any(|q| ORTHOGONAL.iter().any(|d| current.contains(q + *d)));
            if touches {
                consider(*part, 0, Some(k));
            }
        }
        let (id, part, merged) = best?;
        match part {
            Some(k) => taken_parts.push(k),
            None => taken_ids.push(id),
        }
        *patches = merged.patches().collect();
    }
    plan.remove.extend(taken_ids);
    taken_parts.sort_unstable();
    for k in taken_parts.into_iter().rev() {
        plan.add.remove(k);
    }
    Shape::from_patches(patches)
}

/// The 4-connected region of lottable patches holding `p`, up to `cap`
/// patches, in the order found; and whether it closed (was found whole)
/// within the cap.
pub fn fill(grid: &PatchGrid, p: IVec2, cap: usize) -> (Vec<IVec2>, bool) {
    FILL_MARKS.with_borrow_mut(|marks| {
        let mark = marks.next(grid.len());
        let mut region = vec![p];
        if let Some(i) = grid.try_index(p) {
            marks.stamps[i] = mark;
        }
        let mut k = 0;
        while k < region.len() {
            let q = region[k];
            k += 1;
            for d in ORTHOGONAL {
                let Some(j) = grid.try_index(q + d) else {
                    continue;
                };
                if marks.stamps[j] == mark || !lottable(grid, j) {
                    continue;
                }
                if region.len() >= cap {
                    return (region, false);
                }
                marks.stamps[j] = mark;
                region.push(q + d);
            }
        }
        (region, true)
    })
}

/// Patches a flood fill has reached, one stamp per patch of the grid: a
/// fill's mark is a stamp no earlier fill on this thread left, so nothing
/// is cleared between fills (only when the stamps wrap, every 65 535, and
/// made anew for a grid of another size). The planning threads of a tick
/// are new threads, so each makes its own on its first fill (zeroed pages,
/// touched only where it fills).
#[derive(Default)]
struct FillMarks {
    stamps: Vec<u16>,
    mark: u16,
}

impl FillMarks {
    /// A fresh mark for a fill over a grid of `len` patches.
    fn next(&mut self, len: usize) -> u16 {
        if self.stamps.len() != len {
            self.stamps = vec![0; len];
            self.mark = 0;
        }
        self.mark = self.mark.wrapping_add(1);
        if self.mark == 0 {
            self.stamps.iter_mut().for_each(|s| *s = 0);
            self.mark = 1;
        }
        self.mark
    }
}

thread_local! {
    static FILL_MARKS: std::cell::RefCell<FillMarks> = std::cell::RefCell::default();
}

/// Lowest and highest patch of a non-empty set.
fn bounds(patches: &[IVec2]) -> (IVec2, IVec2) {
    patches
        .iter()
        .fold((patches[0], patches[0]), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        })
}

/// A stable number in 0..1 from a set of patches (its lowest patch and size).
fn part_hash(patches: &[IVec2]) -> f32 {
    let lo = patches
        .iter()
        .copied()
        .min_by_key(|p| (p.y, p.x))
        .unwrap_or_default();
    let mut h = crate::sim::grid::Fnv64::new();
    h.write_u32(lo.x as u32);
    h.write_u32(lo.y as u32);
    h.write_u32(patches.len() as u32);
    (h.finish() >> 40) as f32 / (1u64 << 24) as f32
}

/// The minimum-area rectangle of the patch centres: its long axis (unit)
/// and the extents of the centres along it and across it.
fn min_rect(patches: &[IVec2]) -> (Vec2, (f32, f32), (f32, f32)) {
    let hull = convex_hull(patches);
    let mut dirs: Vec<Vec2> = vec![Vec2::X];
    for k in 0..hull.len() {
        let d = (hull[(k + 1) % hull.len()] - hull[k]).as_vec2();
        if d.length_squared() > 0.0 {
            dirs.push(d.normalize());
        }
    }
    let mut best: Option<(f32, Vec2, (f32, f32), (f32, f32))> = None;
    for u in dirs {
        let v = u.perp();
        let (mut a, mut b) = ((f32::MAX, f32::MIN), (f32::MAX, f32::MIN));
        for p in &hull {
            let c = p.as_vec2();
            let (s, t) = (c.dot(u), c.dot(v));
            a = (a.0.min(s), a.1.max(s));
            b = (b.0.min(t), b.1.max(t));
        }
        // Patches are squares: pad by a patch so a row has area.
        let area = (a.1 - a.0 + 1.0) * (b.1 - b.0 + 1.0);
        if best.is_none_or(|(ba, ..)| area < ba - 1e-4) {
            best = Some((area, u, a, b));
        }
    }
    let (_, u, a, b) = best.unwrap_or((0.0, Vec2::X, (0.0, 0.0), (0.0, 0.0)));
    if a.1 - a.0 >= b.1 - b.0 {
        (u, a, b)
    } else {
        (u.perp(), b, (-a.1, -a.0))
    }
}

/// The long and short sides (patches) of the minimum rectangle of a set
/// of patches (their centres' rectangle, padded by a patch).
pub fn min_rect_sides(patches: &[IVec2]) -> (f32, f32) {
    if patches.is_empty() {
        return (0.0, 0.0);
    }
    let (_, a, b) = min_rect(patches);
    (a.1 - a.0 + 1.0, b.1 - b.0 + 1.0)
}

/// Convex hull of patch centres (monotone chain), counter-clockwise.
fn convex_hull(patches: &[IVec2]) -> Vec<IVec2> {
    let mut pts: Vec<IVec2> = patches.to_vec();
    pts.sort_unstable_by_key(|p| (p.x, p.y));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: IVec2, a: IVec2, b: IVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<IVec2> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &IVec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The 4-connected pieces of a set of patches.
fn components(patches: &[IVec2]) -> Vec<Vec<IVec2>> {
    let set: PatchSet = patches.iter().copied().collect();
    let mut seen = PatchSet::default();
    let mut pieces = Vec::new();
    for &p in patches {
        if !seen.insert(p) {
            continue;
        }
        let mut piece = vec![p];
        let mut k = 0;
        while k < piece.len() {
            let q = piece[k];
            k += 1;
            for d in ORTHOGONAL {
                let n = q + d;
                if set.contains(&n) && seen.insert(n) {
                    piece.push(n);
                }
            }
        }
        pieces.push(piece);
    }
    pieces
}

/// Splits `patches` (4-connected) by the recursive oriented-bounding-box
/// split until every part is within `lim` and a lot box, keeping a
/// frontage on every part; parts go to `out` (pieces left with no frontage
/// are dropped: backland).
pub fn split(grid: &PatchGrid, patches: Vec<IVec2>, lim: Limits, out: &mut Vec<Vec<IVec2>>) {
    let has_front = |ps: &[IVec2]| frontage(grid, ps.iter().copied()) > 0;
    if !has_front(&patches) {
        return;
    }
    let (lo, hi) = bounds(&patches);
    let fits_box = (hi - lo).max_element() < LOT_SIDE;
    let area = patches.len() as u32;
    if patches.len() <= 1
        || (area <= lim.max_area
            && fits_box
            && frontage(grid, patches.iter().copied()) <= lim.max_frontage)
    {
        out.push(patches);
        return;
    }
    let (u, along, across) = min_rect(&patches);
    let h = part_hash(&patches) - 0.5;
    let offsets = [
        0.5 + lim.irregularity.clamp(0.0, 0.5) * h,
        0.5,
        0.35,
        0.65,
        0.25,
        0.75,
    ];
    let axes = [(u, along), (u.perp(), across)];
    let mut fallback: Option<Vec<Vec<IVec2>>> = None;
    for (axis, (a, b)) in axes {
        if b - a < 0.5 {
            continue;
        }
        for t in offsets {
            let mut c = a + t * (b - a);
            // No patch centre on the cut line.
            if patches
                .iter()
                .any(|p| (p.as_vec2().dot(axis) - c).abs() < 1e-3)
            {
                c += 0.01;
            }
            let (left, right): (Vec<IVec2>, Vec<IVec2>) =
                patches.iter().partition(|p| p.as_vec2().dot(axis) < c);
            if left.is_empty() || right.is_empty() {
                continue;
            }
            let mut pieces = components(&left);
            pieces.extend(components(&right));
            if pieces.iter().all(|ps| has_front(ps)) {
                for piece in pieces {
                    split(grid, piece, lim, out);
                }
                return;
            }
            if fallback.is_none() {
                fallback = Some(pieces);
            }
        }
    }
    if fits_box {
        // No cut keeps a frontage on both sides: the cut is not made.
        out.push(patches);
    } else if let Some(pieces) = fallback {
        // Too large for a lot: cut anyway; pieces with no frontage stay backland.
        for piece in pieces {
            split(grid, piece, lim, out);
        }
    }
}

/// A street-side lot of the use's frontier frontage and depth holding `p`:
/// from the road patch nearest `p` (4-connected steps through open land,
/// within the depth) inwards; with the window of patches it read.
fn frontier_lot(grid: &PatchGrid, p: IVec2, size: LotSize) -> (Option<Shape>, (IVec2, IVec2)) {
    let depth = size.frontier_depth;
    let mut read = (p - IVec2::ONE, p + IVec2::ONE);
    let note = |q: IVec2, read: &mut (IVec2, IVec2)| {
        *read = (read.0.min(q - IVec2::ONE), read.1.max(q + IVec2::ONE));
    };
    // Breadth-first through lottable land to the first patch beside a road.
    let mut queue = vec![(p, 0)];
    let mut seen = PatchSet::default();
    seen.insert(p);
    let mut k = 0;
    let mut front: Option<(IVec2, IVec2)> = None;
    'search: while k < queue.len() {
        let (q, d) = queue[k];
        k += 1;
        note(q, &mut read);
        for dir in ORTHOGONAL {
            if grid.is_road_at(q + dir) {
                front = Some((q, -dir));
                break 'search;
            }
        }
        if d + 1 >= depth {
            continue;
        }
        for dir in ORTHOGONAL {
            let n = q + dir;
            if !seen.contains(&n) && grid.try_index(n).is_some_and(|j| lottable(grid, j)) {
                seen.insert(n);
                queue.push((n, d + 1));
            }
        }
    }
    let Some((a, inward)) = front else {
        return (None, read);
    };
    let along = inward.perp();
    let rel = p - a;
    let (i_p, j_p) = (rel.dot(along), rel.dot(inward));
    if j_p < 0 || j_p >= depth {
        return (None, read);
    }
    let f = size.frontier_frontage;
    let i0 = i_p - (f - 1) / 2;
    let mut cand: Vec<IVec2> = Vec::new();
    for i in i0..i0 + f {
        for j in 0..depth {
            let q = a + along * i + inward * j;
            note(q, &mut read);
            if grid.try_index(q).is_some_and(|x| lottable(grid, x)) {
                cand.push(q);
            }
        }
    }
    let Some(piece) = components(&cand).into_iter().find(|ps| ps.contains(&p)) else {
        return (None, read);
    };
    if frontage(grid, piece.iter().copied()) == 0 || (piece.len() as u32) < size.min_area {
        return (None, read);
    }
    (Shape::from_patches(&piece), read)
}

/// Writes a lot plan: removes its lots, adds its new ones (lowest free
/// ids first) and returns the id of the lot built on. `note` hears every
/// patch whose lot changed.
pub fn apply(grid: &mut PatchGrid, plan: &LotPlan, mut note: impl FnMut(usize)) -> u32 {
    for &id in &plan.remove {
        for i in grid.dissolve_lot(id) {
            note(i);
        }
    }
    let mut taken = plan.existing;
    for (k, shape) in plan.add.iter().enumerate() {
        let id = grid.add_lot(*shape);
        for q in shape.patches() {
            note(grid.index(q));
        }
        if plan.take == Some(k) {
            taken = id;
        }
    }
    taken
}
