//! Streets in 3D, drawn from the street graph rather than the raster:
//!
//! * a **ribbon** along every edge's polyline (no staircases), as wide as
//!   its class ([`road_width_m`]: streets 8 m, primaries 16 m), a
//!   carriageway between raised pavements, primaries with a centre line,
//!   following the terrain sample by sample;
//! * a **junction surface** at every node (a disc as wide as the widest
//!   road that meets there; at a dead end it rounds the ribbon off);
//! * **bridges**: where a ribbon crosses water its deck stands
//!   [`BRIDGE_CLEARANCE`] above the water (or level with the higher bank),
//!   on ramps that climb to it at [`RAMP_GRADE`], with the deck's edge and
//!   piers [`PIER_SPACING`] apart down to the bed;
//! * the **road buffer** ([`RoadBuffer`]): half each ribbon's width about its
//!   centreline, which building footprints are clipped clear of;
//! * **trees**, placed by a hash of the patch they stand on (so a tree
//!   stays put while its land stays what it is): in parks and cemeteries,
//!   and on the verges of primaries, clear of every ribbon.
//!
//! A ribbon belongs to the chunk of its edge's first node and a junction to
//! the chunk of its node; the street graph marks every chunk a changed
//! edge touches dirty (see [`crate::sim::streets`]).

use bevy::math::{IVec2, Vec2, Vec3};

use crate::scene::buildings::unit;
use crate::scene::cache::{Key, Part, PieceKind, Sink};
use crate::scene::geometry::{Detail, Look, MeshData, corner_height, linear, world_height};
use crate::scene::palette::{BRIDGE, CENTRE_LINE, PAVEMENT, PRIMARY_ROAD, ROAD};
use crate::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid, RoadClass};
use crate::sim::primaries::BRIDGE_CLEARANCE;
use crate::sim::streets::{StreetEdge, StreetGraph, distance_to_segment};
use crate::sim::units::{METRES_PER_PATCH, road_width_m};

/// Height of the ribbon's carriageway over the terrain, world units, so it
/// never flickers into the ground.
pub const RIBBON_LIFT: f32 = 0.06;
/// Height of a pavement over the carriageway (its kerb), world units.
const KERB: f32 = 0.025;
/// Height of a junction's surface over the carriageways that meet there.
const JUNCTION_LIFT: f32 = 0.008;
/// Height of a primary's centre line over its carriageway.
const LINE_LIFT: f32 = 0.004;
/// Width of a pavement, metres: streets, primaries.
const PAVEMENT_M: [f32; 2] = [1.5, 2.5];
/// Width of a primary's centre line, metres.
const CENTRE_LINE_M: f32 = 0.3;
/// Longest piece of a ribbon between height samples, world units (patches).
const SAMPLE_STEP: f32 = 0.5;
/// Grade of a bridge's ramps (a rise of this much per unit run).
pub const RAMP_GRADE: f32 = 0.08;
/// Distance between a bridge's piers, world units.
pub const PIER_SPACING: f32 = 2.5;
/// Thickness of a bridge deck, world units.
const DECK_DEPTH: f32 = 0.09;
/// Sides of a junction's disc.
const JUNCTION_SIDES: usize = 16;
/// Patches a plot whose first patch lies on some patches may reach past
/// them (a lot's box is [`LOT_SIDE`](crate::sim::lots::LOT_SIDE) a side;
/// public plots are smaller): the road buffer a rect's buildings are
/// clipped against reaches this far.
pub const PLOT_REACH: i32 = crate::sim::lots::LOT_SIDE;
/// Gap kept between a building and the road buffer, world units.
pub const BUFFER_MARGIN: f32 = 0.03;
/// Narrowest side a clipped footprint keeps, world units; a building that
/// would be narrower is not drawn.
pub const MIN_FOOTPRINT_SIDE: f32 = 0.2;

/// The line `edge`'s ribbon is drawn along, world units
/// ([`StreetEdge::drawn`]). The road buffer and the verge trees follow the
/// same line.
pub fn centreline(edge: &StreetEdge) -> Vec<Vec2> {
    edge.drawn.iter().map(|p| *p / METRES_PER_PATCH).collect()
}

/// Half a ribbon's width, world units.
pub fn half_width(class: RoadClass) -> f32 {
    road_width_m(class == RoadClass::Primary) / METRES_PER_PATCH / 2.0
}

/// Ground height at world point (x, z): the terrain's corners, bilinear.
pub fn ground_at(grid: &PatchGrid, x: f32, z: f32) -> f32 {
    let (cx, cz) = (x.floor(), z.floor());
    let (fx, fz) = (x - cx, z - cz);
    let (cx, cz) = (cx as i32, cz as i32);
    let h00 = corner_height(grid, cx, cz);
    let h10 = corner_height(grid, cx + 1, cz);
    let h01 = corner_height(grid, cx, cz + 1);
    let h11 = corner_height(grid, cx + 1, cz + 1);
    let a = h00 + (h10 - h00) * fx;
    let b = h01 + (h11 - h01) * fx;
    a + (b - a) * fz
}

/// The ground at world point `p`, or the water's surface where it lies
/// over water (a ribbon's edge along a shore rides on it, never under it).
fn surface_at(grid: &PatchGrid, p: Vec2, sea: f32) -> f32 {
    let ground = ground_at(grid, p.x, p.y);
    match grid.try_index(IVec2::new(p.x.floor() as i32, p.y.floor() as i32)) {
        Some(i) if grid.water[i] => ground.max(world_height(grid.surface(i, sea)) + 0.005),
        _ => ground,
    }
}

/// One sample along a ribbon: where it is, which way its cross-section
/// runs (square to its segment) and its height.
#[derive(Clone, Copy, Debug)]
struct Sample {
    at: Vec2,
    across: Vec2,
    /// Distance along the ribbon, world units.
    s: f32,
    /// The ground (or, over water, the water surface), world units.
    ground: f32,
    /// The terrain under water (a pier's foot), world units.
    bed: f32,
    wet: bool,
    /// The road surface: the ground, or a bridge deck and its ramps.
    height: f32,
}

