//! GeoJSON export (RFC 7946): the city as a FeatureCollection that GIS
//! tools (QGIS, geopandas, Mapbox) open as they are.
//!
//! # Features
//!
//! * every standing plot as a `Polygon`, its lot's outline (`kind:
//!   "building"`, its `use`, `density`, `storeys`, `height_m`, `built_tick`,
//!   `first_built_tick`, `rebuilt_tick`, `lot`, `area_m2`, `patches`; open
//!   ground, parks and cemeteries, has no storeys and no height), the same
//!   attributes as the glTF's property table;
//! * every street-graph edge as a `LineString` (`kind: "street"`, `class`,
//!   `width_m`, `length_m`);
//! * every body of water as a `Polygon` with its islands as holes
//!   (`kind: "water"`, `area_m2`).
//!
//! # Axes and units
//!
//! The model's patch rows grow to the south (row 0 is the map's northern
//! edge, as in `map.png`); x grows to the east. The export puts the map's
//! south-west corner at `origin` (longitude, latitude in degrees, WGS84) and
//! projects metres east and north of it onto the sphere by a local
//! tangent plane (an equirectangular projection about the origin, radius
//! [`EARTH_RADIUS_M`]); over a map of a few kilometres its distances are
//! true to well under 0.1 %. In glTF (Y up), north is minus z. With
//! `local_metres` the coordinates are metres east and north of the
//! south-west corner instead: not standard GeoJSON (RFC 7946 wants WGS84),
//! for tools that take a local projected frame.
//!
//! Exterior rings run counter-clockwise and holes clockwise, as RFC 7946
//! asks, in the output frame (north up).

use std::collections::BTreeMap;
use std::path::Path;

use bevy::math::{IVec2, Vec2};
use serde_json::{Value, json};

use crate::io::atomic::{WriteError, write_atomic};
use crate::io::gltf::building_on;
use crate::sim::grid::{LandUse, PatchGrid, RoadClass};
use crate::sim::lots::ring_area;
use crate::sim::streets::StreetGraph;
use crate::sim::units::{METRES_PER_PATCH, square_metres};

/// Mean Earth radius (IUGG), metres: the sphere the export projects onto.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Where the map's south-west corner lies when no `--origin` is given:
/// longitude 0, latitude 0 ("null island"), so an unplaced city is obvious
/// in any GIS and still exact in distances.
pub const DEFAULT_ORIGIN: (f64, f64) = (0.0, 0.0);

/// How the export places the city.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Longitude and latitude (degrees, WGS84) of the map's south-west corner.
    pub origin: (f64, f64),
    /// Write metres east and north of the south-west corner instead of degrees.
    pub local_metres: bool,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            origin: DEFAULT_ORIGIN,
            local_metres: false,
        }
    }
}

impl Placement {
    /// The output coordinates of a point `east`, `north` metres from the
    /// south-west corner, rounded to 8 decimals of a degree (about 1 mm) or
    /// to the millimetre.
    pub fn place(&self, east: f64, north: f64) -> [f64; 2] {
        let round = |v: f64, k: f64| (v * k).round() / k;
        if self.local_metres {
            return [round(east, 1e3), round(north, 1e3)];
        }
        let (lon0, lat0) = self.origin;
        let per_degree = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        let lat = lat0 + north / per_degree;
        let lon = lon0 + east / (per_degree * lat0.to_radians().cos());
        [round(lon, 1e8), round(lat, 1e8)]
    }
}

/// Metres east and north of the south-west corner of a point given in the
/// model's metres (x east, y south from the north-west corner).
fn east_north(grid: &PatchGrid, m: Vec2) -> (f64, f64) {
    let height = grid.height() as f64 * METRES_PER_PATCH as f64;
    (m.x as f64, height - m.y as f64)
}

/// Metres east and north of the south-west corner of patch corner `c`.
fn corner(grid: &PatchGrid, c: IVec2) -> (f64, f64) {
    east_north(grid, c.as_vec2() * METRES_PER_PATCH)
}

