//! The GeoJSON export, read back as a GIS would (the `geojson` crate):
//! counts, properties, closed rings wound as RFC 7946 asks, and the axes.

use std::process::Command;

use bevy::math::IVec2;
use geojson::{GeoJson, Value as Geometry};
use serde_json::Value;
use sprawl::io::geojson::{Placement, city_geojson, water_polygons};
use sprawl::sim::grid::{LandUse, PatchGrid};
use sprawl::sim::streets::StreetGraph;

fn signed_area(ring: &[Vec<f64>]) -> f64 {
    ring.windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
        / 2.0
}

/// Parses the export back and checks every ring; returns (buildings, streets, water polygons, water area m², holes).
fn read_back(text: &str) -> (usize, usize, usize, f64, usize, Vec<geojson::Feature>) {
    let parsed: GeoJson = text.parse().expect("valid GeoJSON");
    let GeoJson::FeatureCollection(fc) = parsed else {
        panic!("a FeatureCollection");
    };
    let (mut b, mut s, mut w, mut area, mut holes) = (0, 0, 0, 0.0, 0);
    for f in &fc.features {
        let kind = f
            .property("kind")
            .and_then(|k| k.as_str())
            .expect("a kind")
            .to_string();
        match (
            kind.as_str(),
            &f.geometry.as_ref().expect("a geometry").value,
        ) {
            ("building" | "water", Geometry::Polygon(rings)) => {
                for (k, ring) in rings.iter().enumerate() {
                    assert!(ring.len() >= 4, "a ring of at least 3 corners, closed");
                    assert_eq!(ring.first(), ring.last(), "closed");
                    let a = signed_area(ring);
                    if k == 0 {
                        assert!(a > 0.0, "exterior counter-clockwise: {a}");
                    } else {
                        assert!(a < 0.0, "holes clockwise: {a}");
                    }
                }
                if kind == "building" {
                    b += 1;
                    for p in [
                        "use",
                        "density",
                        "storeys",
                        "height_m",
                        "built_tick",
                        "first_built_tick",
                        "rebuilt_tick",
                        "lot",
                        "area_m2",
                        "patches",
                    ] {
                        assert!(f.property(p).is_some(), "building {p}");
                    }
                } else {
                    w += 1;
                    holes += rings.len() - 1;
                    area += f.property("area_m2").and_then(|a| a.as_f64()).unwrap();
                }
            }
            ("street", Geometry::LineString(line)) => {
                assert!(line.len() >= 2);
                for p in ["class", "width_m", "length_m"] {
                    assert!(f.property(p).is_some(), "street {p}");
                }
                s += 1;
            }
            (k, g) => panic!("unexpected {k} geometry {g:?}"),
        }
    }
    (b, s, w, area, holes, fc.features)
}

