//! Real elevation data in (issue 18): every format the tests write
//! themselves (grayscale, Terrarium, Terrain-RGB, GeoTIFF projected and
//! geographic), real units and sizes, voids, water masks and filled
//! basins, and one-line errors for bad or mislabelled images.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use sprawl::io::level::Level;
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::setup::CityLayout;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sprawl-dem-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `level` (the body of a `terrain: Heightmap((...))`) beside the
/// image and loads it.
fn load(dir: &Path, terrain: &str, extra: &str) -> Result<Level, String> {
    let path = dir.join("level.ron");
    std::fs::write(&path, format!("(terrain: Heightmap(({terrain})), {extra})")).unwrap();
    Level::load(&path).map_err(|e| e.to_string())
}

fn found(level: &Level) -> (PatchGrid, CityLayout) {
    let mut app = sprawl::sim::headless_app(Some(1));
    sprawl::sim::setup::found_city(app.world_mut(), level).unwrap();
    let w = app.world();
    (
        w.resource::<PatchGrid>().clone(),
        w.resource::<CityLayout>().clone(),
    )
}

fn png_gray16(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u16) {
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Luma([f(x, y)])
    });
    img.save(path).unwrap();
}

fn png_rgb(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) {
    let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)));
    img.save(path).unwrap();
}

fn terrarium(m: f64) -> [u8; 3] {
    let v = m + 32768.0;
    let r = (v / 256.0).floor();
    let g = (v - r * 256.0).floor();
    let b = ((v - r * 256.0 - g) * 256.0).round().min(255.0);
    [r as u8, g as u8, b as u8]
}

fn terrain_rgb(m: f64) -> [u8; 3] {
    let v = ((m + 10_000.0) * 10.0).round() as u32;
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// A single-band float GeoTIFF: `scale` per pixel, its top-left corner at
/// `origin`, geographic (degrees) or projected (metres), with `nodata`.
fn geotiff(
    path: &Path,
    (w, h): (u32, u32),
    scale: (f64, f64),
    origin: (f64, f64),
    geographic: bool,
    nodata: Option<&str>,
    f: impl Fn(u32, u32) -> f32,
) {
    use tiff::encoder::{TiffEncoder, colortype::Gray32Float};
    use tiff::tags::Tag;
    let data: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    let mut bytes = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut bytes).unwrap();
        let mut image = enc.new_image::<Gray32Float>(w, h).unwrap();
        let d = image.encoder();
        d.write_tag(Tag::ModelPixelScaleTag, &[scale.0, scale.1, 0.0][..])
            .unwrap();
        d.write_tag(
            Tag::ModelTiepointTag,
            &[0.0, 0.0, 0.0, origin.0, origin.1, 0.0][..],
        )
        .unwrap();
        // GeoKey directory: version 1.1.0, one key: GTModelTypeGeoKey.
        let model = if geographic { 2u16 } else { 1 };
        d.write_tag(
            Tag::GeoKeyDirectoryTag,
            &[1u16, 1, 0, 1, 1024, 0, 1, model][..],
        )
        .unwrap();
        if let Some(n) = nodata {
            d.write_tag(Tag::GdalNodata, n).unwrap();
        }
        image.write_data(&data).unwrap();
    }
    std::fs::write(path, bytes.into_inner()).unwrap();
}

fn at(grid: &PatchGrid, x: i32, y: i32) -> f32 {
    grid.elevation[grid.index(bevy::math::IVec2::new(x, y))]
}

#[test]
fn gray_png_keeps_its_slope_scale_and_aspect() {
    let dir = temp_dir("gray");
    // 64 x 32 pixels, a ramp from black (west) to white (east).
    png_gray16(&dir.join("ramp.png"), 64, 32, |x, _| {
        (x * 65535 / 63) as u16
    });
    let level = load(
        &dir,
        "path: \"ramp.png\", relief: 63.0, water_level: 0.0, metres_per_pixel: 20.0",
        "",
    )
    .unwrap();
    // 64 x 20 m = 1280 m across: 128 patches, 64 down; the aspect is kept.
    assert_eq!(level.size, (128, 64));
    let (grid, layout) = found(&level);
    assert_eq!(layout.relief, 63.0);
    // One pixel is 1 m of rise over 20 m: 0.5 m a patch, a 5 % slope.
    let rise = at(&grid, 100, 30) - at(&grid, 20, 30);
    assert!((rise - 40.0).abs() < 0.6, "rise over 80 patches {rise}");
}