/// The samples of `edge`'s ribbon (world units), with bridge decks and
/// ramps over water.
fn samples(grid: &PatchGrid, edge: &StreetEdge, sea: f32) -> Vec<Sample> {
    let pts = centreline(edge);
    let mut out: Vec<Sample> = Vec::new();
    if pts.len() < 2 {
        return out;
    }
    let dirs: Vec<Vec2> = pts
        .windows(2)
        .map(|w| (w[1] - w[0]).normalize_or(Vec2::X))
        .collect();
    let mut s = 0.0;
    for (j, w) in pts.windows(2).enumerate() {
        let len = (w[1] - w[0]).length();
        let n = (len / SAMPLE_STEP).ceil().max(1.0) as usize;
        // Each segment is a rectangle of its own (its samples' cross-
        // sections square to it, a bend's vertex sampled for both segments),
        // and a disc fills each bend: the ribbon never leaves the road
        // buffer and never folds on the inside of a bend.
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let at = w[0].lerp(w[1], t);
            let dir = dirs[j];
            let i = grid.index(grid.clamp(IVec2::new(at.x.floor() as i32, at.y.floor() as i32)));
            let wet = grid.water[i];
            let bed = ground_at(grid, at.x, at.y);
            let ground = if wet {
                bed.max(world_height(grid.surface(i, sea)))
            } else {
                bed
            };
            out.push(Sample {
                at,
                across: Vec2::new(-dir.y, dir.x),
                s: s + len * t,
                ground,
                bed,
                wet,
                height: ground,
            });
        }
        s += len;
    }
    decks(&mut out);
    out
}

/// A point of a ribbon's profile: where it is (world units, ground plane),
/// the road surface's height there, the ground's (over water: the water's
/// surface) and whether it lies over water.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfilePoint {
    /// Where, world units on the ground plane.
    pub at: Vec2,
    /// The road surface: the ground, or a bridge deck and its ramps.
    pub height: f32,
    /// The ground, or over water the water surface, world units.
    pub ground: f32,
    /// Whether it lies over water.
    pub wet: bool,
}

/// The profile of `edge`'s ribbon at each of its samples (at most
/// half a patch apart along its polyline).
pub fn ribbon_profile(grid: &PatchGrid, edge: &StreetEdge, sea: f32) -> Vec<ProfilePoint> {
    samples(grid, edge, sea)
        .iter()
        .map(|s| ProfilePoint {
            at: s.at,
            height: s.height,
            ground: s.ground,
            wet: s.wet,
        })
        .collect()
}

/// Quads of a ribbon's surface and kerbs per piece between two samples,
/// on land: strips (three, four with a primary's centre line) and two
/// kerb faces near; one strip far.
pub fn ribbon_quads_per_piece(class: RoadClass, detail: Detail) -> usize {
    match (detail, class) {
        (Detail::Far, _) => 1,
        (Detail::Near, RoadClass::Primary) => 6,
        (Detail::Near, _) => 5,
    }
}

/// Raises the samples over water to a bridge deck (level with the higher
/// bank, at least [`BRIDGE_CLEARANCE`] over the water) and those either side
/// onto ramps at [`RAMP_GRADE`].
fn decks(samples: &mut [Sample]) {
    let mut runs: Vec<(f32, f32, f32)> = Vec::new();
    let mut k = 0;
    while k < samples.len() {
        if !samples[k].wet {
            k += 1;
            continue;
        }
        let start = k;
        while k < samples.len() && samples[k].wet {
            k += 1;
        }
        let water = samples[start..k]
            .iter()
            .map(|s| s.ground)
            .fold(f32::MIN, f32::max);
        let bank = [start.checked_sub(1), (k < samples.len()).then_some(k)]
            .into_iter()
            .flatten()
            .map(|b| samples[b].ground)
            .fold(water, f32::max);
        let deck = bank.max(water + world_height(BRIDGE_CLEARANCE));
        runs.push((samples[start].s, samples[k - 1].s, deck));
    }
    for sample in samples.iter_mut() {
        for &(from, to, deck) in &runs {
            let off = if sample.s < from {
                from - sample.s
            } else if sample.s > to {
                sample.s - to
            } else {
                0.0
            };
            let ramp = deck - off * RAMP_GRADE * VERTICAL_PER_RUN;
            sample.height = sample.height.max(ramp);
        }
    }
}

/// World height a grade of 1 rises per world unit run (heights are drawn
/// exaggerated: see [`world_height`]).
const VERTICAL_PER_RUN: f32 = crate::scene::geometry::VERTICAL_EXAGGERATION;