#[test]
fn a_grown_city_exports_every_building_street_and_body_of_water() {
    let city = crate::common::small_city();
    let graph = StreetGraph::build(&city.grid);
    let place = Placement {
        origin: (-3.7, 40.4),
        local_metres: false,
    };
    let text = city_geojson(&city.grid, &graph, &place).to_string();
    let (b, s, w, area, _, features) = read_back(&text);
    let plots = city
        .grid
        .plots
        .iter()
        .filter(|p| p.land_use != LandUse::Empty)
        .count();
    assert_eq!(b, plots);
    // Features come in plot order; each carries its plot's attributes.
    let standing: Vec<_> = city
        .grid
        .plots
        .iter()
        .filter(|p| p.land_use != LandUse::Empty)
        .collect();
    let buildings: Vec<_> = features
        .iter()
        .filter(|f| f.property("kind").and_then(|k| k.as_str()) == Some("building"))
        .collect();
    let mut rebuilt = 0;
    for (f, plot) in buildings.iter().zip(&standing) {
        let int = |k: &str| f.property(k).and_then(|v| v.as_u64()).unwrap();
        assert_eq!(int("lot"), plot.lot as u64);
        assert_eq!(int("patches"), plot.area() as u64);
        assert_eq!(int("first_built_tick"), plot.built as u64);
        assert_eq!(int("rebuilt_tick"), plot.rebuilt as u64);
        let density = plot
            .patches()
            .map(|q| city.grid.density[city.grid.index(q)])
            .max()
            .unwrap();
        let last = plot
            .patches()
            .map(|q| city.grid.tick_built[city.grid.index(q)])
            .max()
            .unwrap();
        assert_eq!(int("built_tick"), last as u64);
        let expected = if plot.land_use.is_open() { 0 } else { density };
        assert_eq!(int("storeys"), expected as u64);
        let height = f.property("height_m").and_then(|v| v.as_f64()).unwrap();
        assert_eq!(height == 0.0, expected == 0, "open ground has no height");
        rebuilt += usize::from(plot.rebuilt > plot.built);
    }
    assert!(rebuilt > 0, "some buildings of the test city were rebuilt");
    assert_eq!(s, graph.edge_count());
    let water = city.grid.water.iter().filter(|w| **w).count() as f64;
    assert!(w >= 1, "the test level has water");
    assert!(
        (area - water * 100.0).abs() < 1e-6,
        "{area} vs {water} patches"
    );
    // Every coordinate lies within the map's extent east and north of the origin.
    let (lon_span, lat_span) = (
        1280.0 / (111_195.0 * 40.4f64.to_radians().cos()),
        1280.0 / 111_195.0,
    );
    for f in &features {
        let coords: Vec<Vec<f64>> = match &f.geometry.as_ref().unwrap().value {
            Geometry::Polygon(r) => r.concat(),
            Geometry::LineString(l) => l.clone(),
            _ => vec![],
        };
        for c in coords {
            assert!(
                c[0] >= -3.7 - 1e-9 && c[0] <= -3.7 + lon_span + 1e-6,
                "{c:?}"
            );
            assert!(
                c[1] >= 40.4 - 1e-9 && c[1] <= 40.4 + lat_span + 1e-6,
                "{c:?}"
            );
        }
    }
    println!("exported {b} buildings, {s} streets, {w} bodies of water ({area} m²)");
}

#[test]
fn local_metres_put_the_south_west_corner_at_zero_and_north_up() {
    let mut grid = PatchGrid::new(20, 10);
    // A one-patch building in the top row (row 0 is the north edge).
    let id = grid.add_plot(sprawl::sim::grid::Plot::rect(
        IVec2::new(3, 0),
        IVec2::ONE,
        LandUse::Residential,
        0,
    ));
    let i = grid.index(IVec2::new(3, 0));
    grid.land_use[i] = LandUse::Residential;
    grid.density[i] = 2;
    grid.plot_id[i] = id;
    let place = Placement {
        origin: (0.0, 0.0),
        local_metres: true,
    };
    let text = city_geojson(&grid, &StreetGraph::build(&grid), &place).to_string();
    let (b, ..) = read_back(&text);
    assert_eq!(b, 1);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let ring = &v["features"][0]["geometry"]["coordinates"][0];
    let xs: Vec<f64> = (0..5).map(|k| ring[k][0].as_f64().unwrap()).collect();
    let ys: Vec<f64> = (0..5).map(|k| ring[k][1].as_f64().unwrap()).collect();
    assert_eq!(xs.iter().cloned().fold(f64::MAX, f64::min), 30.0);
    assert_eq!(xs.iter().cloned().fold(f64::MIN, f64::max), 40.0);
    // The top row spans 90 to 100 m north of the southern edge.
    assert_eq!(ys.iter().cloned().fold(f64::MAX, f64::min), 90.0);
    assert_eq!(ys.iter().cloned().fold(f64::MIN, f64::max), 100.0);
}

