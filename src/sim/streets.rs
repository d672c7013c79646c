//! The street graph: nodes at junctions and dead ends, edges as polylines in
//! metres, derived from the road raster and kept up to date from the patches
//! whose roads changed, never by a pass over the whole map.
//!
//! # From raster to graph
//!
//! Agents lay roads on a 4-connected raster. The graph is built on the
//! raster's *vertices*:
//!
//! * a road patch that lies in no 2x2 square of road is a **thin** vertex at
//!   the patch centre;
//! * a 2x2 square of road is a **square**, at the square's centre (the
//!   corner its four patches share). A 2-patch-wide band is a row of
//!   squares, so its vertices run along the band's centreline. A square
//!   that touches other squares along both axes (a 3x3 block, the corner or
//!   crossing of two bands) is a *blob*: it is merged with every square it
//!   touches into one vertex, at the mean of their centres.
//!
//! ```text
//!   thin road . . # . .      squares:   # #        a 2x2 square is one
//!   patches   . . # . .                 # #        vertex at its centre (+)
//!   # # # # # # # # # #          . . # # + # # . .
//!   . . # . .                          # #
//!   a plus sign: one node     a band:  # # # # # #   vertices + at the
//!   of 4 streets                       # + + + + #   centreline, one per
//!                                      # # # # # #   square (shown 3 wide
//!                                                    for the picture only)
//! ```
//!
//! Vertices are joined when their patches are 4-adjacent (thin to thin),
//! when their squares overlap (square to square), or when a thin patch
//! touches a square's patch (to the overlapping square whose centre is
//! nearest). A vertex is a **node** when it has other than two neighbours
//! (dead ends, junctions) or where the road class changes; a loop with no
//! node at all gets one at its lowest vertex. An **edge** is the chain of
//! vertices between two nodes.
//!
//! # Geometry
//!
//! An edge's chain is first made 8-connected (each pair of perpendicular
//! unit steps, a staircase's corner, becomes one diagonal step), then
//! simplified by Douglas-Peucker with a tolerance of [`SIMPLIFY_TOLERANCE`]
//! patches: a 1:1 staircase's corners lie 0.71 patch from its diagonal and
//! a 1:3 staircase's 0.95, so both become straight lines. Real corners (a
//! turn of 90 degrees or more, or the diagonal step between two straight
//! runs at right angles) are kept, so a block keeps its corners with a kerb
//! cut of half a patch. The simplified polyline keeps points of the
//! 8-connected chain, so its length lies between the straight distance of
//! its ends and the chain's length.
//!
//! # Updates
//!
//! [`lay_road`](crate::sim::roads::lay_road) and
//! [`remove_road`](crate::sim::roads::remove_road) note each patch they
//! change in [`PatchGrid::street_changes`]. [`StreetGraph::update`] removes
//! every node and edge within [`UPDATE_REACH`] patches of a change, then
//! traces the graph again from the vertices there and from the ends of what
//! it removed. [`StreetGraph::canonical`] gives a form that does not depend
//! on the order of updates, so a test can compare it with a full rebuild.
//!
//! # Chunks
//!
//! The 3D view draws each edge as a ribbon of its class's width
//! ([`crate::sim::units::road_width_m`]) in the chunk of its first node
//! (`a`), and every node's junction surface in its own chunk. The graph
//! keeps, for each chunk, the edges whose ribbon (widened by the widest
//! road's half-width) touches it ([`StreetGraph::edges_touching`]), and the
//! chunks that an added or removed edge or node touches
//! ([`StreetGraph::take_changed_chunks`]), which the tick marks dirty.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use bevy::math::{IVec2, Vec2};
use bevy::prelude::*;

use crate::sim::grid::{CHUNK_SIDE, ORTHOGONAL, PatchGrid, RoadClass};
use crate::sim::primaries::{BandIndex, PrimaryNetwork, centre_of, is_station, patch_of};
use crate::sim::units::{METRES_PER_PATCH, PRIMARY_WIDTH_M};

/// Douglas-Peucker tolerance, patches: straightens 1:1 to 1:3 staircases.
pub const SIMPLIFY_TOLERANCE: f32 = 0.95;

/// Douglas-Peucker tolerance (metres) along a primary's stations: keeps its
/// polyline's vertices, drops the stations between them.
pub const PRIMARY_TOLERANCE: f32 = 0.05;
/// Douglas-Peucker tolerance (patches) of the line a street's ribbon is
/// drawn along ([`StreetEdge::drawn`]): a 1:2 staircase made 8-connected
/// strays 0.45 patch from its diagonal and becomes straight; a 1:3 one
/// keeps a gentle bend or two, and the ribbon strays at most half a patch
/// off its road patches.
pub const DRAW_TOLERANCE: f32 = 0.5;
/// Tolerance (patches) of the line a primary's ribbon is drawn along: a
/// primary routed patch by patch (kept where its simplified line would be
/// steeper or wetter) steps along the raster, and its ribbon is drawn along
/// the line this leaves of its stations.
pub const PRIMARY_DRAW_TOLERANCE: f32 = 0.6;

/// Patches around a changed patch whose nodes and edges are traced again:
/// far enough for every vertex whose squares, neighbours or degree the change
/// can alter.
pub const UPDATE_REACH: i32 = 3;