#[test]
fn a_size_that_stretches_the_image_is_said() {
    let dir = temp_dir("stretch");
    png_gray16(&dir.join("ramp.png"), 64, 32, |x, _| (x * 1000) as u16);
    let level = load(
        &dir,
        "path: \"ramp.png\", water_level: 0.0, metres_per_pixel: 20.0",
        "size: (100, 100)",
    )
    .unwrap();
    assert_eq!(level.size, (100, 100));
    assert!(
        level
            .notes
            .iter()
            .any(|n| n.contains("stretched") && n.contains("ramp.png")),
        "{:?}",
        level.notes
    );
}

#[test]
fn terrarium_and_terrain_rgb_tiles_read_metres_at_their_zoom() {
    let dir = temp_dir("tiles");
    // 2 m a pixel of rise eastward from 150 m; the known values are
    // metres, checked after resampling (zoom 14 at 45 degrees: 6.75 m a pixel).
    let truth = |x: u32| 150.0 + 2.0 * x as f64;
    png_rgb(&dir.join("terrarium.png"), 256, 256, |x, _| {
        terrarium(truth(x))
    });
    png_rgb(&dir.join("mapbox.png"), 256, 256, |x, _| {
        terrain_rgb(truth(x))
    });
    for (file, enc) in [("terrarium.png", "Terrarium"), ("mapbox.png", "TerrainRgb")] {
        let level = load(
            &dir,
            &format!("path: \"{file}\", encoding: {enc}, tile: (zoom: 14, latitude: 45.0)"),
            "",
        )
        .unwrap();
        let mpp = 40_075_016.686 * 45f64.to_radians().cos() / (256.0 * 16384.0);
        let side = (256.0 * mpp / 10.0).round() as u32;
        assert_eq!(level.size, (side, side), "{file}");
        let (grid, layout) = found(&level);
        // Patch centre x maps to pixel (x + 0.5) * 256 / side - 0.5.
        for x in [10, 60, 100] {
            let px = (x as f64 + 0.5) * 256.0 / side as f64 - 0.5;
            let want = 150.0 + 2.0 * px;
            let got = at(&grid, x, 50) as f64;
            assert!(
                (got - want).abs() < 0.15,
                "{file} at {x}: {got} against {want}"
            );
        }
        // No sea: the land starts at 150 m, the sea stands at 0 m.
        assert!(grid.water.iter().all(|w| !w), "{file}");
        assert!((layout.datum - 150.0).abs() < 1.0);
    }
}

#[test]
fn geotiff_reads_its_pixel_scale_fills_voids_and_converts_degrees() {
    let dir = temp_dir("tiff");
    // Projected: 30 m pixels, a 1 % slope southward, with nodata holes.
    geotiff(
        &dir.join("utm.tif"),
        (40, 30),
        (30.0, 30.0),
        (500_000.0, 4_000_000.0),
        false,
        Some("-9999"),
        |x, y| {
            if matches!((x, y), (10, 10) | (11, 10) | (30, 5)) {
                -9999.0
            } else {
                200.0 + 0.3 * y as f32
            }
        },
    );
    let level = load(&dir, "path: \"utm.tif\"", "").unwrap();
    assert_eq!(level.size, (120, 90), "1200 m x 900 m at 10 m a patch");
    assert!(
        level.notes.iter().any(|n| n.contains("3 void pixels")),
        "{:?}",
        level.notes
    );
    let (grid, _) = found(&level);
    // The holes were filled from their neighbours: the slope runs through them.
    for (x, y) in [(31, 31), (34, 31), (91, 16)] {
        let py = (y as f32 + 0.5) / 3.0 - 0.5;
        let want = 200.0 + 0.3 * py;
        assert!(
            (at(&grid, x, y) - want).abs() < 0.05,
            "({x}, {y}): {}",
            at(&grid, x, y)
        );
    }
    // Geographic: 3 arc-second pixels at 45 degrees north are about 65.6 m
    // across and 92.6 m down.
    geotiff(
        &dir.join("geo.tif"),
        (30, 20),
        (1.0 / 1200.0, 1.0 / 1200.0),
        (7.0, 45.0 + 10.0 / 1200.0),
        true,
        None,
        |x, _| 400.0 + x as f32,
    );
    let level = load(&dir, "path: \"geo.tif\", water_mask: None", "").unwrap();
    let (w, h) = level.size;
    assert!(
        (w as i32 - 197).abs() <= 1 && (h as i32 - 185).abs() <= 1,
        "{w}x{h}"
    );
    assert!(
        level.notes.iter().any(|n| n.contains("latitude 45.000")),
        "{:?}",
        level.notes
    );
}