#[test]
fn water_outlines_keep_islands_as_holes_and_diagonal_ponds_apart() {
    let mut grid = PatchGrid::new(16, 16);
    let mut wet = |x: i32, y: i32| {
        let i = grid.index(IVec2::new(x, y));
        grid.water[i] = true;
    };
    // A 5x5 lake with a 1x1 island in its middle.
    for y in 2..7 {
        for x in 2..7 {
            if (x, y) != (4, 4) {
                wet(x, y);
            }
        }
    }
    // Two ponds touching only at a corner.
    wet(10, 10);
    wet(11, 11);
    let polygons = water_polygons(&grid);
    assert_eq!(polygons.len(), 3, "{polygons:?}");
    let lake = polygons.iter().find(|p| p.2 > 1000.0).expect("the lake");
    assert_eq!(lake.1.len(), 1, "one island");
    assert!((lake.2 - 24.0 * 100.0).abs() < 1e-9, "{}", lake.2);
    assert_eq!(
        lake.0.len(),
        4,
        "a square outline keeps its four corners: {:?}",
        lake.0
    );
    let text = city_geojson(&grid, &StreetGraph::build(&grid), &Placement::default()).to_string();
    let (_, _, w, area, holes, _) = read_back(&text);
    assert_eq!((w, holes), (3, 1));
    assert!((area - 2600.0).abs() < 1e-9);
}