fn signed_area(ring: &[[f64; 2]]) -> f64 {
    ring.windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
        / 2.0
}

/// `ring` closed and wound counter-clockwise (`ccw`) or clockwise.
fn wound(mut ring: Vec<[f64; 2]>, ccw: bool) -> Vec<[f64; 2]> {
    if ring.first() != ring.last() {
        ring.push(ring[0]);
    }
    if (signed_area(&ring) > 0.0) != ccw {
        ring.reverse();
    }
    ring
}

/// The name of a land use in the export.
fn use_name(kind: LandUse) -> &'static str {
    kind.name()
}

/// Width (m) a road class is exported with: the raster's, one patch for a
/// street and two for a primary.
pub fn road_width_m(class: RoadClass) -> f64 {
    match class {
        RoadClass::Primary => 2.0 * METRES_PER_PATCH as f64,
        _ => METRES_PER_PATCH as f64,
    }
}

/// The city as a GeoJSON FeatureCollection.
pub fn city_geojson(grid: &PatchGrid, graph: &StreetGraph, place: &Placement) -> Value {
    let whole = crate::io::gltf::whole_map(grid);
    rect_geojson(grid, graph, place, whole)
}

/// The part of the city from `lo` to `hi` (patches, exclusive) as GeoJSON:
/// the buildings whose plot's lowest corner lies there, the streets with a
/// point there, and the water there (outlined at the region's edge), in the
/// whole map's frame.
pub fn rect_geojson(
    grid: &PatchGrid,
    graph: &StreetGraph,
    place: &Placement,
    (lo_r, hi_r): (IVec2, IVec2),
) -> Value {
    let inside = |p: IVec2| p.x >= lo_r.x && p.y >= lo_r.y && p.x < hi_r.x && p.y < hi_r.y;
    let mut features = Vec::new();
    for plot in grid
        .plots
        .iter()
        .filter(|p| p.land_use != LandUse::Empty && inside(p.first_patch()))
    {
        let b = building_on(grid, plot);
        // The plot's outline along patch edges: its outer ring, then any
        // holes (a lot follows the patch raster).
        let mut rings: Vec<(bool, Vec<[f64; 2]>)> = plot
            .shape()
            .rings(1.0)
            .iter()
            .map(|r| {
                let outer = ring_area(r) > 0.0;
                let ring: Vec<[f64; 2]> = r
                    .iter()
                    .map(|c| {
                        let (e, n) = corner(grid, c.round().as_ivec2());
                        place.place(e, n)
                    })
                    .collect();
                (outer, wound(ring, outer))
            })
            .collect();
        // The outer ring first, then the holes.
        rings.sort_by_key(|(outer, _)| !outer);
        let rings: Vec<Vec<[f64; 2]>> = rings.into_iter().map(|(_, r)| r).collect();
        features.push(json!({
            "type": "Feature",
            "geometry": { "type": "Polygon", "coordinates": rings },
            "properties": {
                "kind": "building",
                "lot": plot.lot,
                "first_built_tick": b.first_built_tick,
                "rebuilt_tick": b.rebuilt_tick,
                "area_m2": square_metres(plot.area() as f64),
                "use": use_name(plot.land_use),
                "density": b.density,
                "storeys": b.storeys,
                "height_m": (b.height_m as f64 * 100.0).round() / 100.0,
                "built_tick": b.built_tick,
                "patches": plot.area(),
            }
        }));
    }
    for edge in graph.edges_in_order() {
        if !edge
            .points
            .iter()
            .any(|m| inside((*m / METRES_PER_PATCH).floor().as_ivec2()))
        {
            continue;
        }
        let line: Vec<[f64; 2]> = edge
            .points
            .iter()
            .map(|m| {
                let (e, n) = east_north(grid, *m);
                place.place(e, n)
            })
            .collect();
        features.push(json!({
            "type": "Feature",
            "geometry": { "type": "LineString", "coordinates": line },
            "properties": {
                "kind": "street",
                "class": match edge.class { RoadClass::Primary => "primary", _ => "tertiary" },
                "width_m": road_width_m(edge.class),
                "length_m": (edge.length as f64 * 100.0).round() / 100.0,
            }
        }));
    }
    for (outer, holes, area) in water_polygons_in(grid, (lo_r, hi_r)) {
        let ring = |r: &[IVec2], ccw: bool| {
            wound(
                r.iter()
                    .map(|c| {
                        let (e, n) = corner(grid, *c);
                        place.place(e, n)
                    })
                    .collect(),
                ccw,
            )
        };
        let mut rings = vec![ring(&outer, true)];
        rings.extend(holes.iter().map(|h| ring(h, false)));
        features.push(json!({
            "type": "Feature",
            "geometry": { "type": "Polygon", "coordinates": rings },
            "properties": { "kind": "water", "area_m2": area }
        }));
    }
    json!({
        "type": "FeatureCollection",
        "features": features,
    })
}

