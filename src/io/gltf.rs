//! glTF 2.0 binary export (`.glb`) of the city for Blender, Unreal, Godot
//! and previs tools, written from the same plain scene geometry the 3D view
//! builds from ([`crate::scene::geometry`]), never from render meshes.
//!
//! # Conventions
//!
//! Metres, Y up, no vertical exaggeration (the view draws heights 1.5
//! times taller; the export undoes it). x grows to the east and z to the
//! south (patch rows), so north is minus z, as the GeoJSON export's north
//! is plus latitude. The map's north-west corner at ground level is the
//! origin.
//!
//! # Structure
//!
//! One scene; a node `terrain` and a node `water` (the sea surface over the
//! whole map, as in the view); per 32x32-patch chunk, one node per kind
//! that the chunk holds, named `chunk_X_Y_roads_tertiary`,
//! `chunk_X_Y_roads_primary` and `chunk_X_Y_buildings_USE` for each land use
//! (`residential`, `commercial`, `industrial`, `park`, `civic`,
//! `cemetery`: parks and cemeteries are ground), `chunk_X_Y_bridges` (the
//! sides of bridge decks and ramps, and piers), and `chunk_X_Y_trees` (the
//! trees of parks, cemeteries and primaries' verges, merged). Roads are the
//! view's street ribbons, junctions and bridges on piers. One material per
//! kind (terrain, water, each road class, each land use, trees, bridges), shared by
//! every node of that kind;
//! colours come from the one palette, as vertex colours over a white base
//! (density shades the buildings). Meshes have positions, normals, vertex
//! colours and 32-bit indices.
//!
//! # Buildings as features
//!
//! Every building vertex carries a feature id (`_FEATURE_ID_0`, through
//! `EXT_mesh_features`) indexing one property table (`EXT_structural_metadata`)
//! with a row per building: `land_use` (an enum), `storeys`, `height_m`,
//! `density` and `built_tick`. Both extensions are listed in
//! `extensionsUsed`, never `extensionsRequired`, so a viewer that knows
//! neither still opens the file; one that knows them can pick, hide or
//! animate each building.

use std::path::Path;

use serde_json::{Value, json};

use crate::io::atomic::{WriteError, write_atomic};
use bevy::math::IVec2;

use crate::scene::geometry::{
    Detail, Look, METRES_PER_PATCH, MeshData, VERTICAL_EXAGGERATION, building_height, rect_parts,
    terrain_piece, world_height,
};
use crate::sim::grid::{CHUNK_SIDE, LandUse, PatchGrid, Plot};
use crate::sim::streets::StreetGraph;

/// The materials, in their index order.
const MATERIALS: [(&str, [f32; 4], f32); 12] = [
    ("terrain", [1.0, 1.0, 1.0, 1.0], 0.95),
    ("water", [0.13, 0.27, 0.55, 1.0], 0.1),
    ("road_tertiary", [1.0, 1.0, 1.0, 1.0], 0.9),
    ("road_primary", [1.0, 1.0, 1.0, 1.0], 0.9),
    ("building_residential", [1.0, 1.0, 1.0, 1.0], 0.8),
    ("building_commercial", [1.0, 1.0, 1.0, 1.0], 0.6),
    ("building_industrial", [1.0, 1.0, 1.0, 1.0], 0.7),
    ("ground_park", [1.0, 1.0, 1.0, 1.0], 0.95),
    ("building_civic", [1.0, 1.0, 1.0, 1.0], 0.7),
    ("ground_cemetery", [1.0, 1.0, 1.0, 1.0], 0.95),
    ("trees", [1.0, 1.0, 1.0, 1.0], 0.9),
    ("bridge", [1.0, 1.0, 1.0, 1.0], 0.85),
];

/// Counts of what a `.glb` holds, for reports and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GlbSummary {
    /// Nodes (each with one mesh).
    pub nodes: usize,
    /// Vertices over every mesh.
    pub vertices: usize,
    /// Triangles over every mesh.
    pub triangles: usize,
    /// Bytes of the whole file.
    pub bytes: usize,
}