#[test]
fn a_basin_fills_to_its_spill_height() {
    let dir = temp_dir("basin");
    // A bowl: 10 m floor, rim at 30 m, with a notch in the rim at 20 m.
    // The lake stands at the notch: 20 m.
    let bowl = |x: u32, y: u32| {
        let (dx, dy) = (x as f32 - 32.0, y as f32 - 32.0);
        let r = (dx * dx + dy * dy).sqrt();
        let rim = if dx > 0.0 && dy.abs() < 3.0 {
            20.0
        } else {
            30.0
        };
        if r < 14.0 {
            10.0
        } else if r < 18.0 {
            rim
        } else {
            5.0
        }
    };
    geotiff(
        &dir.join("bowl.tif"),
        (64, 64),
        (10.0, 10.0),
        (0.0, 0.0),
        false,
        None,
        bowl,
    );
    let level = load(
        &dir,
        "path: \"bowl.tif\", lakes: Some((min_depth: 1.0))",
        "city_seeds: [(3, 3)]",
    )
    .unwrap();
    assert_eq!(level.size, (64, 64));
    let (grid, layout) = found(&level);
    assert_eq!(layout.water_level, 0.0);
    let centre = grid.index(bevy::math::IVec2::new(32, 32));
    assert!(grid.water[centre]);
    assert!((grid.surface(centre, layout.water_level) - 20.0).abs() < 0.01);
    // Every lake patch stands at the spill height; the dry land outside is dry.
    let lake: Vec<usize> = (0..grid.len()).filter(|&i| grid.water[i]).collect();
    assert!(lake.len() > 500, "{} lake patches", lake.len());
    for &i in &lake {
        assert!((grid.water_surface[i] - 20.0).abs() < 0.01);
    }
    assert!(!grid.water[grid.index(bevy::math::IVec2::new(2, 2))]);
    // Without `lakes` the bowl stays dry.
    let level = load(&dir, "path: \"bowl.tif\"", "city_seeds: [(3, 3)]").unwrap();
    let (grid, _) = found(&level);
    assert!(grid.water.iter().all(|w| !w));
    assert!(grid.water_surface.is_empty());
}