/// Draws `edge`'s ribbon (carriageway, pavements, centre line) into
/// `mesh`, and over water the sides of its deck and ramps and its piers
/// into `structure`; far away ([`Detail::Far`]) one strip of
/// carriageway, without pavements, kerbs or centre line.
pub fn draw_ribbon(
    mesh: &mut MeshData,
    structure: &mut MeshData,
    grid: &PatchGrid,
    edge: &StreetEdge,
    sea: f32,
    detail: Detail,
) {
    let samples = samples(grid, edge, sea);
    if samples.len() < 2 {
        return;
    }
    let primary = edge.class == RoadClass::Primary;
    let hw = half_width(edge.class);
    let pave = PAVEMENT_M[usize::from(primary)] / METRES_PER_PATCH;
    let road = linear(if primary { PRIMARY_ROAD } else { ROAD });
    let pavement = linear(PAVEMENT);
    let lift = RIBBON_LIFT;
    // Strips across the ribbon: (from, to, lift over the surface, colour).
    let near = detail == Detail::Near;
    let mut strips = if near {
        vec![
            (-hw, -hw + pave, lift + KERB, pavement),
            (-hw + pave, hw - pave, lift, road),
            (hw - pave, hw, lift + KERB, pavement),
        ]
    } else {
        vec![(-hw, hw, lift + KERB, road)]
    };
    if primary && near {
        let c = CENTRE_LINE_M / METRES_PER_PATCH / 2.0;
        strips.push((-c, c, lift + LINE_LIFT, linear(CENTRE_LINE)));
    }
    // On land every vertex follows the terrain under it (a ribbon across a
    // slope tilts with it); a deck or ramp stays level across.
    let point = |s: &Sample, off: f32, up: f32| {
        let p = s.at + s.across * off;
        let y = if s.height > s.ground + 0.02 || s.wet {
            s.height.max(surface_at(grid, p, sea))
        } else {
            surface_at(grid, p, sea)
        };
        Vec3::new(p.x, y + up, p.y)
    };
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if (b.at - a.at).length_squared() < 1e-10 {
            // A bend's vertex, sampled for both its segments.
            continue;
        }
        let below = Vec3::new(
            (a.at.x + b.at.x) / 2.0,
            a.height.min(b.height) - 1.0,
            (a.at.y + b.at.y) / 2.0,
        );
        for &(o0, o1, up, colour) in &strips {
            mesh.quad_facing(
                [
                    point(a, o0, up),
                    point(b, o0, up),
                    point(b, o1, up),
                    point(a, o1, up),
                ],
                below,
                colour,
            );
        }
        // A kerb's face where each pavement meets the carriageway, facing
        // the carriageway (the pavement is the solid behind it).
        let kerbs: &[(f32, f32)] = if near {
            &[(-hw + pave, -1.0), (hw - pave, 1.0)]
        } else {
            &[]
        };
        for &(o, out) in kerbs {
            let behind = point(a, o + out * 0.05, lift).lerp(point(b, o + out * 0.05, lift), 0.5);
            let inside = behind + Vec3::Y * (KERB / 2.0);
            mesh.quad_facing(
                [
                    point(a, o, lift),
                    point(b, o, lift),
                    point(b, o, lift + KERB),
                    point(a, o, lift + KERB),
                ],
                inside,
                pavement,
            );
        }
        // Where the surface stands clear of the ground (a deck, a ramp),
        // its sides: down to the ground, or the deck's depth over water.
        if a.height > a.ground + 0.02 || b.height > b.ground + 0.02 {
            let concrete = linear(BRIDGE);
            for side in [-hw, hw] {
                let foot = |s: &Sample| {
                    if s.wet {
                        s.height - DECK_DEPTH
                    } else {
                        s.ground.min(s.height - DECK_DEPTH)
                    }
                };
                let pa = s_point(a, side);
                let pb = s_point(b, side);
                let inside = Vec3::new(
                    (a.at.x + b.at.x) / 2.0,
                    (a.height + b.height) / 2.0 - DECK_DEPTH / 2.0,
                    (a.at.y + b.at.y) / 2.0,
                );
                structure.quad_facing(
                    [
                        Vec3::new(pa.x, foot(a), pa.y),
                        Vec3::new(pb.x, foot(b), pb.y),
                        Vec3::new(pb.x, b.height + lift + KERB, pb.y),
                        Vec3::new(pa.x, a.height + lift + KERB, pa.y),
                    ],
                    inside,
                    concrete,
                );
            }
        }
    }
    // Bends: where two segments meet, a disc of carriageway ringed by
    // pavement fills the wedge between their rectangles.
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if (b.at - a.at).length_squared() >= 1e-10 || a.across.dot(b.across) > 0.9999 {
            continue;
        }
        let raised = a.height > a.ground + 0.02 || a.wet;
        let y = |p: Vec2| {
            if raised {
                a.height.max(surface_at(grid, p, sea))
            } else {
                surface_at(grid, p, sea)
            }
        };
        if near {
            ring(mesh, a.at, hw - pave, hw, &|p| y(p) + lift + KERB, pavement);
            ring(
                mesh,
                a.at,
                0.0,
                hw - pave,
                &|p| y(p) + lift + LINE_LIFT / 2.0,
                road,
            );
        } else {
            ring(mesh, a.at, 0.0, hw, &|p| y(p) + lift + KERB, road);
        }
    }
    // Piers: on the wet stretch, every PIER_SPACING along it.
    let mut next = f32::MIN;
    for s in samples.iter().filter(|s| s.wet) {
        if s.s < next {
            continue;
        }
        next = s.s + PIER_SPACING;
        let along = Vec2::new(s.across.y, -s.across.x);
        let (t, w) = (0.08, hw * 0.55);
        let c = s.at;
        let corners = [
            c - along * t - s.across * w,
            c + along * t - s.across * w,
            c + along * t + s.across * w,
            c - along * t + s.across * w,
        ];
        pier(
            structure,
            corners,
            s.bed - 0.2,
            s.height - DECK_DEPTH,
            linear(BRIDGE),
        );
    }
}

/// A flat ring (a disc when `r0` is 0) about `c` from radius `r0` to `r1`,
/// each vertex at height `y(p)`, facing up.
fn ring(mesh: &mut MeshData, c: Vec2, r0: f32, r1: f32, y: &dyn Fn(Vec2) -> f32, colour: [f32; 4]) {
    let at = |r: f32, k: usize| {
        let a = k as f32 / JUNCTION_SIDES as f32 * std::f32::consts::TAU;
        let p = c + Vec2::new(a.cos(), a.sin()) * r;
        Vec3::new(p.x, y(p), p.y)
    };
    for k in 0..JUNCTION_SIDES {
        let (a0, a1) = (at(r1, k), at(r1, k + 1));
        let below = Vec3::new(c.x, a0.y.min(a1.y) - 1.0, c.y);
        if r0 <= 0.0 {
            mesh.tri_facing([Vec3::new(c.x, y(c), c.y), a0, a1], below, colour);
        } else {
            mesh.quad_facing([at(r0, k), a0, a1, at(r0, k + 1)], below, colour);
        }
    }
}

/// Where the side `off` of sample `s` lies on the ground plane.
fn s_point(s: &Sample, off: f32) -> Vec2 {
    s.at + s.across * off
}

/// An upright prism over the quad `corners` (ground plane) from `y0` to `y1`.
fn pier(mesh: &mut MeshData, corners: [Vec2; 4], y0: f32, y1: f32, colour: [f32; 4]) {
    if y1 <= y0 {
        return;
    }
    let mid = (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0;
    let inside = Vec3::new(mid.x, (y0 + y1) / 2.0, mid.y);
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        mesh.quad_facing(
            [
                Vec3::new(a.x, y0, a.y),
                Vec3::new(b.x, y0, b.y),
                Vec3::new(b.x, y1, b.y),
                Vec3::new(a.x, y1, a.y),
            ],
            inside,
            colour,
        );
    }
}

/// The radius of `node`'s junction surface, world units: half the widest
/// road that meets there.
fn junction_radius(graph: &StreetGraph, node: &crate::sim::streets::StreetNode) -> f32 {
    node.edges
        .iter()
        .map(|e| half_width(graph.edge(*e).class))
        .fold(half_width(node.class), f32::max)
}