/// One building's attributes, as both exports write them (a row of the
/// glTF property table, a GeoJSON feature's properties).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Building {
    /// The plot's land use (`LandUse as u8`).
    pub(crate) land_use: u8,
    /// Storeys: the plot's density (0 on open ground).
    pub(crate) storeys: u16,
    /// Height in metres as the view draws it, without exaggeration (0 on
    /// open ground).
    pub(crate) height_m: f32,
    /// The plot's density (its densest patch; 0 on open ground).
    pub(crate) density: u16,
    /// The tick the building was last built or raised.
    pub(crate) built_tick: u32,
    /// The tick the plot's first building went up.
    pub(crate) first_built_tick: u32,
    /// The tick of the last change of form (its age counts from here).
    pub(crate) rebuilt_tick: u32,
}

/// Builds the JSON and the binary buffer of a glTF scene, mesh by mesh.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    vertices: usize,
    triangles: usize,
    /// The property table's rows, in feature-id order.
    buildings: Vec<Building>,
    /// Feature id of each plot id already in the table.
    feature_of: std::collections::HashMap<u32, u32>,
}

impl Builder {
    /// Appends `bytes` as a buffer view (8-byte aligned, as property tables
    /// need) and returns its index; `target` 0 gives the view none.
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(8) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
        if target != 0 {
            view["target"] = json!(target);
        }
        self.views.push(view);
        self.views.len() - 1
    }

    fn accessor(&mut self, value: Value) -> usize {
        self.accessors.push(value);
        self.accessors.len() - 1
    }

    /// Adds `mesh` (scene units) as a node named `name` with `material`;
    /// with `features`, each vertex's building (by plot id, looked up in
    /// `table`) becomes its feature id.
    fn add(
        &mut self,
        name: &str,
        mesh: &MeshData,
        material: usize,
        features: Option<(&[u32], &dyn Fn(u32) -> Building)>,
    ) {
        if mesh.is_empty() {
            return;
        }
        // Scene units to metres: one unit is a patch across, and heights
        // lose the view's exaggeration; normals take the inverse transpose.
        let (sx, sy) = (METRES_PER_PATCH, METRES_PER_PATCH / VERTICAL_EXAGGERATION);
        let positions: Vec<[f32; 3]> = mesh
            .positions
            .iter()
            .map(|p| [p[0] * sx, p[1] * sy, p[2] * sx])
            .collect();
        let normals: Vec<[f32; 3]> = mesh
            .normals
            .iter()
            .map(|n| {
                let v = bevy::math::Vec3::new(n[0] / sx, n[1] / sy, n[2] / sx)
                    .normalize_or(bevy::math::Vec3::Y);
                v.to_array()
            })
            .collect();
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in &positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let floats = |v: &[[f32; 3]]| -> Vec<u8> {
            v.iter().flatten().flat_map(|f| f.to_le_bytes()).collect()
        };
        let colours: Vec<u8> = mesh
            .colors
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let indices: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let n = positions.len();
        let pv = self.view(&floats(&positions), 34962);
        let nv = self.view(&floats(&normals), 34962);
        let cv = self.view(&colours, 34962);
        let iv = self.view(&indices, 34963);
        let pa = self.accessor(json!({
            "bufferView": pv, "componentType": 5126, "count": n, "type": "VEC3",
            "min": lo, "max": hi
        }));
        let na = self.accessor(
            json!({ "bufferView": nv, "componentType": 5126, "count": n, "type": "VEC3" }),
        );
        let ca = self.accessor(
            json!({ "bufferView": cv, "componentType": 5126, "count": n, "type": "VEC4" }),
        );
        let ia = self.accessor(json!({
            "bufferView": iv, "componentType": 5125, "count": mesh.indices.len(), "type": "SCALAR"
        }));
        let mut primitive = json!({
            "attributes": { "POSITION": pa, "NORMAL": na, "COLOR_0": ca },
            "indices": ia,
            "material": material,
            "mode": 4
        });
        if let Some((plots, table)) = features {
            let mut ids: Vec<f32> = Vec::with_capacity(plots.len());
            let mut distinct = std::collections::BTreeSet::new();
            for &plot in plots {
                let id = match self.feature_of.get(&plot) {
                    Some(id) => *id,
                    None => {
                        let id = self.buildings.len() as u32;
                        self.buildings.push(table(plot));
                        self.feature_of.insert(plot, id);
                        id
                    }
                };
                distinct.insert(id);
                ids.push(id as f32);
            }
            let bytes: Vec<u8> = ids.iter().flat_map(|f| f.to_le_bytes()).collect();
            let fv = self.view(&bytes, 34962);
            let fa = self.accessor(json!({
                "bufferView": fv, "componentType": 5126, "count": ids.len(), "type": "SCALAR"
            }));
            primitive["attributes"]["_FEATURE_ID_0"] = json!(fa);
            primitive["extensions"] = json!({
                "EXT_mesh_features": {
                    "featureIds": [{
                        "featureCount": distinct.len(), "attribute": 0, "propertyTable": 0,
                        "label": "building"
                    }]
                }
            });
        }
        self.meshes
            .push(json!({ "name": name, "primitives": [primitive] }));
        self.nodes
            .push(json!({ "name": name, "mesh": self.meshes.len() - 1 }));
        self.vertices += n;
        self.triangles += mesh.triangles();
    }

    /// The `EXT_structural_metadata` of the buildings: the schema (a class
    /// `building` and the enum `landUse`) and one property table with a row
    /// per feature id; `None` without buildings.
    fn property_table(&mut self) -> Option<Value> {
        if self.buildings.is_empty() {
            return None;
        }
        let rows = self.buildings.clone();
        let column =
            |f: &dyn Fn(&Building) -> Vec<u8>| -> Vec<u8> { rows.iter().flat_map(f).collect() };
        let land_use = self.view(&column(&|b| vec![b.land_use]), 0);
        let storeys = self.view(&column(&|b| b.storeys.to_le_bytes().to_vec()), 0);
        let height = self.view(&column(&|b| b.height_m.to_le_bytes().to_vec()), 0);
        let density = self.view(&column(&|b| b.density.to_le_bytes().to_vec()), 0);
        let built = self.view(&column(&|b| b.built_tick.to_le_bytes().to_vec()), 0);
        let first = self.view(&column(&|b| b.first_built_tick.to_le_bytes().to_vec()), 0);
        let rebuilt = self.view(&column(&|b| b.rebuilt_tick.to_le_bytes().to_vec()), 0);
        Some(json!({
            "schema": {
                "id": "sprawl_city",
                "enums": {
                    "landUse": {
                        "valueType": "UINT8",
                        "values": LandUse::ALL[1..]
                            .iter()
                            .map(|k| json!({ "name": k.name(), "value": *k as u8 }))
                            .collect::<Vec<_>>()
                    }
                },
                "classes": {
                    "building": {
                        "description": "A building of the grown city, one plot (parks and cemeteries: a plot of open ground, no storeys).",
                        "properties": {
                            "land_use": { "type": "ENUM", "enumType": "landUse", "required": true },
                            "storeys": { "type": "SCALAR", "componentType": "UINT16", "required": true },
                            "height_m": { "type": "SCALAR", "componentType": "FLOAT32", "required": true },
                            "density": { "type": "SCALAR", "componentType": "UINT16", "required": true },
                            "built_tick": {
                                "type": "SCALAR", "componentType": "UINT32", "required": true,
                                "description": "The tick the building was last built or raised."
                            },
                            "first_built_tick": {
                                "type": "SCALAR", "componentType": "UINT32", "required": true,
                                "description": "The tick the plot's first building went up."
                            },
                            "rebuilt_tick": {
                                "type": "SCALAR", "componentType": "UINT32", "required": true,
                                "description": "The tick the building was last replaced by one of another form (its age counts from here; the first-built tick until then)."
                            }
                        }
                    }
                }
            },
            "propertyTables": [{
                "name": "buildings",
                "class": "building",
                "count": rows.len(),
                "properties": {
                    "land_use": { "values": land_use },
                    "storeys": { "values": storeys },
                    "height_m": { "values": height },
                    "density": { "values": density },
                    "built_tick": { "values": built },
                    "first_built_tick": { "values": first },
                    "rebuilt_tick": { "values": rebuilt }
                }
            }]
        }))
    }

    /// The `.glb` bytes: a 12-byte header, the JSON chunk, the BIN chunk.
    fn finish(mut self) -> (Vec<u8>, GlbSummary) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        // Only the materials some mesh uses, renumbered in their order.
        let mut used: Vec<usize> = self
            .meshes
            .iter()
            .filter_map(|m| m["primitives"][0]["material"].as_u64().map(|k| k as usize))
            .collect();
        used.sort_unstable();
        used.dedup();
        for m in &mut self.meshes {
            let old = m["primitives"][0]["material"].as_u64().unwrap_or(0) as usize;
            m["primitives"][0]["material"] = json!(used.binary_search(&old).unwrap_or(0));
        }
        let materials: Vec<Value> = used
            .iter()
            .map(|k| &MATERIALS[*k])
            .map(|(name, colour, rough)| {
                json!({
                    "name": name,
                    "pbrMetallicRoughness": {
                        "baseColorFactor": colour, "metallicFactor": 0.0, "roughnessFactor": rough
                    },
                    "doubleSided": false
                })
            })
            .collect();
        let nodes = self.nodes.len();
        let metadata = self.property_table();
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": concat!("Sprawl ", env!("CARGO_PKG_VERSION")) },
            "scene": 0,
            "scenes": [{ "name": "city", "nodes": (0..nodes).collect::<Vec<_>>() }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{ "byteLength": self.bin.len() }],
        });
        if let Some(metadata) = metadata {
            // Listed as used, never required, so every viewer opens the file.
            doc["extensionsUsed"] = json!(["EXT_mesh_features", "EXT_structural_metadata"]);
            doc["extensions"] = json!({ "EXT_structural_metadata": metadata });
            doc["buffers"][0]["byteLength"] = json!(self.bin.len());
        }
        if nodes == 0 {
            // An empty scene still validates: no meshes, no buffer.
            let obj = doc.as_object_mut().expect("an object");
            for key in ["meshes", "accessors", "bufferViews", "buffers", "materials"] {
                obj.remove(key);
            }
            obj.insert("scenes".into(), json!([{ "name": "city" }]));
            obj.remove("nodes");
        }
        let mut json_bytes = serde_json::to_vec(&doc).expect("glTF JSON serialises");
        while !json_bytes.len().is_multiple_of(4) {
            json_bytes.push(b' ');
        }
        let with_bin = nodes > 0;
        let total = 12 + 8 + json_bytes.len() + if with_bin { 8 + self.bin.len() } else { 0 };
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        if with_bin {
            out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
            out.extend_from_slice(b"BIN\0");
            out.extend_from_slice(&self.bin);
        }
        let summary = GlbSummary {
            nodes,
            vertices: self.vertices,
            triangles: self.triangles,
            bytes: out.len(),
        };
        (out, summary)
    }
}