#[test]
fn a_water_mask_puts_a_lake_above_the_sea_at_its_own_height() {
    let dir = temp_dir("mask");
    // Terrain-RGB tile: a plateau at 80 m with a lake surface at 50 m in a
    // hollow, and the sea (below 0 m) along the west edge.
    let dem = |x: u32, y: u32| -> f64 {
        let lake = (20..40).contains(&x) && (20..40).contains(&y);
        if x < 6 {
            -5.0
        } else if lake {
            50.0
        } else {
            80.0
        }
    };
    png_rgb(&dir.join("dem.png"), 64, 64, |x, y| terrain_rgb(dem(x, y)));
    // The mask is half the size: it is resampled onto the same ground.
    let mask = image::GrayImage::from_fn(32, 32, |x, y| {
        image::Luma([if (10..20).contains(&x) && (10..20).contains(&y) {
            255
        } else {
            0
        }])
    });
    mask.save(dir.join("mask.png")).unwrap();
    let level = load(
        &dir,
        "path: \"dem.png\", encoding: TerrainRgb, metres_per_pixel: 10.0, water_mask: Some(\"mask.png\")",
        "city_seeds: [(50, 50)]",
    )
    .unwrap();
    let (grid, layout) = found(&level);
    assert_eq!(layout.water_level, 0.0);
    let lake = grid.index(bevy::math::IVec2::new(30, 30));
    assert!(grid.water[lake]);
    assert!((grid.surface(lake, 0.0) - 50.0).abs() < 0.01);
    assert!(
        (grid.elevation[lake] - 48.0).abs() < 0.01,
        "the bed lies below the surface"
    );
    let sea = grid.index(bevy::math::IVec2::new(1, 30));
    assert!(grid.water[sea] && grid.surface(sea, 0.0) == 0.0);
    let land = grid.index(bevy::math::IVec2::new(50, 50));
    assert!(!grid.water[land] && grid.surface(land, 0.0) == 80.0);
    // The 3D water draws the lake at its own surface.
    let lakes = sprawl::scene::geometry::lake_mesh(
        &grid,
        bevy::math::IVec2::ZERO,
        bevy::math::IVec2::new(64, 64),
        0.0,
    );
    assert!(!lakes.positions.is_empty());
    let y = sprawl::scene::geometry::world_height(50.0) + 0.02;
    assert!(lakes.positions.iter().all(|p| (p[1] - y).abs() < 1e-4));
}

#[test]
fn a_lake_survives_a_save() {
    let dir = temp_dir("save");
    let bowl = |x: u32, y: u32| {
        let (dx, dy) = (x as f32 - 24.0, y as f32 - 24.0);
        if (dx * dx + dy * dy).sqrt() < 10.0 {
            10.0
        } else {
            25.0
        }
    };
    geotiff(
        &dir.join("bowl.tif"),
        (48, 48),
        (10.0, 10.0),
        (0.0, 0.0),
        false,
        None,
        bowl,
    );
    let level = load(
        &dir,
        "path: \"bowl.tif\", lakes: Some(())",
        "city_seeds: [(4, 4)]",
    )
    .unwrap();
    let mut app = crate::common::grow(&level, 50);
    let before = sprawl::sim::world_digest(app.world_mut());
    let file = dir.join("world.ron");
    sprawl::io::save::save_world(app.world(), &file).unwrap();
    let mut other = sprawl::sim::headless_app(Some(1));
    sprawl::io::save::load_world(other.world_mut(), &file).unwrap();
    let grid = other.world().resource::<PatchGrid>();
    assert!(!grid.water_surface.is_empty());
    assert_eq!(sprawl::sim::world_digest(other.world_mut()), before);
}

#[test]
fn an_image_beyond_the_largest_map_is_resampled_and_said() {
    let dir = temp_dir("huge");
    png_gray16(&dir.join("wide.png"), 50, 10, |x, _| x as u16 * 100);
    // 50 km across needs 5000 patches: the map takes 4096, slopes steepen.
    let level = load(&dir, "path: \"wide.png\", metres_per_pixel: 1000.0", "").unwrap();
    assert_eq!(level.size, (4096, 819));
    assert!(
        level.notes.iter().any(|n| n.contains("resampled")),
        "{:?}",
        level.notes
    );
    // A crop keeps the true scale.
    let level = load(
        &dir,
        "path: \"wide.png\", metres_per_pixel: 1000.0, crop: Some((0, 0, 20, 10))",
        "",
    )
    .unwrap();
    assert_eq!(level.size, (2000, 1000));
    assert!(level.notes.is_empty(), "{:?}", level.notes);
}