#[test]
fn export_writes_from_the_command_line_and_refuses_bad_input_in_one_line() {
    let dir = std::env::temp_dir().join(format!("sprawl-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let level = dir.join("town.ron");
    std::fs::write(
        &level,
        "(size: (64, 64), city_seeds: [(32, 32)], terrain: Generated((water_level: 0.2)))",
    )
    .unwrap();
    let out = dir.join("town.geojson");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_sprawl"))
            .arg("export")
            .args(args)
            .output()
            .unwrap()
    };
    let l = level.to_str().unwrap();
    let ok = run(&[
        "--level",
        l,
        "--ticks",
        "300",
        "--origin",
        "13.4,52.5",
        "--geojson",
        out.to_str().unwrap(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let (b, s, ..) = read_back(&std::fs::read_to_string(&out).unwrap());
    assert!(b > 10 && s > 3, "{b} buildings, {s} streets");
    // The same city as glTF, from the saved world of a run.
    let glb = dir.join("town.glb");
    let ok = run(&[
        "--level",
        l,
        "--ticks",
        "300",
        "--gltf",
        glb.to_str().unwrap(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(String::from_utf8_lossy(&ok.stderr).contains("triangles"));
    assert!(validate(&glb).contains("0 errors, 0 warnings"));
    // Maps at a quarter and at 16 pixels a patch, by land use and by density.
    for (scale, colour, side) in [("1/4", "landuse", 16), ("16", "density", 1024)] {
        let png = dir.join(format!("map-{colour}.png"));
        let r = run(&[
            "--level",
            l,
            "--ticks",
            "100",
            "--map",
            png.to_str().unwrap(),
            "--scale",
            scale,
            "--map-colour",
            colour,
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let img = image::open(&png).unwrap();
        assert_eq!((img.width(), img.height()), (side, side));
    }
    // A region, and one file per chunk with an index, all in the map's frame.
    let saved = dir.join("saved");
    let r = Command::new(env!("CARGO_BIN_EXE_sprawl"))
        .args(["run", "--quiet", "--level", l, "--ticks", "300", "--out"])
        .arg(&saved)
        .output()
        .unwrap();
    assert!(r.status.success());
    let world = saved.join("world.ron");
    let w = world.to_str().unwrap();
    let part = dir.join("part.geojson");
    let r = run(&[
        "--load",
        w,
        "--region",
        "16,16,48,48",
        "--geojson",
        part.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (b_part, ..) = read_back(&std::fs::read_to_string(&part).unwrap());
    let all = dir.join("all.geojson");
    assert!(
        run(&["--load", w, "--geojson", all.to_str().unwrap()])
            .status
            .success()
    );
    let (b_all, ..) = read_back(&std::fs::read_to_string(&all).unwrap());
    assert!(
        b_part > 0 && b_part < b_all,
        "{b_part} of {b_all} buildings in the region"
    );
    let tiles = dir.join("tiles").join("town.glb");
    std::fs::create_dir_all(tiles.parent().unwrap()).unwrap();
    let r = run(&[
        "--load",
        w,
        "--gltf",
        tiles.to_str().unwrap(),
        "--per-chunk",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("tiles/town_index.json")).unwrap())
            .unwrap();
    let chunks = index["chunks"].as_array().unwrap();
    assert_eq!(chunks.len(), 4, "a 64x64 map is 2x2 chunks");
    let mut features = 0;
    for c in chunks {
        let file = dir.join("tiles").join(c["file"].as_str().unwrap());
        assert!(validate(&file).contains("0 errors, 0 warnings"));
        let doc = glb_json(&std::fs::read(&file).unwrap());
        features += doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0]["count"]
            .as_u64()
            .unwrap_or(0);
    }
    // The whole map's file holds every building the 3D view draws: all but
    // those the road buffer leaves no room for (GeoJSON keeps every lot).
    let whole = dir.join("whole.glb");
    let r = run(&["--load", w, "--gltf", whole.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let drawn = glb_json(&std::fs::read(&whole).unwrap())["extensions"]
        ["EXT_structural_metadata"]["propertyTables"][0]["count"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(
        features as usize, drawn,
        "every drawn building in exactly one chunk file"
    );
    println!("{drawn} of {b_all} buildings drawn clear of the streets");
    assert!(drawn <= b_all && drawn * 100 >= b_all * 95);
    let r = run(&[
        "--load",
        w,
        "--region",
        "0,0,65,10",
        "--geojson",
        part.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("off the 64x64 map"),
        "{err}"
    );
    // A side above 16 384 pixels is refused before anything is drawn.
    let big = dir.join("big.ron");
    std::fs::write(
        &big,
        "(size: (1100, 1100), city_seeds: [(550, 550)], terrain: Generated((water_level: 0.1)))",
    )
    .unwrap();
    let r = run(&[
        "--level",
        big.to_str().unwrap(),
        "--ticks",
        "0",
        "--map",
        dir.join("big.png").to_str().unwrap(),
        "--scale",
        "16",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("17600 pixels a side"),
        "{err}"
    );
    assert!(!dir.join("big.png").exists());
    for (args, needle) in [
        (
            vec![
                "--level",
                l,
                "--ticks",
                "10",
                "--origin",
                "200,0",
                "--geojson",
                "x.geojson",
            ],
            "LON,LAT",
        ),
        (
            vec![
                "--level",
                l,
                "--ticks",
                "10",
                "--geojson",
                "/nonexistent-dir/x.geojson",
            ],
            "nonexistent-dir",
        ),
        (
            vec!["--load", "/nonexistent.ron", "--geojson", "x.geojson"],
            "nonexistent.ron",
        ),
        (
            vec![
                "--level", l, "--ticks", "10", "--map", "x.png", "--scale", "32",
            ],
            "1/16 to 16",
        ),
    ] {
        let r = run(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?}");
        // One line says what is wrong (clap adds its hint to try --help).
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| !l.starts_with("export:") && !l.is_empty() && !l.contains("try '--help'"))
            .collect();
        assert_eq!(lines.len(), 1, "one line: {err}");
        assert!(
            lines[0].contains(needle) && !err.contains("panicked"),
            "{err}"
        );
    }
    assert!(!std::path::Path::new("x.geojson").exists());
}

/// The JSON chunk of a `.glb`, after checking its header and chunk layout.
fn glb_json(bytes: &[u8]) -> serde_json::Value {
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32::from_le_bytes(bytes[4..8].try_into().unwrap()), 2);
    assert_eq!(
        u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
        bytes.len()
    );
    let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    assert!(n.is_multiple_of(4) && bytes.len().is_multiple_of(4));
    serde_json::from_slice(&bytes[20..20 + n]).expect("the JSON chunk parses")
}

/// Runs the Khronos validator (installed by `.ci/run`) on `path`.
fn validate(path: &std::path::Path) -> String {
    let out = Command::new("node")
        .arg("tools/validate-gltf.mjs")
        .arg(path)
        .output()
        .expect("node runs (Node.js is needed for the glTF validator)");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "the validator refused {} (install it with `npm install --prefix .ci/node gltf-validator`):\n{text}",
        path.display()
    );
    text
}

#[test]
fn a_grown_city_exports_a_glb_the_khronos_validator_accepts() {
    use sprawl::scene::geometry::all_chunks;
    let city = crate::common::small_city();
    let level = crate::common::small_level();
    let sprawl::io::level::TerrainSource::Generated(t) = &level.terrain else {
        unreachable!()
    };
    let (relief, water_level) = (t.relief, t.water_level * t.relief);
    let max_density = sprawl::sim::params::SimParams::default().max_density;
    let (bytes, summary) = sprawl::io::gltf::city_glb(
        &city.grid,
        &city.streets,
        relief,
        sprawl::scene::geometry::Look::near(max_density, water_level, 0),
    );
    let doc = glb_json(&bytes);
    // Every vertex and triangle of the view's geometry, plus the water surface.
    let whole = sprawl::io::gltf::whole_map(&city.grid);
    let terrain = sprawl::io::gltf::decimated_terrain(&city.grid, whole, relief, water_level);
    let chunks = all_chunks(
        &city.grid,
        &city.streets,
        sprawl::scene::geometry::Look::near(max_density, water_level, 0),
    );
    let trees: usize = chunks
        .iter()
        .map(|(c, _)| {
            let (lo, hi) = sprawl::scene::geometry::chunk_rect(&city.grid, *c);
            let trees = sprawl::scene::streets::trees(&city.grid, &city.streets, lo, hi);
            sprawl::scene::streets::trees_mesh(&trees).triangles()
        })
        .sum();
    assert!(trees > 0, "the parks' trees are exported");
    let triangles: usize =
        terrain.triangles() + 2 + chunks.iter().map(|(_, m)| m.triangles()).sum::<usize>() + trees;
    assert_eq!(summary.triangles, triangles);
    let names: Vec<&str> = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect();
    assert_eq!(&names[..2], ["terrain", "water"]);
    assert!(
        names[2..].iter().all(|n| n.starts_with("chunk_")),
        "{names:?}"
    );
    assert!(names.iter().any(|n| n.ends_with("_buildings_residential")));
    assert!(names.iter().any(|n| n.ends_with("_buildings_commercial")));
    assert!(names.iter().any(|n| n.ends_with("_trees")));
    let materials: Vec<&str> = doc["materials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert!(
        materials.contains(&"building_residential") && materials.contains(&"road_tertiary"),
        "{materials:?}"
    );
    // Metres, Y up, no exaggeration: the terrain spans the map and its relief.
    let terrain_pos = &doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize];
    let (lo, hi) = (&terrain_pos["min"], &terrain_pos["max"]);
    assert_eq!(
        (lo[0].as_f64().unwrap(), hi[0].as_f64().unwrap()),
        (0.0, 1280.0)
    );
    assert_eq!(
        (lo[2].as_f64().unwrap(), hi[2].as_f64().unwrap()),
        (0.0, 1280.0)
    );
    assert!(hi[1].as_f64().unwrap() <= relief as f64 + 1e-3, "{hi}");
    let dir = std::env::temp_dir().join(format!("sprawl-glb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("city.glb");
    std::fs::write(&path, &bytes).unwrap();
    let report = validate(&path);
    println!("{report}");
    assert!(report.contains("0 errors, 0 warnings"), "{report}");
    // A city with nothing built is still a valid, near-empty file.
    let mut bare = PatchGrid::new(16, 16);
    let (_, summary) = sprawl::io::gltf::city_glb(
        &bare,
        &sprawl::sim::streets::StreetGraph::build(&bare),
        10.0,
        sprawl::scene::geometry::Look::near(24, 0.0, 0),
    );
    assert_eq!(summary.nodes, 1, "terrain only: no water, so no sea");
    bare.water[0] = true;
    let (bytes, summary) = sprawl::io::gltf::city_glb(
        &bare,
        &sprawl::sim::streets::StreetGraph::build(&bare),
        10.0,
        sprawl::scene::geometry::Look::near(24, 0.0, 0),
    );
    assert_eq!(summary.nodes, 2, "terrain and the sea");
    let path = dir.join("bare.glb");
    std::fs::write(&path, &bytes).unwrap();
    assert!(validate(&path).contains("0 errors, 0 warnings"));
}

/// The BIN chunk of a `.glb`.
fn glb_bin(bytes: &[u8]) -> &[u8] {
    let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let at = 20 + n;
    let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
    &bytes[at + 8..at + 8 + len]
}

#[test]
fn every_building_in_the_glb_is_a_feature_with_its_properties() {
    let city = crate::common::small_city();
    let grid = &city.grid;
    let (bytes, _) = sprawl::io::gltf::city_glb(
        grid,
        &city.streets,
        40.0,
        sprawl::scene::geometry::Look::near(24, 10.0, 0),
    );
    // An importer reads it (the gltf crate checks the core structure).
    let parsed = gltf::Gltf::from_slice(&bytes).expect("the gltf crate reads the file");
    assert!(parsed.document.meshes().count() > 2);
    let doc = glb_json(&bytes);
    let bin = glb_bin(&bytes);
    let used: Vec<&str> = doc["extensionsUsed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert_eq!(used, ["EXT_mesh_features", "EXT_structural_metadata"]);
    assert!(doc.get("extensionsRequired").is_none(), "never required");
    let table = &doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
    let count = table["count"].as_u64().unwrap() as usize;
    // Every plot standing (open land's rows too), less the buildings the
    // road buffer leaves no room for (see tests/it/ribbons.rs).
    let plots = grid
        .plots
        .iter()
        .filter(|p| p.land_use != LandUse::Empty)
        .filter(|p| {
            if p.land_use.is_open() {
                return true;
            }
            let first = p.first_patch();
            let chunk = (
                first.x as u32 / sprawl::sim::grid::CHUNK_SIDE,
                first.y as u32 / sprawl::sim::grid::CHUNK_SIDE,
            );
            let (lo, hi) = sprawl::scene::geometry::chunk_rect(grid, chunk);
            let buffer = sprawl::scene::streets::RoadBuffer::near(
                &city.streets,
                grid,
                lo - bevy::math::IVec2::splat(sprawl::scene::streets::PLOT_REACH),
                hi + bevy::math::IVec2::splat(sprawl::scene::streets::PLOT_REACH),
            );
            sprawl::scene::buildings::plot_footprint(p, &buffer).is_some()
        })
        .count();
    assert_eq!(count, plots, "one row per building drawn");
    let view = |k: &Value| -> &[u8] {
        let v = &doc["bufferViews"][k.as_u64().unwrap() as usize];
        let (o, l) = (
            v["byteOffset"].as_u64().unwrap() as usize,
            v["byteLength"].as_u64().unwrap() as usize,
        );
        &bin[o..o + l]
    };
    let column = |name: &str| view(&table["properties"][name]["values"]);
    let (uses, storeys) = (column("land_use"), column("storeys"));
    assert_eq!(uses.len(), count);
    assert_eq!(storeys.len(), 2 * count);
    let (heights, densities) = (column("height_m"), column("density"));
    let (built, first, rebuilt) = (
        column("built_tick"),
        column("first_built_tick"),
        column("rebuilt_tick"),
    );
    assert_eq!(heights.len(), 4 * count);
    assert_eq!(densities.len(), 2 * count);
    for c in [built, first, rebuilt] {
        assert_eq!(c.len(), 4 * count);
    }
    let u16_at = |c: &[u8], k: usize| u16::from_le_bytes([c[2 * k], c[2 * k + 1]]);
    let u32_at = |c: &[u8], k: usize| u32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap());
    let f32_at = |c: &[u8], k: usize| f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap());
    let mut aged = std::collections::BTreeSet::new();
    let accessor_floats = |a: u64| -> Vec<f32> {
        let acc = &doc["accessors"][a as usize];
        view(&acc["bufferView"])
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let accessor_vec3 = |a: u64| -> Vec<[f32; 3]> {
        accessor_floats(a)
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    };
    let mut seen = std::collections::BTreeSet::new();
    let mut checked = 0;
    for mesh in doc["meshes"].as_array().unwrap() {
        let prim = &mesh["primitives"][0];
        let Some(fid) = prim["attributes"]["_FEATURE_ID_0"].as_u64() else {
            continue;
        };
        let ids = accessor_floats(fid);
        let positions = accessor_vec3(prim["attributes"]["POSITION"].as_u64().unwrap());
        assert_eq!(ids.len(), positions.len(), "a feature id per vertex");
        // Each feature's vertices stand on one plot of the world, whose use
        // and density the table gives.
        let mut bounds: std::collections::BTreeMap<u32, ([f32; 2], [f32; 2])> = Default::default();
        for (id, p) in ids.iter().zip(&positions) {
            let e = bounds
                .entry(*id as u32)
                .or_insert(([f32::MAX; 2], [f32::MIN; 2]));
            e.0 = [e.0[0].min(p[0]), e.0[1].min(p[2])];
            e.1 = [e.1[0].max(p[0]), e.1[1].max(p[2])];
        }
        for (id, (lo, hi)) in bounds {
            seen.insert(id);
            let centre = IVec2::new(
                ((lo[0] + hi[0]) / 20.0) as i32,
                ((lo[1] + hi[1]) / 20.0) as i32,
            );
            let i = grid.index(centre);
            let plot = grid.plot_at(i).expect("a building stands there");
            let density = plot
                .patches()
                .map(|q| grid.density[grid.index(q)])
                .max()
                .unwrap();
            let k = id as usize;
            assert_eq!(uses[k], plot.land_use as u8);
            // Parks and cemeteries are open ground: no storeys.
            let expected = if plot.land_use.is_open() { 0 } else { density };
            assert_eq!(u16_at(storeys, k), expected);
            assert_eq!(u16_at(densities, k), expected);
            // The height is the view's, in metres without exaggeration; the
            // top of the feature's own vertices stands at least that high
            // above the terrain under it (roofs and towers reach higher).
            let height = f32_at(heights, k);
            let want = if expected == 0 {
                0.0
            } else {
                sprawl::scene::geometry::building_height(expected)
                    / sprawl::scene::geometry::VERTICAL_EXAGGERATION
                    * 10.0
            };
            assert!((height - want).abs() < 1e-3, "height {height} vs {want}");
            let last = plot
                .patches()
                .map(|q| grid.tick_built[grid.index(q)])
                .max()
                .unwrap();
            assert_eq!(u32_at(built, k), last, "last raised");
            assert_eq!(u32_at(first, k), plot.built, "first built");
            assert_eq!(u32_at(rebuilt, k), plot.rebuilt, "rebuilt");
            assert!(plot.built <= plot.rebuilt && plot.rebuilt <= last);
            if plot.rebuilt > plot.built {
                aged.insert(id);
            }
            checked += 1;
        }
    }
    assert_eq!(seen.len(), count, "every row is some building's");
    assert!(!aged.is_empty(), "the test city has rebuilt some buildings");
    println!(
        "{count} buildings ({checked} pieces, a building's mesh per chunk and use) checked against the world, {} of them rebuilt",
        aged.len()
    );
}

#[test]
fn terrain_far_from_the_city_is_exported_coarser() {
    use sprawl::io::gltf::{decimated_terrain, terrain_step, whole_map};
    use sprawl::scene::geometry::{corner_height, terrain_mesh};
    // A 256x256 map with a village in its north-west corner.
    let mut level = crate::common::small_level();
    level.size = (256, 256);
    level.city_seeds = vec![(20, 20)];
    // A village alone: no primaries leading out across the map.
    level.params.primary_builders = 0;
    // Extenders that walk as far a tick as before model 8 keep the village
    // to its corner chunks.
    level.params.extender_steps = 3;
    let app = crate::common::grow(&level, 200);
    let grid = crate::common::grid(&app);
    let full = terrain_mesh(grid, 40.0, 10.0, 1);
    let coarse = decimated_terrain(grid, whole_map(grid), 40.0, 10.0);
    println!(
        "terrain: {} triangles at full detail, {} decimated (with skirts)",
        full.triangles(),
        coarse.triangles()
    );
    assert!(
        coarse.triangles() * 3 < full.triangles(),
        "{} vs {}",
        coarse.triangles(),
        full.triangles()
    );
    assert_eq!(
        (
            terrain_step(0),
            terrain_step(1),
            terrain_step(3),
            terrain_step(9)
        ),
        (1, 1, 2, 8)
    );
    // Near the village the ground keeps every corner's height.
    for (x, z) in [(16, 16), (20, 24), (31, 5)] {
        let want = corner_height(grid, x, z);
        let found = coarse
            .positions
            .iter()
            .any(|p| p[0] == x as f32 && p[2] == z as f32 && (p[1] - want).abs() < 1e-6);
        assert!(found, "corner ({x}, {z}) at {want}");
    }
}