/// The water surface over the patches from `lo` to `hi` at `water_level`
/// metres, as the view draws it over the whole map.
fn water_surface(lo: IVec2, hi: IVec2, water_level: f32) -> MeshData {
    let y = world_height(water_level);
    let (x0, z0, x1, z1) = (lo.x as f32, lo.y as f32, hi.x as f32, hi.y as f32);
    MeshData {
        positions: vec![[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]],
        normals: vec![[0.0, 1.0, 0.0]; 4],
        colors: vec![[1.0, 1.0, 1.0, 1.0]; 4],
        indices: vec![0, 2, 1, 0, 3, 2],
    }
}

/// The property-table row of the building on plot `plot_id`.
fn building_of(grid: &PatchGrid, plot_id: u32) -> Building {
    building_on(grid, &grid.plots[plot_id as usize - 1])
}

/// The attributes of the building on `plot`.
pub(crate) fn building_on(grid: &PatchGrid, plot: &Plot) -> Building {
    let (mut density, mut built) = (0u16, 0u32);
    for q in plot.patches() {
        let i = grid.index(q);
        density = density.max(grid.density[i]);
        built = built.max(grid.tick_built[i]);
    }
    if plot.land_use.is_open() {
        density = 0;
    }
    Building {
        land_use: plot.land_use as u8,
        storeys: density,
        height_m: if density == 0 {
            0.0
        } else {
            building_height(density) / VERTICAL_EXAGGERATION * METRES_PER_PATCH
        },
        density,
        built_tick: built,
        first_built_tick: plot.built,
        rebuilt_tick: plot.rebuilt,
    }
}