/// Writes the city's GeoJSON to `path` (a temporary file renamed into place).
pub fn write_geojson(
    path: &Path,
    grid: &PatchGrid,
    graph: &StreetGraph,
    place: &Placement,
) -> Result<(), WriteError> {
    let whole = crate::io::gltf::whole_map(grid);
    write_rect_geojson(path, grid, graph, place, whole)
}

/// Writes the part `rect` of the city's GeoJSON to `path` (see [`rect_geojson`]).
pub fn write_rect_geojson(
    path: &Path,
    grid: &PatchGrid,
    graph: &StreetGraph,
    place: &Placement,
    rect: (IVec2, IVec2),
) -> Result<(), WriteError> {
    let mut text =
        serde_json::to_string(&rect_geojson(grid, graph, place, rect)).expect("GeoJSON serialises");
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// The water of the map as polygons: per 4-connected body of water, its
/// outline and its islands' outlines (holes), as rings of patch corners
/// (the model's coordinates, rows growing south), and its area in m².
/// Straight runs keep only their end corners.
pub fn water_polygons(grid: &PatchGrid) -> Vec<(Vec<IVec2>, Vec<Vec<IVec2>>, f64)> {
    let whole = crate::io::gltf::whole_map(grid);
    water_polygons_in(grid, whole)
}

/// [`water_polygons`] of the patches from `lo` to `hi` (exclusive) only.
pub fn water_polygons_in(
    grid: &PatchGrid,
    (lo, hi): (IVec2, IVec2),
) -> Vec<(Vec<IVec2>, Vec<Vec<IVec2>>, f64)> {
    let inside = |p: IVec2| p.x >= lo.x && p.y >= lo.y && p.x < hi.x && p.y < hi.y;
    let water = |p: IVec2| inside(p) && grid.try_index(p).is_some_and(|i| grid.water[i]);
    // Directed boundary edges with water on their right in the model's
    // frame (rows growing south), which is water on the left once north is
    // up: from corner a to corner b, keyed by their start.
    let mut next: BTreeMap<(i32, i32), Vec<(i32, i32)>> = BTreeMap::new();
    let mut edges = 0usize;
    for i in 0..grid.len() {
        let p = grid.position(i);
        if !water(p) {
            continue;
        }
        let (x, y) = (p.x, p.y);
        // Corners: (x, y) top-left .. (x+1, y+1) bottom-right (y south).
        let sides = [
            (IVec2::NEG_Y, (x, y), (x + 1, y)),
            (IVec2::X, (x + 1, y), (x + 1, y + 1)),
            (IVec2::Y, (x + 1, y + 1), (x, y + 1)),
            (IVec2::NEG_X, (x, y + 1), (x, y)),
        ];
        for (d, a, b) in sides {
            if !water(p + d) {
                next.entry(a).or_default().push(b);
                edges += 1;
            }
        }
    }
    // Follow the edges into loops; where two loops touch at a corner, turn
    // so that bodies of water touching only diagonally stay apart.
    let mut loops: Vec<Vec<IVec2>> = Vec::new();
    let mut used = 0usize;
    while used < edges {
        let Some((&start, _)) = next.iter().find(|(_, v)| !v.is_empty()) else {
            break;
        };
        let mut ring = vec![IVec2::new(start.0, start.1)];
        let mut at = start;
        let mut came: Option<(i32, i32)> = None;
        loop {
            let outs = next.get_mut(&at).expect("an edge leaves every loop corner");
            let pick = if outs.len() == 1 {
                0
            } else {
                // The outgoing edge that turns right of the way in (water
                // on the right): keeps to one patch's corner.
                let (dx, dy) = came.map_or((1, 0), |c| (at.0 - c.0, at.1 - c.1));
                outs.iter()
                    .position(|o| {
                        let (ex, ey) = (o.0 - at.0, o.1 - at.1);
                        dx * ey - dy * ex > 0
                    })
                    .unwrap_or(0)
            };
            let to = outs.swap_remove(pick);
            used += 1;
            came = Some(at);
            at = to;
            if at == start {
                break;
            }
            ring.push(IVec2::new(at.0, at.1));
        }
        loops.push(simplify_ring(ring));
    }
    // Outer rings run one way, holes the other (area in the model frame).
    let area = |r: &[IVec2]| {
        let n = r.len();
        (0..n)
            .map(|k| {
                let (a, b) = (r[k], r[(k + 1) % n]);
                (a.x as i64 * b.y as i64 - b.x as i64 * a.y as i64) as f64
            })
            .sum::<f64>()
            / 2.0
    };
    let (mut outers, mut holes): (Vec<(Vec<IVec2>, f64)>, Vec<Vec<IVec2>>) =
        (Vec::new(), Vec::new());
    for r in loops {
        let a = area(&r);
        if a > 0.0 {
            outers.push((r, a));
        } else {
            holes.push(r);
        }
    }
    let mut polygons: Vec<(Vec<IVec2>, Vec<Vec<IVec2>>, f64)> = outers
        .into_iter()
        .map(|(r, a)| (r, Vec::new(), a))
        .collect();
    for h in holes {
        // The smallest outer ring around the hole's first corner's patch.
        let probe = h[0].as_vec2() + Vec2::new(0.5, 0.5);
        let owner = polygons
            .iter()
            .enumerate()
            .filter(|(_, (r, _, _))| {
                contains(r, probe) || contains(r, h[0].as_vec2() - Vec2::splat(0.5))
            })
            .min_by(|a, b| a.1.2.total_cmp(&b.1.2))
            .map(|(k, _)| k);
        if let Some(k) = owner {
            let hole_area = -area(&h);
            polygons[k].2 -= hole_area;
            polygons[k].1.push(h);
        }
    }
    let patch = (METRES_PER_PATCH as f64) * (METRES_PER_PATCH as f64);
    polygons
        .into_iter()
        .map(|(r, hs, a)| (r, hs, a * patch))
        .collect()
}

/// Drops the corners in the middle of straight runs.
fn simplify_ring(ring: Vec<IVec2>) -> Vec<IVec2> {
    let n = ring.len();
    if n < 4 {
        return ring;
    }
    (0..n)
        .filter(|&k| {
            let (a, b, c) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
            let (u, v) = (b - a, c - b);
            u.x * v.y - u.y * v.x != 0
        })
        .map(|k| ring[k])
        .collect()
}

/// Whether `p` lies inside the ring (even-odd rule).
fn contains(ring: &[IVec2], p: Vec2) -> bool {
    let n = ring.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (ring[k].as_vec2(), ring[(k + 1) % n].as_vec2());
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}