#[test]
fn bad_or_mislabelled_images_give_one_line_naming_the_file() {
    let dir = temp_dir("bad");
    png_gray16(&dir.join("gray.png"), 16, 16, |x, y| (x * y * 100) as u16);
    png_rgb(&dir.join("grayrgb.png"), 16, 16, |x, _| [x as u8; 3]);
    png_rgb(&dir.join("terrarium.png"), 16, 16, |x, _| {
        terrarium(100.0 + x as f64)
    });
    geotiff(
        &dir.join("dem.tif"),
        (16, 16),
        (10.0, 10.0),
        (0.0, 0.0),
        false,
        None,
        |_, _| 5.0,
    );
    geotiff(
        &dir.join("void.tif"),
        (16, 16),
        (10.0, 10.0),
        (0.0, 0.0),
        false,
        Some("-1"),
        |_, _| -1.0,
    );
    std::fs::write(dir.join("broken.tif"), b"II*\0garbage").unwrap();
    let cases = [
        (
            "path: \"gray.png\", encoding: Terrarium",
            "gray.png",
            "grayscale image",
        ),
        (
            "path: \"grayrgb.png\", encoding: TerrainRgb",
            "grayrgb.png",
            "every pixel is gray",
        ),
        (
            "path: \"terrarium.png\", encoding: TerrainRgb",
            "terrarium.png",
            "outside the Earth",
        ),
        (
            "path: \"gray.png\", encoding: GeoTiff",
            "gray.png",
            "not a TIFF",
        ),
        ("path: \"dem.tif\", encoding: Gray", "dem.tif", "is a TIFF"),
        ("path: \"void.tif\"", "void.tif", "no valid elevations"),
        ("path: \"broken.tif\"", "broken.tif", "not a readable TIFF"),
        ("path: \"missing.tif\"", "missing.tif", "cannot read"),
        (
            "path: \"gray.png\", crop: Some((0, 0, 40, 8))",
            "crop",
            "not inside the 16x16 image",
        ),
        (
            "path: \"gray.png\", sea_level: Some(3.0)",
            "sea_level",
            "plain image",
        ),
        ("path: \"dem.tif\", relief: Some(50.0)", "relief", "metres"),
        (
            "path: \"gray.png\", tile: Some((zoom: 30, latitude: 10.0))",
            "tile.zoom",
            "0 to 24",
        ),
        (
            "path: \"gray.png\", water_mask: Some(\"nomask.png\")",
            "nomask.png",
            "cannot read",
        ),
    ];
    for (terrain, names, what) in cases {
        let e = load(&dir, terrain, "").unwrap_err();
        assert!(
            e.contains("level.ron") && e.contains(names) && e.contains(what),
            "{terrain}: {e}"
        );
        assert!(!e.contains('\n'), "{e}");
    }
}

/// Ridge-and-valley land: valleys 300 m wide along x every 960 m, their
/// sides rising at 25 % to ridges 82 m up, as a 20 m GeoTIFF.
fn ridges_and_valleys(dir: &Path) {
    geotiff(
        &dir.join("ridges.tif"),
        (96, 96),
        (20.0, 20.0),
        (0.0, 0.0),
        false,
        None,
        |_, y| {
            let m = (y as f32 + 0.5) * 20.0;
            let d = ((m + 480.0) % 960.0 - 480.0).abs();
            100.0 + (d - 150.0).max(0.0) * 0.25
        },
    );
}

#[test]
fn on_ridges_and_valleys_the_town_keeps_to_the_valley_floors() {
    let dir = temp_dir("ridges");
    ridges_and_valleys(&dir);
    let mut lines = Vec::new();
    let (mut ratios_on, mut ratios_off) = (Vec::new(), Vec::new());
    for (slope, seeds) in [(1.0, [1u64, 2, 3, 4]), (0.0, [1, 2, 3, 4])] {
        for seed in seeds {
            let mut level = load(
                &dir,
                "path: \"ridges.tif\"",
                &format!("city_seeds: [(96, 96)], params: (value: (slope: {slope}))"),
            )
            .unwrap();
            level.seed = seed;
            assert_eq!(level.size, (192, 192));
            let app = crate::common::grow(&level, 3000);
            let t = sprawl::sim::city_metrics::terrain_figures(
                crate::common::grid(&app),
                &crate::common::layout(&app).spawn_points,
            );
            let ratio = t.slope_ratio.unwrap();
            lines.push(format!(
                "slope term {slope}, seed {seed}: slope {:.1} % built against {:.1} % in reach (ratio {ratio:.2}), valley floors {:.2} against {:.2}",
                t.built_slope_percent, t.reach_slope_percent, t.built_valley_share, t.reach_valley_share
            ));
            if slope > 0.0 {
                // The targets: built land at most two thirds as steep
                // as the land within reach, and more of it on valley floors.
                assert!(ratio <= 2.0 / 3.0, "{}", lines.join("\n"));
                ratios_on.push(ratio);
                assert!(
                    t.built_valley_share > t.reach_valley_share,
                    "{}",
                    lines.join("\n")
                );
            } else {
                ratios_off.push(ratio);
            }
        }
    }
    println!("{}", lines.join("\n"));
    // Without the slope term the town climbs the valley sides: its built
    // land is at least a third as steep as the land in reach on every seed
    // (works keep to flat land and parks take the steepest; since lots,
    // whose value sums over several patches, 0.39 to 0.65 of it, where
    // model version 10 measured at least half), and at least twice as
    // steep as with the term.
    for (on, off) in ratios_on.iter().zip(&ratios_off) {
        assert!(*off > 1.0 / 3.0 && *off > 2.0 * on, "{}", lines.join("\n"));
    }
}