/// Identifies a raster vertex: `2 × patch index` for a thin road patch,
/// `2 × index + 1` for a group of squares, by the index of its lowest square's
/// lower-left patch. Ordered by row, then column.
pub type VertexKey = u64;

fn thin_key(i: usize) -> VertexKey {
    (i as u64) << 1
}

fn group_key(i: usize) -> VertexKey {
    ((i as u64) << 1) | 1
}

fn is_group(k: VertexKey) -> bool {
    k & 1 == 1
}

fn key_index(k: VertexKey) -> usize {
    (k >> 1) as usize
}

/// A node of the street graph.
#[derive(Clone, Debug, PartialEq)]
pub struct StreetNode {
    /// Where it is, metres from the map's lower-left corner.
    pub position: Vec2,
    /// The road class of its patches (the highest, for a group of squares).
    pub class: RoadClass,
    /// Edges that end here (a loop twice), by edge id.
    pub edges: Vec<u32>,
    /// Whether it anchors a loop that has no other node.
    pub loop_anchor: bool,
    patches: Vec<u32>,
}

/// An edge of the street graph: one street between two nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct StreetEdge {
    /// The node it starts at (the lower key of its two ends).
    pub a: VertexKey,
    /// The node it ends at.
    pub b: VertexKey,
    /// Road class of its patches.
    pub class: RoadClass,
    /// The simplified polyline from `a` to `b`, metres.
    pub points: Vec<Vec2>,
    /// The line the 3D view draws its ribbon along, metres: the chain made
    /// 8-connected and simplified more tightly ([`DRAW_TOLERANCE`],
    /// [`PRIMARY_DRAW_TOLERANCE`]), so a ribbon keeps close to its road
    /// patches and off the plots beside them, yet shows no staircase.
    pub drawn: Vec<Vec2>,
    /// Length of `points`, metres.
    pub length: f32,
    /// Length of the raster chain made 8-connected (a diagonal pair of steps
    /// counted as √2 patches), metres.
    pub chain_length: f32,
    chain: Vec<VertexKey>,
    patches: Vec<u32>,
}

impl StreetEdge {
    /// Straight distance between its ends, metres.
    pub fn straight(&self) -> f32 {
        (self.points[self.points.len() - 1] - self.points[0]).length()
    }

    /// The raster vertices from `a` to `b`.
    pub fn chain(&self) -> &[VertexKey] {
        &self.chain
    }