/// The terrain step (patch corners between vertices) of a chunk this many
/// chunks (Chebyshev) from the nearest chunk with a road or a building: full
/// detail on and next to the city, coarser with distance.
pub fn terrain_step(chunks_from_city: u32) -> u32 {
    match chunks_from_city {
        0..=1 => 1,
        2..=3 => 2,
        4..=6 => 4,
        _ => 8,
    }
}

/// The terrain of `rect`, chunk by chunk, each at the step its distance from
/// the city gives ([`terrain_step`]), with skirts where steps meet.
pub fn decimated_terrain(grid: &PatchGrid, rect: Rect, relief: f32, water_level: f32) -> MeshData {
    let (cw, ch) = grid.chunk_counts();
    let side = CHUNK_SIDE as i32;
    let mut developed = vec![false; (cw * ch) as usize];
    for i in 0..grid.len() {
        if grid.is_road(i) || grid.land_use[i] != LandUse::Empty {
            let p = grid.position(i);
            developed[(p.y / side) as usize * cw as usize + (p.x / side) as usize] = true;
        }
    }
    let city: Vec<(i32, i32)> = (0..ch as i32)
        .flat_map(|cy| (0..cw as i32).map(move |cx| (cx, cy)))
        .filter(|(cx, cy)| developed[*cy as usize * cw as usize + *cx as usize])
        .collect();
    let mut mesh = MeshData::default();
    for cy in 0..ch as i32 {
        for cx in 0..cw as i32 {
            let o = IVec2::new(cx * side, cy * side);
            let (c_lo, c_hi) = (o.max(rect.0), (o + side).min(rect.1));
            if c_lo.x >= c_hi.x || c_lo.y >= c_hi.y {
                continue;
            }
            let from_city = city
                .iter()
                .map(|(x, y)| (x - cx).abs().max((y - cy).abs()) as u32)
                .min()
                .unwrap_or(u32::MAX);
            let step = terrain_step(from_city);
            mesh.append(&terrain_piece(grid, c_lo, c_hi, relief, water_level, step));
        }
    }
    mesh
}