#[test]
fn metres_sea_levels_and_labels_read_as_the_level_says() {
    let dir = temp_dir("units");
    // A 16-bit PNG in metres: 1000 to 1063 m across; it is not divided by 257.
    png_gray16(&dir.join("metres.png"), 64, 16, |x, _| 1000 + x as u16);
    let level = load(
        &dir,
        "path: \"metres.png\", metres: true, sea_level: 1010.0, metres_per_pixel: 10.0",
        "city_seeds: [(50, 8)]",
    )
    .unwrap();
    let (grid, layout) = found(&level);
    assert!(
        (at(&grid, 40, 8) - 1040.0).abs() < 0.01,
        "{}",
        at(&grid, 40, 8)
    );
    assert_eq!(layout.water_level, 1010.0);
    assert!(grid.water[grid.index(bevy::math::IVec2::new(5, 8))]);
    assert!(!grid.water[grid.index(bevy::math::IVec2::new(20, 8))]);
    // An auto-detected GeoTIFF takes a sea level in metres, or a fraction
    // of its range.
    geotiff(
        &dir.join("slope.tif"),
        (40, 10),
        (10.0, 10.0),
        (0.0, 0.0),
        false,
        None,
        |x, _| x as f32,
    );
    let level = load(
        &dir,
        "path: \"slope.tif\", sea_level: 9.5",
        "city_seeds: [(30, 5)]",
    )
    .unwrap();
    let (grid, layout) = found(&level);
    assert_eq!(layout.water_level, 9.5);
    assert_eq!((0..40).filter(|&x| grid.water[x]).count(), 10);
    let level = load(
        &dir,
        "path: \"slope.tif\", water_level: 0.5",
        "city_seeds: [(30, 5)]",
    )
    .unwrap();
    let (_, layout) = found(&level);
    assert!(
        (layout.water_level - 19.5).abs() < 0.01,
        "{}",
        layout.water_level
    );
    // A 512-pixel tile labelled 256 is refused; a colour picture read as
    // grayscale is noted.
    png_rgb(&dir.join("big.png"), 512, 512, |x, _| {
        terrarium(100.0 + x as f64 / 8.0)
    });
    let e = load(
        &dir,
        "path: \"big.png\", encoding: Terrarium, tile: (zoom: 12, latitude: 10.0)",
        "",
    )
    .unwrap_err();
    assert!(e.contains("big.png") && e.contains("pixels: 512"), "{e}");
    let level = load(&dir, "path: \"big.png\", metres_per_pixel: 2.0", "").unwrap();
    assert!(
        level.notes.iter().any(|n| n.contains("give its encoding")),
        "{:?}",
        level.notes
    );
    // A plain image stretched to another aspect is said.
    let level = load(&dir, "path: \"metres.png\"", "size: (64, 64)").unwrap();
    assert!(
        level.notes.iter().any(|n| n.contains("stretched")),
        "{:?}",
        level.notes
    );
}