/// Draws node `node`'s junction surface into `mesh`.
fn draw_junction(
    mesh: &mut MeshData,
    grid: &PatchGrid,
    graph: &StreetGraph,
    node: &crate::sim::streets::StreetNode,
    sea: f32,
) {
    let c = node.position / METRES_PER_PATCH;
    let r = junction_radius(graph, node);
    // The junction stands where its roads do: the ground, or over water
    // (a junction on a bridge) the deck.
    let i = grid.index(grid.clamp(IVec2::new(c.x.floor() as i32, c.y.floor() as i32)));
    let wet = grid.water[i];
    let mut h = ground_at(grid, c.x, c.y);
    if wet {
        h = h.max(world_height(grid.surface(i, sea) + BRIDGE_CLEARANCE));
    }
    let primary = node
        .edges
        .iter()
        .any(|e| graph.edge(*e).class == RoadClass::Primary)
        || node.class == RoadClass::Primary;
    let colour = linear(if primary { PRIMARY_ROAD } else { ROAD });
    let lift = RIBBON_LIFT + KERB + JUNCTION_LIFT;
    let y = |p: Vec2| if wet { h } else { surface_at(grid, p, sea) } + lift;
    ring(mesh, c, 0.0, r, &y, colour);
}

/// Whether a point in metres lies on the patches from `lo` to `hi`.
fn within(m: Vec2, lo: IVec2, hi: IVec2) -> bool {
    let p = m / METRES_PER_PATCH;
    p.x >= lo.x as f32 && p.y >= lo.y as f32 && p.x < hi.x as f32 && p.y < hi.y as f32
}

/// The chunks that the patches from `lo` to `hi` (exclusive) overlap.
fn chunks_over(grid: &PatchGrid, lo: IVec2, hi: IVec2) -> Vec<(u32, u32)> {
    let (cw, ch) = grid.chunk_counts();
    let side = CHUNK_SIDE as i32;
    let cx = |x: i32| (x.max(0) / side).min(cw as i32 - 1).max(0) as u32;
    let cy = |y: i32| (y.max(0) / side).min(ch as i32 - 1).max(0) as u32;
    let mut out = Vec::new();
    for y in cy(lo.y)..=cy(hi.y - 1) {
        for x in cx(lo.x)..=cx(hi.x - 1) {
            out.push((x, y));
        }
    }
    out
}