/// The part of the map from `lo` to `hi` (patches, exclusive): the whole
/// map, a `--region`, or one chunk of `--per-chunk`.
pub type Rect = (IVec2, IVec2);

/// The whole map as a [`Rect`].
pub fn whole_map(grid: &PatchGrid) -> Rect {
    (
        IVec2::ZERO,
        IVec2::new(grid.width() as i32, grid.height() as i32),
    )
}

/// The city as `.glb` bytes (see the module docs), with what it holds.
pub fn city_glb(
    grid: &PatchGrid,
    graph: &StreetGraph,
    relief: f32,
    look: Look,
) -> (Vec<u8>, GlbSummary) {
    rect_glb(grid, graph, whole_map(grid), relief, look)
}

/// The part `rect` of the city as `.glb` bytes: its terrain and water, the
/// street ribbons whose edge's first node lies on it (whole, as the view's
/// chunks own them, so a ribbon may run past the rect and one that enters
/// it from a node outside is in that node's piece), the junctions, trees
/// and buildings (by their plot's lowest corner) of its patches, in the
/// whole map's frame (so the pieces of a map fit together as they lie).
pub fn rect_glb(
    grid: &PatchGrid,
    graph: &StreetGraph,
    rect: Rect,
    relief: f32,
    look: Look,
) -> (Vec<u8>, GlbSummary) {
    let water_level = look.water_level;
    let (lo, hi) = rect;
    let mut b = Builder::default();
    b.add(
        "terrain",
        &decimated_terrain(grid, rect, relief, water_level),
        0,
        None,
    );
    // The sea plane where there is sea, and lakes at their own surfaces.
    let mut water = if grid.has_sea(water_level) {
        water_surface(lo, hi, water_level)
    } else {
        MeshData::default()
    };
    water.append(&crate::scene::geometry::lake_mesh(
        grid,
        lo,
        hi,
        water_level,
    ));
    b.add("water", &water, 1, None);
    let table = |plot_id: u32| building_of(grid, plot_id);
    let (cw, ch) = grid.chunk_counts();
    let side = CHUNK_SIDE as i32;
    for cy in 0..ch as i32 {
        for cx in 0..cw as i32 {
            let c_lo = IVec2::new(cx * side, cy * side).max(lo);
            let c_hi = (IVec2::new(cx * side, cy * side) + side).min(hi);
            if c_lo.x >= c_hi.x || c_lo.y >= c_hi.y {
                continue;
            }
            let parts = rect_parts(grid, graph, c_lo, c_hi, look.at(Detail::Near));
            b.add(
                &format!("chunk_{cx}_{cy}_roads_tertiary"),
                &parts.roads[0],
                2,
                None,
            );
            b.add(
                &format!("chunk_{cx}_{cy}_roads_primary"),
                &parts.roads[1],
                3,
                None,
            );
            for (k, kind) in LandUse::ALL[1..].iter().map(|u| u.name()).enumerate() {
                b.add(
                    &format!("chunk_{cx}_{cy}_buildings_{kind}"),
                    &parts.buildings[k],
                    4 + k,
                    Some((&parts.building_plots[k], &table)),
                );
            }
            b.add(
                &format!("chunk_{cx}_{cy}_bridges"),
                &parts.bridges,
                4 + LandUse::ALL.len(),
                None,
            );
            let trees = crate::scene::streets::trees(grid, graph, c_lo, c_hi);
            b.add(
                &format!("chunk_{cx}_{cy}_trees"),
                &crate::scene::streets::trees_mesh(&trees),
                4 + LandUse::ALL.len() - 1,
                None,
            );
        }
    }
    b.finish()
}