    /// The road patches of its chain's inner vertices (its ends' patches
    /// belong to its nodes), sorted.
    pub fn patches(&self) -> &[u32] {
        &self.patches
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Owner {
    Node(VertexKey),
    Edge(u32),
}

/// The street graph of the road raster (see the module docs).
#[derive(Resource, Clone, Debug, Default)]
pub struct StreetGraph {
    nodes: BTreeMap<VertexKey, StreetNode>,
    edges: Vec<Option<StreetEdge>>,
    free: Vec<u32>,
    /// Directed first steps (node, next vertex) of every edge.
    covered: HashMap<(VertexKey, VertexKey), u32>,
    /// Vertices inside an edge's chain.
    interior: HashMap<VertexKey, u32>,
    /// Which nodes and edges each road patch belongs to.
    owners: HashMap<u32, Vec<Owner>>,
    /// Edges whose ribbon touches each chunk (see the module docs).
    touching: HashMap<(u32, u32), BTreeSet<u32>>,
    /// Chunks an edge or node touched as it came or went, since the last
    /// [`StreetGraph::take_changed_chunks`].
    changed_chunks: BTreeSet<(u32, u32)>,
    /// Chunks across and down of the map the graph was last traced on.
    chunk_counts: (u32, u32),
    /// Full rebuilds and incremental updates so far (for tests and `sprawl bench`).
    pub rebuilds: u32,
    /// Incremental updates applied.
    pub updates: u32,
    /// Wall time spent in incremental updates, seconds (for `sprawl bench`).
    pub update_seconds: f64,
}

/// The graph in a form that depends only on the raster: nodes sorted by key,
/// edges between node ranks, directed from the lower rank, sorted.
#[derive(Clone, Debug, PartialEq)]
pub struct CanonicalGraph {
    /// (key, position) of every node, sorted by key.
    pub nodes: Vec<(VertexKey, Vec2)>,
    /// (rank of a, rank of b, class, polyline) of every edge, sorted.
    pub edges: Vec<(u32, u32, RoadClass, Vec<Vec2>)>,
}

impl StreetGraph {
    /// The graph of `grid`'s roads, built from scratch, with no primaries
    /// (every road patch is read from the raster).
    pub fn build(grid: &PatchGrid) -> Self {
        Self::build_with(grid, &PrimaryNetwork::default())
    }

    /// The graph of `grid`'s roads, built from scratch: primaries from
    /// their polylines (`network`), other roads from the raster.
    pub fn build_with(grid: &PatchGrid, network: &PrimaryNetwork) -> Self {
        let mut graph = Self::default();
        graph.rebuild(grid, network);
        // A graph built afresh is drawn afresh: nothing drawn before changed.
        graph.changed_chunks.clear();
        graph
    }

    /// Rebuilds the whole graph from `grid` and `network` and forgets its
    /// pending changes.
    pub fn rebuild(&mut self, grid: &PatchGrid, network: &PrimaryNetwork) {
        let (rebuilds, updates, update_seconds) =
            (self.rebuilds + 1, self.updates, self.update_seconds);
        *self = Self {
            rebuilds,
            updates,
            update_seconds,
            ..Self::default()
        };
        self.chunk_counts = grid.chunk_counts();
        // Every chunk is drawn again: what the old graph drew goes too.
        let (cw, ch) = self.chunk_counts;
        self.changed_chunks = (0..ch).flat_map(|y| (0..cw).map(move |x| (x, y))).collect();
        let mut raster = Raster::new(grid, network.index());
        let mut seeds = BTreeSet::new();
        let mut roads: Vec<u32> = grid.road_patches.clone();
        roads.sort_unstable();
        for i in roads {
            raster.vertices_of(grid.position(i as usize), &mut seeds);
        }
        self.trace_from(&mut raster, seeds);
    }

    /// Brings the graph up to date with the road patches in `changed` (each
    /// laid or removed since the last update), for a city without primaries.
    pub fn update(&mut self, grid: &PatchGrid, changed: &[u32]) {
        self.update_with(grid, &PrimaryNetwork::default(), changed);
    }

    /// Brings the graph up to date with the road patches in `changed` (each
    /// laid, removed, or given to another station since the last update).
    pub fn update_with(&mut self, grid: &PatchGrid, network: &PrimaryNetwork, changed: &[u32]) {
        if changed.is_empty() {
            return;
        }
        let started = std::time::Instant::now();
        self.apply(grid, network.index(), changed);
        self.updates += 1;
        self.update_seconds += started.elapsed().as_secs_f64();
    }

    fn apply(&mut self, grid: &PatchGrid, band: &BandIndex, changed: &[u32]) {
        self.chunk_counts = grid.chunk_counts();
        let mut near: BTreeSet<u32> = BTreeSet::new();
        for &c in changed {
            let p = grid.position(c as usize);
            for q in grid.window(p, UPDATE_REACH) {
                near.insert(grid.index(q) as u32);
            }
        }
        // Everything that touches the neighbourhood of a change goes.
        let mut gone_edges: BTreeSet<u32> = BTreeSet::new();
        let mut gone_nodes: BTreeSet<VertexKey> = BTreeSet::new();
        for i in &near {
            for o in self.owners.get(i).into_iter().flatten() {
                match *o {
                    Owner::Node(k) => gone_nodes.insert(k),
                    Owner::Edge(e) => gone_edges.insert(e),
                };
            }
        }
        // A node that goes takes its edges; a loop's anchor goes with its loop.
        loop {
            let before = (gone_edges.len(), gone_nodes.len());
            for k in &gone_nodes {
                gone_edges.extend(self.nodes[k].edges.iter().copied());
            }
            for e in &gone_edges {
                let edge = self.edge(*e);
                for end in [edge.a, edge.b] {
                    if self.nodes[&end].loop_anchor {
                        gone_nodes.insert(end);
                    }
                }
            }
            if before == (gone_edges.len(), gone_nodes.len()) {
                break;
            }
        }
        let mut seeds: BTreeSet<VertexKey> = BTreeSet::new();
        let mut footprint: BTreeSet<u32> = near;
        for e in gone_edges {
            let edge = self.remove_edge(e);
            seeds.insert(edge.a);
            seeds.insert(edge.b);
            footprint.extend(edge.patches);
        }
        for k in &gone_nodes {
            let node = self.remove_node(*k);
            footprint.extend(node.patches);
        }
        seeds.retain(|k| !gone_nodes.contains(k));
        let mut raster = Raster::new(grid, band);
        for i in footprint {
            let p = grid.position(i as usize);
            if grid.is_road_at(p) {
                raster.vertices_of(p, &mut seeds);
            }
        }
        self.trace_from(&mut raster, seeds);
    }

    /// Ids of the edges whose ribbon touches chunk `c` (widened by the
    /// widest road's half-width), in id order.
    pub fn edges_touching(&self, c: (u32, u32)) -> impl Iterator<Item = u32> + '_ {
        self.touching.get(&c).into_iter().flatten().copied()
    }

    /// The chunks whose ribbons or junctions changed since the last call
    /// (edges and nodes added or removed there), clearing them.
    pub fn take_changed_chunks(&mut self) -> Vec<(u32, u32)> {
        std::mem::take(&mut self.changed_chunks)
            .into_iter()
            .collect()
    }

    /// The chunks a ribbon through `points` (metres) touches, widened by
    /// the widest road's half-width, within the map's chunks.
    fn chunks_of(&self, points: &[Vec2]) -> Vec<(u32, u32)> {
        let (cw, ch) = self.chunk_counts;
        if cw == 0 || ch == 0 {
            return Vec::new();
        }
        let side = CHUNK_SIDE as f32 * METRES_PER_PATCH;
        let reach = PRIMARY_WIDTH_M / 2.0 + 1.0;
        let cell = |v: f32, n: u32| ((v / side).floor().max(0.0) as u32).min(n - 1);
        let mut out = Vec::new();
        let first = [points[0], points[0]];
        let pairs = points.windows(2).chain(std::iter::once(&first[..]));
        for w in pairs {
            let (lo, hi) = (w[0].min(w[1]) - reach, w[0].max(w[1]) + reach);
            for y in cell(lo.y, ch)..=cell(hi.y, ch) {
                for x in cell(lo.x, cw)..=cell(hi.x, cw) {
                    out.push((x, y));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Nodes, by key.
    pub fn nodes(&self) -> impl Iterator<Item = (VertexKey, &StreetNode)> + '_ {
        self.nodes.iter().map(|(k, n)| (*k, n))
    }

    /// The node with key `k`.
    pub fn node(&self, k: VertexKey) -> Option<&StreetNode> {
        self.nodes.get(&k)
    }

    /// Edges with their ids, in id order.
    pub fn edges(&self) -> impl Iterator<Item = (u32, &StreetEdge)> + '_ {
        self.edges
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.as_ref().map(|e| (i as u32, e)))
    }

    /// Edges in an order that depends only on the raster (by their ends,
    /// then their first step), not on the order of updates: readers that sum
    /// or search over edges get the same figures from an incremental graph
    /// and a rebuild.
    pub fn edges_in_order(&self) -> Vec<&StreetEdge> {
        let mut edges: Vec<&StreetEdge> = self.edges().map(|(_, e)| e).collect();
        edges.sort_unstable_by_key(|e| (e.a, e.b, e.chain[1]));
        edges
    }

    /// The edge with id `e`.
    pub fn edge(&self, e: u32) -> &StreetEdge {
        self.edges[e as usize].as_ref().expect("a live edge id")
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len() - self.free.len()
    }

    /// Streets meeting at node `k`: its undirected degree, a loop counted twice (as OSMnx counts).
    pub fn streets_at(&self, k: VertexKey) -> usize {
        self.nodes.get(&k).map_or(0, |n| n.edges.len())
    }

    /// The graph in canonical form (see [`CanonicalGraph`]).
    pub fn canonical(&self) -> CanonicalGraph {
        let nodes: Vec<(VertexKey, Vec2)> =
            self.nodes.iter().map(|(k, n)| (*k, n.position)).collect();
        let rank = |k: VertexKey| {
            nodes
                .binary_search_by_key(&k, |n| n.0)
                .expect("edge ends are nodes") as u32
        };
        let mut edges: Vec<(u32, u32, RoadClass, Vec<Vec2>)> = self
            .edges()
            .map(|(_, e)| (rank(e.a), rank(e.b), e.class, e.points.clone()))
            .collect();
        edges.sort_by(|x, y| {
            (x.0, x.1, x.2 as u8)
                .cmp(&(y.0, y.1, y.2 as u8))
                .then_with(|| cmp_points(&x.3, &y.3))
        });
        CanonicalGraph { nodes, edges }
    }

    fn trace_from(&mut self, raster: &mut Raster, seeds: BTreeSet<VertexKey>) {
        let mut loose = Vec::new();
        let mut starts = Vec::new();
        for v in seeds {
            if self.nodes.contains_key(&v) || raster.is_node(v) {
                self.ensure_node(raster, v, false);
                starts.push(v);
            } else if !self.interior.contains_key(&v) {
                loose.push(v);
            }
        }
        for v in starts {
            self.trace_node(raster, v);
        }
        // Vertices still on no edge lie on chains whose nodes were not seeds,
        // or on loops with no node at all.
        for v in loose {
            if self.interior.contains_key(&v) || self.nodes.contains_key(&v) {
                continue;
            }
            let neighbours = raster.neighbours(v).to_vec();
            let mut lowest = v;
            let mut found = None;
            let (mut prev, mut cur) = (v, neighbours[0]);
            loop {
                if cur == v {
                    break;
                }
                if self.nodes.contains_key(&cur) || raster.is_node(cur) {
                    found = Some(cur);
                    break;
                }
                lowest = lowest.min(cur);
                let next = raster.other_neighbour(cur, prev);
                (prev, cur) = (cur, next);
            }
            match found {
                Some(n) => {
                    self.ensure_node(raster, n, false);
                    self.trace_node(raster, n);
                    // The other way from `v` may reach another node.
                    let (mut prev, mut cur) = (v, neighbours[1]);
                    while !(self.nodes.contains_key(&cur) || raster.is_node(cur)) {
                        let next = raster.other_neighbour(cur, prev);
                        (prev, cur) = (cur, next);
                    }
                    self.ensure_node(raster, cur, false);
                    self.trace_node(raster, cur);
                }
                None => {
                    self.ensure_node(raster, lowest, true);
                    self.trace_node(raster, lowest);
                }
            }
        }
    }

    fn ensure_node(&mut self, raster: &mut Raster, k: VertexKey, loop_anchor: bool) {
        if self.nodes.contains_key(&k) {
            return;
        }
        let patches = raster.patches_of(k);
        for &i in &patches {
            self.owners.entry(i).or_default().push(Owner::Node(k));
        }
        let node = StreetNode {
            position: raster.position(k),
            class: raster.class(k),
            edges: Vec::new(),
            loop_anchor,
            patches,
        };
        for c in self.chunks_of(&[node.position]) {
            self.note_changed(c);
        }
        self.nodes.insert(k, node);
    }

    /// Traces every street from node `n` that no edge covers yet.
    fn trace_node(&mut self, raster: &mut Raster, n: VertexKey) {
        let neighbours = raster.neighbours(n).to_vec();
        for first in neighbours {
            if self.covered.contains_key(&(n, first)) {
                continue;
            }
            let mut chain = vec![n, first];
            let (mut prev, mut cur) = (n, first);
            while !(self.nodes.contains_key(&cur) || raster.is_node(cur)) {
                let next = raster.other_neighbour(cur, prev);
                chain.push(next);
                (prev, cur) = (cur, next);
            }
            self.ensure_node(raster, cur, false);
            self.add_edge(raster, chain);
        }
    }

    fn add_edge(&mut self, raster: &mut Raster, mut chain: Vec<VertexKey>) {
        let n = chain.len();
        if (chain[n - 1], chain[n - 2]) < (chain[0], chain[1]) {
            chain.reverse();
        }
        let points: Vec<Vec2> = chain.iter().map(|k| raster.position(*k)).collect();
        // A primary's stations lie on its true polyline: only points in
        // line with their neighbours go.
        let primary = chain.iter().filter(|k| is_station(**k)).count() >= 2;
        let eight = if primary {
            points.clone()
        } else {
            eight_connected(&points)
        };
        let chain_length = polyline_length(&eight);
        let simple = if primary {
            simplify(&eight, PRIMARY_TOLERANCE)
        } else {
            simplify_keeping_corners(&eight, SIMPLIFY_TOLERANCE * METRES_PER_PATCH)
        };
        let drawn = if primary {
            simplify(&eight, PRIMARY_DRAW_TOLERANCE * METRES_PER_PATCH)
        } else {
            simplify_keeping_corners(&eight, DRAW_TOLERANCE * METRES_PER_PATCH)
        };
        let class = if n > 2 {
            raster.class(chain[1])
        } else {
            let (x, y) = (raster.class(chain[0]), raster.class(chain[1]));
            if (x as u8) <= (y as u8) { x } else { y }
        };
        let mut patches = Vec::new();
        for k in &chain[1..n - 1] {
            patches.extend(raster.patches_of(*k));
        }
        patches.sort_unstable();
        patches.dedup();
        let edge = StreetEdge {
            a: chain[0],
            b: chain[n - 1],
            class,
            length: polyline_length(&simple),
            points: simple,
            drawn,
            chain_length,
            chain,
            patches,
        };
        let id = match self.free.pop() {
            Some(id) => id,
            None => {
                self.edges.push(None);
                self.edges.len() as u32 - 1
            }
        };
        self.covered.insert((edge.chain[0], edge.chain[1]), id);
        self.covered
            .insert((edge.chain[n - 1], edge.chain[n - 2]), id);
        for k in &edge.chain[1..n - 1] {
            self.interior.insert(*k, id);
        }
        for &i in &edge.patches {
            self.owners.entry(i).or_default().push(Owner::Edge(id));
        }
        for c in self.chunks_of(&edge.drawn) {
            self.touching.entry(c).or_default().insert(id);
            self.note_changed(c);
        }
        self.nodes
            .get_mut(&edge.a)
            .expect("end node")
            .edges
            .push(id);
        self.nodes
            .get_mut(&edge.b)
            .expect("end node")
            .edges
            .push(id);
        self.edges[id as usize] = Some(edge);
    }

    fn remove_edge(&mut self, id: u32) -> StreetEdge {
        let edge = self.edges[id as usize].take().expect("a live edge id");
        self.free.push(id);
        let n = edge.chain.len();
        self.covered.remove(&(edge.chain[0], edge.chain[1]));
        self.covered.remove(&(edge.chain[n - 1], edge.chain[n - 2]));
        for k in &edge.chain[1..n - 1] {
            self.interior.remove(k);
        }
        for i in &edge.patches {
            self.disown(*i, Owner::Edge(id));
        }
        for c in self.chunks_of(&edge.drawn) {
            if let Some(set) = self.touching.get_mut(&c) {
                set.remove(&id);
                if set.is_empty() {
                    self.touching.remove(&c);
                }
            }
            self.note_changed(c);
        }
        for end in [edge.a, edge.b] {
            if let Some(node) = self.nodes.get_mut(&end)
                && let Some(at) = node.edges.iter().position(|e| *e == id)
            {
                node.edges.remove(at);
            }
        }
        edge
    }

    fn remove_node(&mut self, k: VertexKey) -> StreetNode {
        let node = self.nodes.remove(&k).expect("a live node");
        for i in &node.patches {
            self.disown(*i, Owner::Node(k));
        }
        for c in self.chunks_of(&[node.position]) {
            self.note_changed(c);
        }
        node
    }

    /// Notes that chunk `c`'s ribbons changed: it and the chunks whose
    /// plots may reach into it (a building belongs to the chunk of its
    /// plot's first patch, row by row, and is clipped clear of the ribbons
    /// it reaches; a lot's box reaches one chunk on either side along x and
    /// the next one along y).
    fn note_changed(&mut self, c: (u32, u32)) {
        for dy in [0, 1] {
            for dx in [-1i64, 0, 1] {
                let x = c.0 as i64 - dx;
                if let (Ok(x), Some(y)) = (u32::try_from(x), c.1.checked_sub(dy)) {
                    self.changed_chunks.insert((x, y));
                }
            }
        }
    }

    fn disown(&mut self, i: u32, owner: Owner) {
        if let Some(list) = self.owners.get_mut(&i) {
            list.retain(|o| *o != owner);
            if list.is_empty() {
                self.owners.remove(&i);
            }
        }
    }
}

fn cmp_points(a: &[Vec2], b: &[Vec2]) -> std::cmp::Ordering {
    let key = |v: &[Vec2]| -> Vec<(u32, u32)> {
        v.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect()
    };
    key(a).cmp(&key(b))
}

/// Length of a polyline.
pub fn polyline_length(points: &[Vec2]) -> f32 {
    points.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

/// The polyline with each pair of perpendicular unit steps (one patch along
/// x, then one along y, or the reverse) replaced by one diagonal step.
pub fn eight_connected(points: &[Vec2]) -> Vec<Vec2> {
    let unit = |d: Vec2| {
        let m = METRES_PER_PATCH;
        (d.x.abs() == m && d.y == 0.0) || (d.y.abs() == m && d.x == 0.0)
    };
    let mut out = Vec::with_capacity(points.len());
    let Some(&first) = points.first() else {
        return out;
    };
    out.push(first);
    let mut i = 0;
    while i + 1 < points.len() {
        if i + 2 < points.len() {
            let (s, t) = (points[i + 1] - points[i], points[i + 2] - points[i + 1]);
            if unit(s) && unit(t) && s.dot(t) == 0.0 {
                out.push(points[i + 2]);
                i += 2;
                continue;
            }
        }
        out.push(points[i + 1]);
        i += 1;
    }
    out
}

/// Whether the 8-connected polyline turns a real corner at point `i`: a
/// turn of 90 degrees or more, or either end of one diagonal step between
/// two perpendicular straight runs (a right-angled corner, its kerb cut by
/// half a patch), as opposed to the alternating turns of a staircase.
fn is_corner(points: &[Vec2], i: usize) -> bool {
    let step = |k: usize| points[k + 1] - points[k];
    let n = points.len();
    if i == 0 || i + 1 >= n {
        return false;
    }
    if step(i - 1).dot(step(i)) <= 0.0 {
        return true;
    }
    let axis = |d: Vec2| (d.x == 0.0) != (d.y == 0.0);
    let chamfer = |k: usize| {
        // Step k is the diagonal, between straight runs at right angles.
        k >= 1
            && k + 1 < n - 1
            && !axis(step(k))
            && axis(step(k - 1))
            && axis(step(k + 1))
            && step(k - 1).dot(step(k + 1)) == 0.0
    };
    chamfer(i) || chamfer(i - 1)
}

/// [`simplify`], keeping every real corner ([`is_corner`]): the polyline is
/// cut at its corners and each piece simplified alone.
pub fn simplify_keeping_corners(points: &[Vec2], tolerance: f32) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::new();
    let mut from = 0;
    for i in 1..points.len() {
        if i + 1 == points.len() || is_corner(points, i) {
            let piece = simplify(&points[from..=i], tolerance);
            let skip = usize::from(!out.is_empty());
            out.extend_from_slice(&piece[skip..]);
            from = i;
        }
    }
    if out.is_empty() {
        out.extend_from_slice(points);
    }
    out
}

/// Douglas-Peucker simplification keeping the ends: drops every point
/// within `tolerance` of the line through the points kept on either side.
pub fn simplify(points: &[Vec2], tolerance: f32) -> Vec<Vec2> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0, points.len() - 1)];
    while let Some((lo, hi)) = stack.pop() {
        if hi <= lo + 1 {
            continue;
        }
        let (a, b) = (points[lo], points[hi]);
        let mut far = (0.0, lo);
        for (k, p) in points.iter().enumerate().take(hi).skip(lo + 1) {
            let d = distance_to_segment(*p, a, b);
            if d > far.0 {
                far = (d, k);
            }
        }
        if far.0 > tolerance {
            keep[far.1] = true;
            stack.push((lo, far.1));
            stack.push((far.1, hi));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// Distance from `p` to the segment from `a` to `b`.
pub fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 == 0.0 {
        return (p - a).length();
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    (p - (a + ab * t)).length()
}

/// The raster's vertices and their neighbours, memoised for one update.
struct Raster<'a> {
    grid: &'a PatchGrid,
    band: &'a BandIndex,
    groups: HashMap<usize, usize>,
    members: HashMap<usize, Vec<IVec2>>,
    neighbours: HashMap<VertexKey, Vec<VertexKey>>,
}

impl<'a> Raster<'a> {
    fn new(grid: &'a PatchGrid, band: &'a BandIndex) -> Self {
        Self {
            grid,
            band,
            groups: HashMap::new(),
            members: HashMap::new(),
            neighbours: HashMap::new(),
        }
    }

    /// Whether `p` is a road patch read from the raster: any road but a
    /// primary's band (which is read from its polyline).
    fn road(&self, p: IVec2) -> bool {
        self.grid.is_road_at(p) && !self.is_band(p)
    }

    /// The station band patch `p` belongs to, if it is one.
    fn band_station(&self, p: IVec2) -> Option<VertexKey> {
        let i = self.grid.try_index(p)?;
        if self.grid.road[i] != RoadClass::Primary {
            return None;
        }
        self.band.station_of(i)
    }

    fn is_band(&self, p: IVec2) -> bool {
        self.band_station(p).is_some()
    }

    /// The one station a thin raster patch `t` joins: the nearest station
    /// of the band patches next to it (lowest key on ties).
    fn link_station(&self, t: IVec2) -> Option<VertexKey> {
        let c = centre_of(t);
        ORTHOGONAL
            .iter()
            .filter_map(|d| self.band_station(t + *d))
            .filter_map(|k| self.band.station(k).map(|s| ((s.position - c).length(), k)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .map(|(_, k)| k)
    }

    /// Whether the 2x2 block with lower-left patch `c` is all road.
    fn square(&self, c: IVec2) -> bool {
        self.road(c)
            && self.road(c + IVec2::X)
            && self.road(c + IVec2::Y)
            && self.road(c + IVec2::ONE)
    }

    /// The squares (lower-left patches) that contain patch `p`, lowest index first.
    fn squares_containing(&self, p: IVec2) -> impl Iterator<Item = IVec2> + '_ {
        [p - IVec2::ONE, p - IVec2::Y, p - IVec2::X, p]
            .into_iter()
            .filter(move |c| self.square(*c))
    }

    fn thick(&self, p: IVec2) -> bool {
        self.squares_containing(p).next().is_some()
    }

    /// Squares joined to square `c`: side by side (sharing two patches),
    /// corner to corner (sharing one) where no square bridges the two, or
    /// touching without overlap (a band that jogs by a patch: some patch of
    /// one is 4-adjacent to a patch of the other) where no square overlaps
    /// both.
    fn square_links(&self, c: IVec2) -> Vec<IVec2> {
        let mut out = Vec::new();
        for d in [IVec2::NEG_Y, IVec2::NEG_X, IVec2::X, IVec2::Y] {
            if self.square(c + d) {
                out.push(c + d);
            }
        }
        for d in [
            IVec2::new(-1, -1),
            IVec2::new(1, -1),
            IVec2::new(-1, 1),
            IVec2::new(1, 1),
        ] {
            if self.square(c + d)
                && !self.square(c + IVec2::new(d.x, 0))
                && !self.square(c + IVec2::new(0, d.y))
            {
                out.push(c + d);
            }
        }
        for dy in -2..=2i32 {
            for dx in -2..=2i32 {
                let d = IVec2::new(dx, dy);
                // Offsets whose 2x2 blocks touch along a side without overlapping.
                if d.abs().max_element() != 2 || d.abs().min_element() > 1 || !self.square(c + d) {
                    continue;
                }
                let bridged = (-1..=1).any(|by| {
                    (-1..=1).any(|bx| {
                        let s = c + IVec2::new(bx, by);
                        (s - (c + d)).abs().max_element() <= 1 && self.square(s)
                    })
                });
                if !bridged {
                    out.push(c + d);
                }
            }
        }
        out
    }

    /// Whether square `c` touches squares along both axes.
    fn blob(&self, c: IVec2) -> bool {
        let links = self.square_links(c);
        let along_x = links.iter().any(|l| l.x != c.x);
        let along_y = links.iter().any(|l| l.y != c.y);
        along_x && along_y
    }

    /// The group (index of its lowest square) that square `c` belongs to.
    fn group(&mut self, c: IVec2) -> usize {
        let ci = self.grid.index(c);
        if let Some(g) = self.groups.get(&ci) {
            return *g;
        }
        let mut seen = BTreeSet::from([ci]);
        let mut stack = vec![c];
        let mut members = Vec::new();
        while let Some(s) = stack.pop() {
            members.push(s);
            let blob = self.blob(s);
            for l in self.square_links(s) {
                if (blob || self.blob(l)) && seen.insert(self.grid.index(l)) {
                    stack.push(l);
                }
            }
        }
        let rep = *seen.first().expect("the square itself");
        members.sort_by_key(|m| self.grid.index(*m));
        for i in &seen {
            self.groups.insert(*i, rep);
        }
        self.members.insert(rep, members);
        rep
    }

    /// The square containing thick patch `q` that thin patch `t` attaches
    /// to: the one whose centre is nearest `t`'s (lowest index on ties).
    fn attach(&mut self, q: IVec2, t: IVec2) -> usize {
        let target = t.as_vec2() + 0.5;
        let best = self
            .squares_containing(q)
            .map(|c| ((c.as_vec2() + 1.0 - target).length_squared(), c))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map(|(_, c)| c)
            .expect("q is thick");
        self.group(best)
    }

    /// The vertices that road patch `p` belongs to.
    fn vertices_of(&mut self, p: IVec2, out: &mut BTreeSet<VertexKey>) {
        if let Some(k) = self.band_station(p) {
            out.insert(k);
            return;
        }
        let squares: Vec<IVec2> = self.squares_containing(p).collect();
        if squares.is_empty() {
            out.insert(thin_key(self.grid.index(p)));
        }
        for c in squares {
            let g = self.group(c);
            out.insert(group_key(g));
        }
    }

    fn members_of(&mut self, k: VertexKey) -> Vec<IVec2> {
        let rep = key_index(k);
        if !self.members.contains_key(&rep) {
            self.group(self.grid.position(rep));
        }
        self.members[&rep].clone()
    }

    /// The road patches of vertex `k`.
    fn patches_of(&mut self, k: VertexKey) -> Vec<u32> {
        if is_station(k) {
            let band = self.band;
            let own = band.patches_of(k);
            if !own.is_empty() {
                return own.to_vec();
            }
            // A station nearest no band patch is still owned by the patch under it.
            let at = self.band.station(k).map(|s| patch_of(s.position));
            return at
                .and_then(|p| self.grid.try_index(p))
                .map(|i| vec![i as u32])
                .unwrap_or_default();
        }
        if !is_group(k) {
            return vec![key_index(k) as u32];
        }
        let mut out: Vec<u32> = self
            .members_of(k)
            .iter()
            .flat_map(|c| [*c, *c + IVec2::X, *c + IVec2::Y, *c + IVec2::ONE])
            .map(|q| self.grid.index(q) as u32)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    fn position(&mut self, k: VertexKey) -> Vec2 {
        let m = METRES_PER_PATCH;
        if is_station(k) {
            return self.band.station(k).map_or(Vec2::ZERO, |s| s.position);
        }
        if !is_group(k) {
            return (self.grid.position(key_index(k)).as_vec2() + 0.5) * m;
        }
        let members = self.members_of(k);
        let sum: Vec2 = members.iter().map(|c| c.as_vec2() + 1.0).sum();
        sum / members.len() as f32 * m
    }

    fn class(&mut self, k: VertexKey) -> RoadClass {
        if is_station(k) {
            return RoadClass::Primary;
        }
        self.patches_of(k)
            .iter()
            .map(|i| self.grid.road[*i as usize])
            .max_by_key(|c| *c as u8)
            .unwrap_or_default()
    }

    /// The vertices joined to `k`, sorted.
    fn neighbours(&mut self, k: VertexKey) -> &[VertexKey] {
        if !self.neighbours.contains_key(&k) {
            let list = self.compute_neighbours(k);
            self.neighbours.insert(k, list);
        }
        &self.neighbours[&k]
    }

    fn compute_neighbours(&mut self, k: VertexKey) -> Vec<VertexKey> {
        let mut out = Vec::new();
        if is_station(k) {
            let band = self.band;
            out.extend(band.along(k));
            for &b in band.patches_of(k) {
                let b = self.grid.position(b as usize);
                for d in ORTHOGONAL {
                    let t = b + d;
                    if !self.road(t) {
                        continue;
                    }
                    if self.thick(t) {
                        out.push(group_key(self.attach(t, b)));
                    } else if self.link_station(t) == Some(k) {
                        out.push(thin_key(self.grid.index(t)));
                    }
                }
            }
        } else if !is_group(k) {
            let p = self.grid.position(key_index(k));
            if let Some(s) = self.link_station(p) {
                out.push(s);
            }
            for d in ORTHOGONAL {
                let q = p + d;
                if !self.road(q) {
                    continue;
                }
                if self.thick(q) {
                    out.push(group_key(self.attach(q, p)));
                } else {
                    out.push(thin_key(self.grid.index(q)));
                }
            }
        } else {
            let me = key_index(k);
            for c in self.members_of(k) {
                for l in self.square_links(c) {
                    let g = self.group(l);
                    if g != me {
                        out.push(group_key(g));
                    }
                }
                for q in [c, c + IVec2::X, c + IVec2::Y, c + IVec2::ONE] {
                    for d in ORTHOGONAL {
                        let t = q + d;
                        if self.road(t) && !self.thick(t) && self.attach(q, t) == me {
                            out.push(thin_key(self.grid.index(t)));
                        }
                        if let Some(st) = self.band_station(t)
                            && self.attach(q, t) == me
                        {
                            out.push(st);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Whether vertex `k` is a node: other than two neighbours, or a change
    /// of road class to a neighbour.
    fn is_node(&mut self, k: VertexKey) -> bool {
        let neighbours = self.neighbours(k).to_vec();
        if neighbours.len() != 2 {
            return true;
        }
        let own = self.class(k);
        neighbours.iter().any(|n| self.class(*n) != own)
    }

    /// The neighbour of two-neighbour vertex `k` that is not `prev`.
    fn other_neighbour(&mut self, k: VertexKey, prev: VertexKey) -> VertexKey {
        let n = self.neighbours(k);
        if n[0] == prev { n[1] } else { n[0] }
    }
}

/// Applies the road changes noted since the last tick to the street graph.
pub fn update_street_graph(
    mut grid: ResMut<PatchGrid>,
    network: Res<PrimaryNetwork>,
    mut graph: ResMut<StreetGraph>,
) {
    let changed = std::mem::take(&mut grid.street_changes);
    graph.update_with(&grid, &network, &changed);
    for c in graph.take_changed_chunks() {
        grid.mark_dirty_chunk(c);
    }
}

/// Brings `world`'s street graph up to date (creating it if missing), for
/// readers outside the tick: metrics, tests, the view.
pub fn refresh(world: &mut World) {
    if !world.contains_resource::<PrimaryNetwork>() {
        world.init_resource::<PrimaryNetwork>();
    }
    if !world.contains_resource::<StreetGraph>() {
        let graph = StreetGraph::build_with(
            world.resource::<PatchGrid>(),
            world.resource::<PrimaryNetwork>(),
        );
        world.resource_mut::<PatchGrid>().street_changes.clear();
        world.insert_resource(graph);
        return;
    }
    world.resource_scope(|world, mut graph: Mut<StreetGraph>| {
        world.resource_scope(|world, network: Mut<PrimaryNetwork>| {
            let mut grid = world.resource_mut::<PatchGrid>();
            let changed = std::mem::take(&mut grid.street_changes);
            graph.update_with(&grid, &network, &changed);
            for c in graph.take_changed_chunks() {
                grid.mark_dirty_chunk(c);
            }
        });
    });
}