#[test]
fn rivers_run_down_the_valley_floor_at_their_own_height() {
    let dir = temp_dir("rivers");
    // A valley along x: its floor on the middle row, falling 1 % eastward
    // from 100 m, its sides rising 10 % (20 m pixels).
    geotiff(
        &dir.join("valley.tif"),
        (64, 64),
        (20.0, 20.0),
        (0.0, 0.0),
        false,
        None,
        |x, y| 100.0 - 0.2 * x as f32 + 2.0 * (y as f32 - 31.5).abs(),
    );
    let level = load(
        &dir,
        "path: \"valley.tif\", rivers: (min_catchment_km2: 0.3)",
        "city_seeds: [(30, 20)]",
    )
    .unwrap();
    assert_eq!(level.size, (128, 128));
    let (grid, layout) = found(&level);
    assert_eq!(layout.water_level, 0.0);
    let river: Vec<usize> = (0..grid.len()).filter(|&i| grid.water[i]).collect();
    assert!(river.len() > 60, "{} river patches", river.len());
    // Every river patch lies on the valley floor, at its own height above the sea.
    for &i in &river {
        let p = grid.position(i);
        assert!(
            (p.y - 63).abs() <= 1 || (p.y - 64).abs() <= 1,
            "river at {p}"
        );
        let s = grid.surface(i, layout.water_level);
        assert!(
            s > 80.0 && (s - grid.elevation[i] - 1.5).abs() < 0.01,
            "{s}"
        );
    }
    // It runs downhill to the east.
    let at = |x: i32| {
        river
            .iter()
            .filter(|&&i| grid.position(i).x == x)
            .map(|&i| grid.surface(i, 0.0))
            .fold(f32::MIN, f32::max)
    };
    // 500 m at 1 %: 5 m lower.
    assert!(
        (at(60) - at(110) - 5.0).abs() < 0.5,
        "{} then {}",
        at(60),
        at(110)
    );
    // The 3D water draws it at its own height.
    let mesh = sprawl::scene::geometry::lake_mesh(
        &grid,
        bevy::math::IVec2::ZERO,
        bevy::math::IVec2::new(128, 128),
        0.0,
    );
    assert!(
        mesh.positions
            .iter()
            .all(|p| p[1] > sprawl::scene::geometry::world_height(80.0))
    );
}

#[test]
fn a_bridge_over_a_lake_above_the_sea_clears_the_lake() {
    let dir = temp_dir("bridge");
    // Land at 50.5 m around a masked lake whose surface is 50 m; the sea
    // stands at 0 m far below. A primary across the lake rides a deck the
    // bridge clearance above the lake, not above the sea.
    let dem = |x: u32, y: u32| -> f64 {
        if (20..40).contains(&x) && (10..54).contains(&y) {
            50.0
        } else {
            50.5
        }
    };
    png_rgb(&dir.join("dem.png"), 64, 64, |x, y| terrain_rgb(dem(x, y)));
    let mask = image::GrayImage::from_fn(64, 64, |x, y| {
        image::Luma([if dem(x, y) == 50.0 { 255 } else { 0 }])
    });
    mask.save(dir.join("mask.png")).unwrap();
    let level = load(
        &dir,
        "path: \"dem.png\", encoding: TerrainRgb, metres_per_pixel: 10.0, water_mask: \"mask.png\"",
        "city_seeds: [(5, 5)]",
    )
    .unwrap();
    let (grid, layout) = found(&level);
    let road = sprawl::sim::primaries::PrimaryRoad {
        points: vec![
            bevy::math::Vec2::new(150.0, 320.0),
            bevy::math::Vec2::new(450.0, 320.0),
        ],
        route: 0,
        source: sprawl::sim::primaries::PrimarySource::Level,
        routed: false,
        tick: 0,
        steep_stations: 0,
        removed: false,
    };
    let profile = road.profile(&grid, layout.water_level, 8.0);
    let deck = profile
        .iter()
        .filter(|p| p.wet)
        .map(|p| p.height)
        .fold(f32::MIN, f32::max);
    assert!(profile.iter().any(|p| p.wet));
    assert!(
        (deck - 54.0).abs() < 0.01,
        "deck at {deck} m over a 50 m lake"
    );
}