/// The ids of the edges whose ribbon touches the chunks the patches from
/// `lo` to `hi` overlap, in id order.
fn edges_near(graph: &StreetGraph, grid: &PatchGrid, lo: IVec2, hi: IVec2) -> Vec<u32> {
    let mut out: Vec<u32> = chunks_over(grid, lo, hi)
        .into_iter()
        .flat_map(|c| graph.edges_touching(c).collect::<Vec<_>>())
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The ids of the edges whose first node lies on the patches from `lo` to
/// `hi`: the ribbons those patches draw.
pub fn owned_edges(graph: &StreetGraph, grid: &PatchGrid, lo: IVec2, hi: IVec2) -> Vec<u32> {
    let mut out = edges_near(graph, grid, lo, hi);
    out.retain(|e| {
        graph
            .node(graph.edge(*e).a)
            .is_some_and(|n| within(n.position, lo, hi))
    });
    out
}

/// The ribbons (edge ids) and junctions (node keys) the patches from `lo`
/// to `hi` own, in the order they are drawn.
pub(crate) fn street_plan(
    graph: &StreetGraph,
    grid: &PatchGrid,
    lo: IVec2,
    hi: IVec2,
) -> (Vec<u32>, Vec<crate::sim::streets::VertexKey>) {
    // Junctions: the nodes on these patches (found through the edges that
    // touch their chunks).
    let mut nodes: Vec<crate::sim::streets::VertexKey> = Vec::new();
    for c in chunks_over(grid, lo, hi) {
        for e in graph.edges_touching(c) {
            let edge = graph.edge(e);
            for k in [edge.a, edge.b] {
                if graph.node(k).is_some_and(|n| within(n.position, lo, hi)) {
                    nodes.push(k);
                }
            }
        }
    }
    nodes.sort_unstable();
    nodes.dedup();
    (owned_edges(graph, grid, lo, hi), nodes)
}

/// Draws the ribbons and junctions of a [`street_plan`] into `sink`: on
/// the roads' parts by class (tertiary, primary), their bridges' sides and
/// piers as structure.
pub(crate) fn draw_streets(
    grid: &PatchGrid,
    graph: &StreetGraph,
    (edges, nodes): &(Vec<u32>, Vec<crate::sim::streets::VertexKey>),
    look: Look,
    sink: &mut impl Sink,
) {
    let (sea, detail) = (look.water_level, look.detail);
    for &e in edges {
        let edge = graph.edge(e);
        let k = usize::from(edge.class == RoadClass::Primary);
        // A ribbon is its drawn line and class (the terrain and water
        // under it do not change): named by them too, so parallel streets
        // between the same two nodes never share a name.
        let key = edge
            .drawn
            .iter()
            .fold(
                Key::new()
                    .u32(edge.class as u32)
                    .u32(detail as u32)
                    .f32(sea),
                |key, p| key.f32(p.x).f32(p.y),
            )
            .finish();
        sink.piece(
            (PieceKind::Ribbon, key),
            key,
            Part::Road(k),
            |mesh, structure| draw_ribbon(mesh, structure, grid, edge, sea, detail),
        );
    }
    for &k in nodes {
        let node = graph.node(k).expect("a live node");
        let primary = node
            .edges
            .iter()
            .any(|e| graph.edge(*e).class == RoadClass::Primary);
        // A junction is its place, its radius and its colour.
        let key = Key::new()
            .f32(node.position.x)
            .f32(node.position.y)
            .f32(junction_radius(graph, node))
            .u32(u32::from(primary || node.class == RoadClass::Primary))
            .f32(sea)
            .finish();
        sink.piece(
            (PieceKind::Junction, k),
            key,
            Part::Road(usize::from(primary)),
            |mesh, _| draw_junction(mesh, grid, graph, node, sea),
        );
    }
}

/// The road buffer near some patches: each ribbon's centreline pieces and
/// each junction's centre, with half their road's width (world units).
/// Building footprints are clipped clear of it.
#[derive(Clone, Debug, Default)]
pub struct RoadBuffer {
    /// (start, end, radius) of every piece, world units on the ground plane.
    pub capsules: Vec<(Vec2, Vec2, f32)>,
}

impl RoadBuffer {
    /// The buffer of every ribbon and junction that reaches the patches
    /// from `lo` to `hi` (found through the chunks they overlap).
    pub fn near(graph: &StreetGraph, grid: &PatchGrid, lo: IVec2, hi: IVec2) -> Self {
        let edges = edges_near(graph, grid, lo, hi);
        // Only the pieces that reach the patches themselves (a long edge
        // touching a chunk has most of its pieces elsewhere).
        let (l, h) = (lo.as_vec2(), hi.as_vec2());
        Self::of_edges(graph, edges, |(a, b, r)| {
            near_rect(*a, *b, r + BUFFER_MARGIN + TREE_CLEARANCE, l, h)
        })
    }

    /// The buffer of every ribbon and junction of the city.
    pub fn whole(graph: &StreetGraph) -> Self {
        Self::of_edges(graph, graph.edges().map(|(e, _)| e).collect(), |_| true)
    }

    /// The pieces of `edges` that `keep` keeps (a test that keeps a piece
    /// whenever it keeps it narrower).
    fn of_edges(
        graph: &StreetGraph,
        edges: Vec<u32>,
        keep: impl Fn(&(Vec2, Vec2, f32)) -> bool,
    ) -> Self {
        let widest = half_width(RoadClass::Primary);
        let mut capsules = Vec::new();
        let mut push = |c: (Vec2, Vec2, f32)| {
            if keep(&c) {
                capsules.push(c);
            }
        };
        for e in edges {
            let edge = graph.edge(e);
            let r = half_width(edge.class);
            for w in edge.drawn.windows(2) {
                push((w[0] / METRES_PER_PATCH, w[1] / METRES_PER_PATCH, r));
            }
            for k in [edge.a, edge.b] {
                if let Some(node) = graph.node(k) {
                    let c = node.position / METRES_PER_PATCH;
                    // A junction is no wider than the widest road: one out of
                    // reach at that width needs no radius.
                    if keep(&(c, c, widest)) {
                        push((c, c, junction_radius(graph, node)));
                    }
                }
            }
        }
        // A canonical order: the clip a footprint gets never depends on how
        // the graph numbered its edges (grown or rebuilt from a file).
        let key = |c: &(Vec2, Vec2, f32)| [c.0.x, c.0.y, c.1.x, c.1.y, c.2].map(f32::to_bits);
        capsules.sort_unstable_by_key(key);
        capsules.dedup_by_key(|c| key(c));
        Self { capsules }
    }

    /// The pieces of the buffer that come within `margin` of the rectangle
    /// `lo`..`hi`: the same answers as the whole buffer to every question
    /// about points and rectangles inside it, from a much shorter list.
    pub fn around(&self, lo: Vec2, hi: Vec2, margin: f32) -> Self {
        Self {
            capsules: self
                .capsules
                .iter()
                .filter(|(a, b, r)| near_rect(*a, *b, r + margin, lo, hi))
                .copied()
                .collect(),
        }
    }

    /// The buffer's pieces bucketed by cells of the ground, for many
    /// [`RoadBuffer::around`] questions about small rectangles.
    pub(crate) fn index(&self) -> BufferIndex<'_> {
        BufferIndex::new(self)
    }

    /// Distance from world point `p` (ground plane) to the buffer's edge:
    /// below 0 inside it.
    pub fn clearance(&self, p: Vec2) -> f32 {
        self.capsules
            .iter()
            .map(|(a, b, r)| distance_to_segment(p, *a, *b) - r)
            .fold(f32::MAX, f32::min)
    }

    /// Whether the rectangle `lo`..`hi` (ground plane) keeps `margin` clear
    /// of the buffer.
    pub fn rect_clear(&self, lo: Vec2, hi: Vec2, margin: f32) -> bool {
        self.capsules.iter().all(|(a, b, r)| {
            !near_rect(*a, *b, r + margin, lo, hi)
                || segment_rect_distance(*a, *b, lo, hi) >= r + margin
        })
    }

    /// The rectangle `lo`..`hi` (ground plane) shrunk, side by side, until
    /// it keeps [`BUFFER_MARGIN`] clear of the buffer, each time along the
    /// side that keeps the most area; `None` when a side would fall under
    /// [`MIN_FOOTPRINT_SIDE`].
    pub fn clip(&self, lo: Vec2, hi: Vec2) -> Option<(Vec2, Vec2)> {
        // The rectangle only shrinks, so only the pieces that reach it as
        // it is can touch it (kept in their order: the same clip, from a
        // list of a few).
        self.around(lo, hi, BUFFER_MARGIN).clip_among(lo, hi)
    }

    /// [`RoadBuffer::clip`] against every piece of the buffer.
    fn clip_among(&self, mut lo: Vec2, mut hi: Vec2) -> Option<(Vec2, Vec2)> {
        for _ in 0..=self.capsules.len() {
            let hit = self.capsules.iter().find(|(a, b, r)| {
                near_rect(*a, *b, r + BUFFER_MARGIN, lo, hi)
                    && segment_rect_distance(*a, *b, lo, hi) < r + BUFFER_MARGIN
            });
            let Some(&(a, b, r)) = hit else {
                return Some((lo, hi));
            };
            let need = r + BUFFER_MARGIN;
            let clear = |l: Vec2, h: Vec2| segment_rect_distance(a, b, l, h) >= need;
            let mut best: Option<(f32, Vec2, Vec2)> = None;
            for side in 0..4 {
                // The rectangle with this side moved to `t` (0: where it
                // is, 1: as far in as the narrowest side allows).
                let moved = |t: f32| {
                    let (mut l, mut h) = (lo, hi);
                    match side {
                        0 => l.x = lo.x + t * (hi.x - lo.x - MIN_FOOTPRINT_SIDE),
                        1 => h.x = hi.x - t * (hi.x - lo.x - MIN_FOOTPRINT_SIDE),
                        2 => l.y = lo.y + t * (hi.y - lo.y - MIN_FOOTPRINT_SIDE),
                        _ => h.y = hi.y - t * (hi.y - lo.y - MIN_FOOTPRINT_SIDE),
                    }
                    (l, h)
                };
                let span = if side < 2 { hi.x - lo.x } else { hi.y - lo.y };
                if span <= MIN_FOOTPRINT_SIDE {
                    continue;
                }
                let (l, h) = moved(1.0);
                if !clear(l, h) {
                    continue;
                }
                let (mut ok, mut bad) = (1.0f32, 0.0f32);
                for _ in 0..14 {
                    let mid = (ok + bad) / 2.0;
                    let (l, h) = moved(mid);
                    if clear(l, h) {
                        ok = mid;
                    } else {
                        bad = mid;
                    }
                }
                let (l, h) = moved(ok);
                let area = (h.x - l.x) * (h.y - l.y);
                if best.is_none_or(|(b, _, _)| area > b) {
                    best = Some((area, l, h));
                }
            }
            let (_, l, h) = best?;
            lo = l;
            hi = h;
        }
        self.rect_clear(lo, hi, BUFFER_MARGIN - 1e-4)
            .then_some((lo, hi))
    }
}