/// One file of a `--per-chunk` export.
#[derive(Clone, Debug)]
pub struct ChunkFile {
    /// Chunk column and row.
    pub chunk: (u32, u32),
    /// The patches it covers.
    pub rect: Rect,
    /// The `.glb` bytes.
    pub bytes: Vec<u8>,
    /// What it holds.
    pub summary: GlbSummary,
}

/// One `.glb` per chunk of `rect` (each chunk cut to it), in the map's frame.
pub fn chunk_glbs(
    grid: &PatchGrid,
    graph: &StreetGraph,
    rect: Rect,
    relief: f32,
    look: Look,
    mut progress: impl FnMut(usize, usize),
) -> Vec<ChunkFile> {
    let (cw, ch) = grid.chunk_counts();
    let side = CHUNK_SIDE as i32;
    let chunks: Vec<((u32, u32), Rect)> = (0..ch)
        .flat_map(|cy| (0..cw).map(move |cx| (cx, cy)))
        .filter_map(|(cx, cy)| {
            let o = IVec2::new(cx as i32 * side, cy as i32 * side);
            let (c_lo, c_hi) = (o.max(rect.0), (o + side).min(rect.1));
            (c_lo.x < c_hi.x && c_lo.y < c_hi.y).then_some(((cx, cy), (c_lo, c_hi)))
        })
        .collect();
    let total = chunks.len();
    chunks
        .into_iter()
        .enumerate()
        .map(|(k, (chunk, r))| {
            progress(k + 1, total);
            let (bytes, summary) = rect_glb(grid, graph, r, relief, look);
            ChunkFile {
                chunk,
                rect: r,
                bytes,
                summary,
            }
        })
        .collect()
}

/// Writes the city's `.glb` to `path` (a temporary file renamed into place).
pub fn write_glb(
    path: &Path,
    grid: &PatchGrid,
    graph: &StreetGraph,
    relief: f32,
    look: Look,
) -> Result<GlbSummary, WriteError> {
    write_rect_glb(path, grid, graph, whole_map(grid), relief, look)
}

/// Writes the part `rect` of the city's `.glb` to `path` (see [`rect_glb`]).
pub fn write_rect_glb(
    path: &Path,
    grid: &PatchGrid,
    graph: &StreetGraph,
    rect: Rect,
    relief: f32,
    look: Look,
) -> Result<GlbSummary, WriteError> {
    let (bytes, summary) = rect_glb(grid, graph, rect, relief, look);
    write_atomic(path, &bytes)?;
    Ok(summary)
}