/// A [`RoadBuffer`]'s pieces bucketed by square cells of
/// [`INDEX_CELL`] world units: the pieces near a small rectangle are found
/// among those of the cells it overlaps, not the whole buffer.
pub(crate) struct BufferIndex<'b> {
    buffer: &'b RoadBuffer,
    /// The lowest corner of the first cell.
    origin: Vec2,
    /// Cells along x and along y.
    cols: i32,
    rows: i32,
    /// Where each cell's pieces start in `pieces` (one more at the end).
    starts: Vec<u32>,
    /// The pieces (their places in the buffer) of each cell, in order.
    pieces: Vec<u32>,
}

/// Side of a [`BufferIndex`] cell, world units.
const INDEX_CELL: f32 = 4.0;

impl<'b> BufferIndex<'b> {
    fn new(buffer: &'b RoadBuffer) -> Self {
        // A piece whose box is not finite (never drawn: no ribbon has such
        // a point) is left out, as the exact test leaves out a NaN.
        let boxes: Vec<Option<(Vec2, Vec2)>> = buffer
            .capsules
            .iter()
            .map(|(a, b, r)| (a.min(*b) - Vec2::splat(*r), a.max(*b) + Vec2::splat(*r)))
            .map(|(l, h)| (l.is_finite() && h.is_finite()).then_some((l, h)))
            .collect();
        let (lo, hi) = boxes.iter().flatten().fold(
            (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
            |(lo, hi), (l, h)| (lo.min(*l), hi.max(*h)),
        );
        let mut index = Self {
            buffer,
            origin: lo,
            cols: 0,
            rows: 0,
            starts: vec![0],
            pieces: Vec::new(),
        };
        if lo.x > hi.x {
            // No piece.
            return index;
        }
        index.cols = ((hi.x - lo.x) / INDEX_CELL).floor() as i32 + 1;
        index.rows = ((hi.y - lo.y) / INDEX_CELL).floor() as i32 + 1;
        let cells = (index.cols * index.rows) as usize;
        let mut counts = vec![0u32; cells + 1];
        for (l, h) in boxes.iter().flatten() {
            index.for_cells(*l, *h, |c| counts[c + 1] += 1);
        }
        for c in 0..cells {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        index.pieces = vec![0; counts[cells] as usize];
        for (k, (l, h)) in boxes
            .iter()
            .enumerate()
            .filter_map(|(k, b)| b.map(|b| (k, b)))
        {
            let (pieces, fill) = (&mut index.pieces, &mut fill);
            let (origin, cols, rows) = (index.origin, index.cols, index.rows);
            cells_over(origin, cols, rows, l, h, |c| {
                pieces[fill[c] as usize] = k as u32;
                fill[c] += 1;
            });
        }
        index.starts = counts;
        index
    }

    /// Calls `f` with each cell the box `lo`..`hi` overlaps.
    fn for_cells(&self, lo: Vec2, hi: Vec2, f: impl FnMut(usize)) {
        cells_over(self.origin, self.cols, self.rows, lo, hi, f);
    }

    /// [`RoadBuffer::around`]: the same pieces, in the same order.
    pub(crate) fn around(&self, lo: Vec2, hi: Vec2, margin: f32) -> RoadBuffer {
        // A little wider than asked (by far more than the rounding of
        // coordinates this large), so rounding never leaves out a piece the
        // exact test below keeps.
        let slack = 1e-3f32.max(lo.abs().max(hi.abs()).max_element() * 1e-5);
        let m = Vec2::splat(margin + slack);
        let mut found: Vec<u32> = Vec::new();
        self.for_cells(lo - m, hi + m, |c| {
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            found.extend_from_slice(&self.pieces[a..b]);
        });
        found.sort_unstable();
        found.dedup();
        RoadBuffer {
            capsules: found
                .into_iter()
                .map(|k| self.buffer.capsules[k as usize])
                .filter(|(a, b, r)| near_rect(*a, *b, r + margin, lo, hi))
                .collect(),
        }
    }
}

/// Calls `f` with each cell of a [`BufferIndex`] grid (at `origin`, `cols`
/// by `rows`) that the box `lo`..`hi` overlaps, its edges included.
fn cells_over(origin: Vec2, cols: i32, rows: i32, lo: Vec2, hi: Vec2, mut f: impl FnMut(usize)) {
    let cell = |v: f32| (v / INDEX_CELL).floor() as i32;
    let (x0, y0) = (cell(lo.x - origin.x).max(0), cell(lo.y - origin.y).max(0));
    let (x1, y1) = (
        cell(hi.x - origin.x).min(cols - 1),
        cell(hi.y - origin.y).min(rows - 1),
    );
    for y in y0..=y1 {
        for x in x0..=x1 {
            f((y * cols + x) as usize);
        }
    }
}

/// Whether the capsule `a`-`b` of radius `r` can come near the rectangle
/// at all (a quick test of bounding boxes).
fn near_rect(a: Vec2, b: Vec2, r: f32, lo: Vec2, hi: Vec2) -> bool {
    a.x.min(b.x) - r < hi.x
        && a.x.max(b.x) + r > lo.x
        && a.y.min(b.y) - r < hi.y
        && a.y.max(b.y) + r > lo.y
}

/// Distance from point `p` to the rectangle `lo`..`hi` (0 inside).
fn point_rect_distance(p: Vec2, lo: Vec2, hi: Vec2) -> f32 {
    let d = (lo - p).max(p - hi).max(Vec2::ZERO);
    d.length()
}

/// Whether segment `a`-`b` meets the rectangle `lo`..`hi` (Liang-Barsky).
fn segment_meets_rect(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Distance between segment `a`-`b` and the rectangle `lo`..`hi` (0 where
/// they meet): two convex shapes apart are nearest at a corner of one.
pub fn segment_rect_distance(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> f32 {
    if segment_meets_rect(a, b, lo, hi) {
        return 0.0;
    }
    let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    corners
        .iter()
        .map(|c| distance_to_segment(*c, a, b))
        .chain([
            point_rect_distance(a, lo, hi),
            point_rect_distance(b, lo, hi),
        ])
        .fold(f32::MAX, f32::min)
}

/// A tree: where its trunk stands (world units), how tall it is and how
/// wide its crown, and whether it is a conifer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tree {
    /// The foot of its trunk, world units.
    pub position: Vec3,
    /// Height, world units.
    pub height: f32,
    /// Radius of its crown, world units.
    pub crown: f32,
    /// A conifer (a cone) or a broadleaf (a rounded crown).
    pub conifer: bool,
}

/// Spots a park patch offers trees.
const PARK_TREES: u32 = 2;
/// Chance that a park's candidate spot holds a tree.
const PARK_TREE_CHANCE: f32 = 0.55;
/// Chance that a cemetery patch holds a tree.
const CEMETERY_TREE_CHANCE: f32 = 0.3;
/// How far beyond a primary's ribbon its verge trees stand, world units.
const VERGE_OFFSET: f32 = 0.1;
/// Least clearance of a tree's trunk from every ribbon, world units.
pub const TREE_CLEARANCE: f32 = 0.05;

/// A hash of a patch and a salt: a tree's seed.
fn tree_seed(p: IVec2, salt: u32) -> u64 {
    let mut h = crate::sim::grid::Fnv64::new();
    h.write_u32(p.x as u32);
    h.write_u32(p.y as u32);
    h.write_u32(0x7ee5_0000 | salt);
    h.finish()
}

/// The trees of the patches from `lo` to `hi`: in their parks and
/// cemeteries, and beside their primary band patches on the verge (which
/// may lie just past `hi`), each clear of every ribbon by
/// [`TREE_CLEARANCE`]. Placement is a hash of each patch, so the same
/// land holds the same trees whenever it is drawn, whatever the rect.
pub fn trees(grid: &PatchGrid, graph: &StreetGraph, lo: IVec2, hi: IVec2) -> Vec<Tree> {
    // Verge trees may stand just past the rect.
    let reach = IVec2::splat(TREE_REACH);
    let buffer = RoadBuffer::near(graph, grid, lo - reach, hi + reach);
    trees_clear_of(grid, graph, lo, hi, &buffer)
}

/// How far past its rect a tree may stand or look (patches): the rect's
/// trees depend on the land and the road buffer this far out.
const TREE_REACH: i32 = 2;
// A chunk's plan finds the road buffer PLOT_REACH out: its trees use it.
const _: () = assert!(PLOT_REACH >= TREE_REACH);

/// A hash of what [`trees`] reads for the patches from `lo` to `hi`
/// beyond `buffer` (the road buffer near them): the land use and road of
/// every patch up to [`TREE_REACH`] past them, and each primary whose
/// verge they line (its drawn line and band patches). The terrain and
/// water do not change within a city's life.
pub(crate) fn trees_key(
    grid: &PatchGrid,
    graph: &StreetGraph,
    lo: IVec2,
    hi: IVec2,
    buffer: &RoadBuffer,
) -> u64 {
    let reach = IVec2::splat(TREE_REACH);
    let (l, h) = (
        (lo - reach).max(IVec2::ZERO),
        (hi + reach).min(IVec2::new(grid.width() as i32, grid.height() as i32)),
    );
    let mut key = Key::new();
    for y in l.y..h.y {
        for x in l.x..h.x {
            let i = grid.index(IVec2::new(x, y));
            key = key.u32(grid.land_use[i] as u32 | (grid.road[i] as u32) << 8);
        }
    }
    key = buffer.capsules.iter().fold(key, Key::capsule);
    for e in owned_or_touching_primaries(graph, grid, lo, hi) {
        let edge = graph.edge(e);
        key = key.u32(e);
        for p in &edge.drawn {
            key = key.f32(p.x).f32(p.y);
        }
        for &i in edge.patches() {
            key = key.u32(i);
        }
    }
    key.finish()
}

/// The road buffer [`trees`] places the trees of `lo` to `hi` clear of,
/// cut from `buffer`, a road buffer that holds every piece within
/// [`TREE_REACH`] of them (a chunk's plan's).
pub(crate) fn trees_buffer(buffer: &RoadBuffer, lo: IVec2, hi: IVec2) -> RoadBuffer {
    let reach = IVec2::splat(TREE_REACH);
    buffer.around(
        (lo - reach).as_vec2(),
        (hi + reach).as_vec2(),
        BUFFER_MARGIN + TREE_CLEARANCE,
    )
}

/// [`trees`] clear of `buffer`: the same trees from any buffer that holds
/// every piece of the road buffer within [`TREE_REACH`] of the rect (a
/// piece farther out is never within [`TREE_CLEARANCE`] of a tree).
pub(crate) fn trees_clear_of(
    grid: &PatchGrid,
    graph: &StreetGraph,
    lo: IVec2,
    hi: IVec2,
    buffer: &RoadBuffer,
) -> Vec<Tree> {
    let mut out = Vec::new();
    let lo = lo.max(IVec2::ZERO);
    let hi = hi.min(IVec2::new(grid.width() as i32, grid.height() as i32));
    for y in lo.y..hi.y {
        for x in lo.x..hi.x {
            let p = IVec2::new(x, y);
            let i = grid.index(p);
            let (spots, chance) = match grid.land_use[i] {
                LandUse::Park if !grid.is_road(i) => (PARK_TREES, PARK_TREE_CHANCE),
                LandUse::Cemetery if !grid.is_road(i) => (1, CEMETERY_TREE_CHANCE),
                _ => (0, 0.0),
            };
            for k in 0..spots {
                let s = tree_seed(p, k);
                if unit(s, 0) >= chance {
                    continue;
                }
                // Cemetery trees keep to the patch's edge, clear of the stones.
                let (jx, jz) = if grid.land_use[i] == LandUse::Cemetery {
                    (0.1 + 0.8 * unit(s, 1), 0.08)
                } else {
                    (0.15 + 0.7 * unit(s, 1), 0.15 + 0.7 * unit(s, 2))
                };
                let at = Vec2::new(x as f32 + jx, y as f32 + jz);
                if buffer.clearance(at) < TREE_CLEARANCE {
                    continue;
                }
                out.push(tree_at(grid, at, s));
            }
        }
    }
    // Verge trees: beside each primary road patch, beyond the ribbon.
    for e in owned_or_touching_primaries(graph, grid, lo, hi) {
        let edge = graph.edge(e);
        let pts = centreline(edge);
        let hw = half_width(edge.class);
        for &i in edge.patches() {
            let p = grid.position(i as usize);
            if p.x < lo.x || p.y < lo.y || p.x >= hi.x || p.y >= hi.y || grid.water[i as usize] {
                continue;
            }
            let centre = p.as_vec2() + Vec2::splat(0.5);
            let Some((q, _)) = nearest_on(&pts, centre) else {
                continue;
            };
            let off = centre - q;
            if off.length() < 0.2 {
                continue;
            }
            let at = q + off.normalize() * (hw + VERGE_OFFSET);
            let s = tree_seed(p, 9);
            if unit(s, 0) < 0.25 || buffer.clearance(at) < TREE_CLEARANCE {
                continue;
            }
            // On the primary's own band (its verge), never on a plot. The
            // tree belongs to the chunk of the band patch it stands beside.
            let spot = IVec2::new(at.x.floor() as i32, at.y.floor() as i32);
            if grid
                .try_index(spot)
                .is_none_or(|j| grid.water[j] || grid.road[j] != RoadClass::Primary)
            {
                continue;
            }
            out.push(tree_at(grid, at, s));
        }
    }
    out
}

/// The primary edges whose ribbon touches the chunks of `lo` to `hi`.
fn owned_or_touching_primaries(
    graph: &StreetGraph,
    grid: &PatchGrid,
    lo: IVec2,
    hi: IVec2,
) -> Vec<u32> {
    let mut out = edges_near(graph, grid, lo, hi);
    out.retain(|e| graph.edge(*e).class == RoadClass::Primary);
    out
}

/// The point of polyline `pts` nearest `p`, and its distance.
fn nearest_on(pts: &[Vec2], p: Vec2) -> Option<(Vec2, f32)> {
    pts.windows(2)
        .map(|w| {
            let ab = w[1] - w[0];
            let t = if ab.length_squared() > 0.0 {
                ((p - w[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = w[0] + ab * t;
            (q, (p - q).length())
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

fn tree_at(grid: &PatchGrid, at: Vec2, s: u64) -> Tree {
    let conifer = unit(s, 3) < 0.3;
    let height = 0.6 + 0.6 * unit(s, 4);
    Tree {
        position: Vec3::new(at.x, ground_at(grid, at.x, at.y), at.y),
        height,
        crown: if conifer { 0.22 } else { 0.3 } + 0.12 * unit(s, 5),
        conifer,
    }
}

/// The mesh of one tree one world unit tall with a crown of radius 1 (the
/// view scales it per tree): a trunk, and a cone or a rounded crown.
pub fn tree_mesh(conifer: bool) -> MeshData {
    let mut mesh = MeshData::default();
    let trunk = linear(crate::scene::palette::TRUNK);
    let leaves = linear(if conifer {
        crate::scene::palette::CONIFER
    } else {
        crate::scene::palette::BROADLEAF
    });
    let sides = 6;
    let ring = |r: f32, y: f32| -> Vec<Vec3> {
        (0..sides)
            .map(|k| {
                let a = k as f32 / sides as f32 * std::f32::consts::TAU;
                Vec3::new(r * a.cos(), y, r * a.sin())
            })
            .collect()
    };
    let (t0, t1) = (ring(0.08, 0.0), ring(0.08, 0.45));
    let axis = Vec3::new(0.0, 0.2, 0.0);
    for k in 0..sides {
        let n = (k + 1) % sides;
        mesh.quad_facing([t0[k], t0[n], t1[n], t1[k]], axis, trunk);
    }
    if conifer {
        let base = ring(1.0, 0.3);
        let tip = Vec3::new(0.0, 1.0, 0.0);
        let inside = Vec3::new(0.0, 0.5, 0.0);
        for k in 0..sides {
            let n = (k + 1) % sides;
            mesh.tri_facing([base[k], base[n], tip], inside, leaves);
            mesh.tri_facing([base[k], base[n], Vec3::new(0.0, 0.3, 0.0)], inside, leaves);
        }
    } else {
        // A rounded crown: two rings between a bottom and a top point.
        let (low, high) = (ring(0.85, 0.55), ring(0.75, 0.85));
        let (bottom, top) = (Vec3::new(0.0, 0.35, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let inside = Vec3::new(0.0, 0.68, 0.0);
        for k in 0..sides {
            let n = (k + 1) % sides;
            mesh.tri_facing([bottom, low[k], low[n]], inside, leaves);
            mesh.quad_facing([low[k], low[n], high[n], high[k]], inside, leaves);
            mesh.tri_facing([high[k], high[n], top], inside, leaves);
        }
    }
    mesh
}

/// The trees `trees` merged into one mesh (for exports, which carry no
/// instances): each a scaled copy of [`tree_mesh`].
pub fn trees_mesh(trees: &[Tree]) -> MeshData {
    let shapes = [tree_mesh(false), tree_mesh(true)];
    let mut mesh = MeshData::default();
    for t in trees {
        let shape = &shapes[usize::from(t.conifer)];
        let (at, scale) = tree_scale(t);
        let base = mesh.positions.len() as u32;
        for (p, n) in shape.positions.iter().zip(&shape.normals) {
            mesh.positions
                .push((at + Vec3::from_array(*p) * scale).to_array());
            mesh.normals.push(
                (Vec3::from_array(*n) / scale)
                    .normalize_or(Vec3::Y)
                    .to_array(),
            );
        }
        mesh.colors.extend_from_slice(&shape.colors);
        mesh.indices.extend(shape.indices.iter().map(|k| base + k));
    }
    mesh
}

/// The placement of tree `t` as a transform's (translation, scale): the
/// mesh of [`tree_mesh`] is one unit tall with a crown of radius 1.
pub fn tree_scale(t: &Tree) -> (Vec3, Vec3) {
    (t.position, Vec3::new(t.crown, t.height, t.crown))
}
