//! The command line: `sprawl run` grows a city headless and writes its map
//! and statistics; with the `gui` feature, plain `sprawl` opens the game.

use std::path::{Path, PathBuf};
use std::time::Instant;

use bevy::prelude::App;
use clap::{Args, Parser, Subcommand};
use thiserror::Error;

use crate::io::atomic::{AtomicWriter, WriteError};
use crate::io::level::{Level, LevelError};
use crate::io::map::write_map;
use crate::io::metrics::{city_metrics, write_metrics};
use crate::sim::grid::PatchGrid;
use crate::sim::params::SimParams;
use crate::sim::setup::CityLayout;
use crate::sim::stats::{CityStats, StatsHistory, StatsRow, row_now};
use crate::sim::{SimClock, headless_app, step};

/// Sprawl: grow whole cities from agents.
///
/// With no command, opens the game on a level (needs the default `gui` feature).
#[derive(Debug, Parser)]
#[command(name = "sprawl", version, about, long_about = None)]
pub struct Cli {
    /// What to do; with none, the game opens.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Level the game opens on.
    #[arg(long, default_value = "levels/default.ron", global = false)]
    pub level: PathBuf,
    /// Close the game by itself after this many seconds (for smoke tests).
    #[arg(long, value_name = "SECS")]
    pub quit_after_secs: Option<f64>,
    /// With --quit-after-secs: save a screenshot of the window to FILE just before closing.
    #[arg(long, value_name = "FILE", requires = "quit_after_secs")]
    pub screenshot_on_quit: Option<PathBuf>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Grow a city headless (or continue a saved world), then write DIR/map.png, DIR/stats.csv, DIR/metrics.json and DIR/world.ron.
    Run(RunArgs),
    /// Grow a city headless and render it offscreen in 3D to a PNG (needs the `gui` feature).
    Shot(ShotArgs),
    /// Grow a large city and measure simulation speed, memory and mesh building.
    Bench(crate::bench::BenchArgs),
    /// Grow one city per seed in parallel processes and summarise their figures.
    Batch(crate::batch::BatchArgs),
    /// Print the street-network and density figures of a saved world (as in metrics.json).
    Metrics(MetricsArgs),
    /// Write the city for other tools: GeoJSON for GIS, glTF for 3D tools.
    Export(ExportArgs),
}

/// Arguments of `sprawl export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The saved world (a world.ron) to export.
    #[arg(
        long,
        value_name = "WORLD",
        required_unless_present = "level",
        conflicts_with = "level"
    )]
    pub load: Option<PathBuf>,
    /// Or grow a city from this level first.
    #[arg(long, value_name = "FILE", requires = "ticks")]
    pub level: Option<PathBuf>,
    /// Ticks to grow the level's city.
    #[arg(long, value_name = "N")]
    pub ticks: Option<u32>,
    /// Seed of the agents' random streams; overrides the level's seed.
    #[arg(long, value_name = "S", requires = "level")]
    pub seed: Option<u64>,
    /// Write a GeoJSON FeatureCollection (RFC 7946) here: buildings, streets, water.
    #[arg(long, value_name = "FILE", required_unless_present_any = ["gltf", "map"])]
    pub geojson: Option<PathBuf>,
    /// Write a glTF 2.0 binary (.glb) here: terrain, water, roads and buildings in metres, Y up.
    #[arg(long, value_name = "FILE")]
    pub gltf: Option<PathBuf>,
    /// Longitude and latitude (degrees, WGS84) of the map's south-west corner.
    #[arg(long, value_name = "LON,LAT", value_parser = parse_origin, default_value = "0,0")]
    pub origin: (f64, f64),
    /// Write metres east and north of the map's south-west corner instead of
    /// longitude and latitude (not standard GeoJSON).
    #[arg(long)]
    pub local_metres: bool,
    /// Export only this part of the map: X0,Y0,X1,Y1 in patches (X1 and Y1
    /// excluded), in the whole map's frame.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_region)]
    pub region: Option<(i32, i32, i32, i32)>,
    /// With --gltf: one .glb per 32x32-patch chunk (FILE_X_Y.glb) and an
    /// index (FILE_index.json) instead of one file.
    #[arg(long, requires = "gltf")]
    pub per_chunk: bool,
    /// Write a top-down map PNG here.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Pixels a patch in the map: 1/16 to 16, as a number or a fraction such as 1/4.
    #[arg(long, value_name = "K", default_value = "2", value_parser = parse_scale, requires = "map")]
    pub scale: f32,
    /// What colours the map: land use (the paper's palette) or a data layer.
    #[arg(long, value_name = "C", default_value = "landuse", requires = "map")]
    pub map_colour: MapColour,
}

/// Colourings of `sprawl export --map`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MapColour {
    /// Land use in the paper's palette, hills shaded.
    Landuse,
    /// Land value.
    Value,
    /// Distance to the nearest road.
    RoadDistance,
    /// Building density.
    Density,
    /// Elevation.
    Elevation,
    /// Painted zones and honey.
    Zones,
    /// Every land use in its one colour, flat.
    LandUses,
    /// What the land offers industry.
    IndustryValue,
    /// Walk to the nearest park.
    ParkWalk,
    /// Walk to the nearest school.
    SchoolWalk,
    /// Building age, in bins of 1,000 ticks.
    Age,
    /// The lots, each in a colour of its own.
    Lots,
}

fn parse_region(text: &str) -> Result<(i32, i32, i32, i32), String> {
    let bad =
        || format!("expected X0,Y0,X1,Y1 in whole patches with X0 < X1 and Y0 < Y1, got `{text}`");
    let v: Vec<i32> = text
        .split(',')
        .map(|p| p.trim().parse::<i32>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    match v[..] {
        [x0, y0, x1, y1] if x0 < x1 && y0 < y1 => Ok((x0, y0, x1, y1)),
        _ => Err(bad()),
    }
}

fn parse_scale(text: &str) -> Result<f32, String> {
    let bad = || {
        format!(
            "--scale {text} is out of range (1/16 to 16 pixels a patch, as a number or a fraction such as 1/4)"
        )
    };
    let value = match text.split_once('/') {
        Some((a, b)) => {
            let (a, b) = (
                a.trim().parse::<f32>().map_err(|_| bad())?,
                b.trim().parse::<f32>().map_err(|_| bad())?,
            );
            if b == 0.0 {
                return Err(bad());
            }
            a / b
        }
        None => text.trim().parse::<f32>().map_err(|_| bad())?,
    };
    if !(1.0 / 16.0..=16.0).contains(&value) {
        return Err(bad());
    }
    Ok(value)
}

fn parse_origin(text: &str) -> Result<(f64, f64), String> {
    let bad = || {
        format!(
            "expected LON,LAT in degrees, longitude -180 to 180 and latitude -85 to 85, got `{text}`"
        )
    };
    let (lon, lat) = text.split_once(',').ok_or_else(bad)?;
    let (lon, lat) = (
        lon.trim().parse::<f64>().map_err(|_| bad())?,
        lat.trim().parse::<f64>().map_err(|_| bad())?,
    );
    if !(-180.0..=180.0).contains(&lon) || !(-85.0..=85.0).contains(&lat) {
        return Err(bad());
    }
    Ok((lon, lat))
}

/// Arguments of `sprawl metrics`.
#[derive(Debug, Args)]
pub struct MetricsArgs {
    /// The saved world (a world.ron) to measure.
    #[arg(long, value_name = "WORLD")]
    pub load: PathBuf,
    /// Print metrics.json's text instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also draw the street graph over the patches to this PNG.
    #[arg(long, value_name = "FILE")]
    pub graph_png: Option<PathBuf>,
    /// Pixels per patch in the graph picture.
    #[arg(long, value_name = "K", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=32))]
    pub scale: u32,
    /// Draw only this part of the map: X,Y,W,H in patches.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_crop)]
    pub crop: Option<(i32, i32, i32, i32)>,
}

fn parse_crop(text: &str) -> Result<(i32, i32, i32, i32), String> {
    let v: Vec<i32> = text
        .split(',')
        .map(|p| p.trim().parse::<i32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected X,Y,W,H in whole patches, got `{text}`"))?;
    match v[..] {
        [x, y, w, h] if x >= 0 && y >= 0 && w > 0 && h > 0 && w <= 4096 && h <= 4096 => {
            Ok((x, y, w, h))
        }
        _ => Err(format!(
            "expected X,Y,W,H with X, Y at least 0 and W, H from 1 to 4096, got `{text}`"
        )),
    }
}

/// Arguments of `sprawl shot`.
#[derive(Debug, Args)]
pub struct ShotArgs {
    /// Level file (RON) to grow.
    #[arg(long, value_name = "FILE")]
    pub level: PathBuf,
    /// Number of simulation ticks to run before the picture.
    #[arg(long, value_name = "N")]
    pub ticks: u32,
    /// PNG file to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Image size in pixels, as WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "1280x800", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Viewpoint: overview (top-down), oblique (aerial) or street (eye level).
    #[arg(long, value_name = "VIEW", default_value = "oblique")]
    pub view: ShotViewArg,
    /// Seed of the agents' random streams; overrides the level's seed.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Colour the terrain by a data layer, as the game's overlays do.
    #[arg(long, value_name = "LAYER", default_value = "none")]
    pub overlay: OverlayArg,
    /// Leave buildings and roads out (to read an overlay).
    #[arg(long)]
    pub hide_buildings: bool,
    /// Draw the street graph over the city (as the game's Streets section does).
    #[arg(long)]
    pub street_graph: bool,
    /// Render the road mask pass instead (roads white, the rest black,
    /// unlit), once with buildings to --out and once without them to
    /// OUT.no-buildings.png, and print the road share of the frame.
    #[arg(long)]
    pub mask: bool,
}

/// Overlays of `sprawl shot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OverlayArg {
    /// Natural ground colours.
    None,
    /// Land value.
    Value,
    /// Distance to the nearest road.
    RoadDistance,
    /// Building density.
    Density,
    /// Elevation.
    Elevation,
    /// Painted zones, road-style regions and honey.
    Zones,
    /// Every land use in its colour.
    LandUses,
    /// What the land offers industry.
    IndustryValue,
    /// Walk to the nearest park.
    ParkWalk,
    /// Walk to the nearest school.
    SchoolWalk,
    /// Building age, in bins of 1,000 ticks.
    Age,
    /// The lots, each in a colour of its own.
    Lots,
}

/// Viewpoints of `sprawl shot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShotViewArg {
    /// Straight down over the whole city.
    Overview,
    /// From high up at an angle, like an aerial photo.
    Oblique,
    /// From street level near the centre.
    Street,
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 1280x800, got `{text}`"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (16..=8192).contains(n))
            .ok_or_else(|| {
                format!("image sides must be whole numbers from 16 to 8192, got `{text}`")
            })
    };
    Ok((parse(w)?, parse(h)?))
}

/// Arguments of `sprawl run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Level file (RON) to grow.
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "load",
        conflicts_with = "load"
    )]
    pub level: Option<PathBuf>,
    /// Continue a saved world (a world.ron) instead of founding a city from a level.
    #[arg(long, value_name = "WORLD")]
    pub load: Option<PathBuf>,
    /// Number of simulation ticks to run.
    #[arg(long, value_name = "N")]
    pub ticks: u32,
    /// Folder to write map.png, stats.csv, metrics.json and world.ron into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seed of the agents' random streams; overrides the level's seed.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Seed of a generated terrain; overrides the level's terrain seed.
    #[arg(long, value_name = "T", conflicts_with = "load")]
    pub terrain_seed: Option<u32>,
    /// Write a stats.csv row every M ticks.
    #[arg(long, value_name = "M", default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub stats_every: u32,
    /// Pixels per patch in map.png.
    #[arg(long, value_name = "K", default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub scale: u32,
    /// What colours map.png: land use (the paper's palette, hills shaded)
    /// or a data layer (age, density, value, lots, ...).
    #[arg(long, value_name = "C", default_value = "landuse")]
    pub map_colour: MapColour,
    /// Threads the simulation's parallel phases use (default: one per core);
    /// the result is the same for any count.
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u32).range(1..=256))]
    pub threads: Option<u32>,
    /// Print no progress on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Why a command failed; each message is a single line.
#[derive(Debug, Error)]
pub enum CliError {
    /// The level could not be loaded.
    #[error(transparent)]
    Level(#[from] LevelError),
    /// An output file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The output folder could not be created.
    #[error("{path}: cannot create output folder: {source}")]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The command needs something this build lacks.
    #[error("{0}")]
    Unsupported(String),
    /// The game or an offscreen shot failed.
    #[cfg(feature = "gui")]
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// A world file could not be read or written.
    #[error(transparent)]
    Save(#[from] crate::io::save::SaveError),
}

/// Loads a level and founds its city in a fresh headless app.
pub fn city_app(
    level_path: &Path,
    seed: Option<u64>,
    threads: Option<usize>,
) -> Result<App, CliError> {
    let mut level = Level::load(level_path)?;
    for note in &level.notes {
        eprintln!("note: {}: {note}", level_path.display());
    }
    if let Some(s) = seed {
        level.seed = s;
    }
    let app = city_app_from_level(&level, level_path, threads)?;
    if let Some(notes) = app
        .world()
        .get_resource::<crate::sim::setup::TerrainNotes>()
    {
        for note in &notes.0 {
            eprintln!("note: {}: {note}", level_path.display());
        }
    }
    Ok(app)
}

/// Founds `level`'s city in a fresh headless app; `path` names it in errors.
pub fn city_app_from_level(
    level: &Level,
    path: &Path,
    threads: Option<usize>,
) -> Result<App, CliError> {
    let mut app = headless_app(threads);
    crate::io::level::found_level_city(app.world_mut(), level, path)?;
    app.insert_resource(crate::io::save::LevelSource(Some(path.to_path_buf())));
    Ok(app)
}

/// `sprawl shot`: renders the grown city offscreen (needs the `gui` feature).
pub fn shot(args: &ShotArgs) -> Result<(), CliError> {
    #[cfg(feature = "gui")]
    {
        use crate::render::screenshot::{ShotRequest, ShotView, check_out_path};
        check_out_path(&args.out)?;
        if args.mask && (args.hide_buildings || args.street_graph) {
            return Err(CliError::Unsupported(
                "--mask draws roads and buildings itself: leave out --hide-buildings and --street-graph".into(),
            ));
        }
        let view = match args.view {
            ShotViewArg::Overview => ShotView::Overview,
            ShotViewArg::Oblique => ShotView::Oblique,
            ShotViewArg::Street => ShotView::Street,
        };
        crate::render::screenshot::shot(&ShotRequest {
            level: args.level.clone(),
            ticks: args.ticks,
            out: args.out.clone(),
            size: args.size,
            view,
            seed: args.seed,
            overlay: match args.overlay {
                OverlayArg::None => crate::scene::geometry::Overlay::None,
                OverlayArg::Value => crate::scene::geometry::Overlay::LandValue,
                OverlayArg::RoadDistance => crate::scene::geometry::Overlay::RoadDistance,
                OverlayArg::Density => crate::scene::geometry::Overlay::Density,
                OverlayArg::Elevation => crate::scene::geometry::Overlay::Elevation,
                OverlayArg::Zones => crate::scene::geometry::Overlay::Zones,
                OverlayArg::LandUses => crate::scene::geometry::Overlay::LandUses,
                OverlayArg::IndustryValue => crate::scene::geometry::Overlay::IndustryValue,
                OverlayArg::ParkWalk => crate::scene::geometry::Overlay::ParkWalk,
                OverlayArg::SchoolWalk => crate::scene::geometry::Overlay::SchoolWalk,
                OverlayArg::Age => crate::scene::geometry::Overlay::Age,
                OverlayArg::Lots => crate::scene::geometry::Overlay::Lots,
            },
            show_buildings: !args.hide_buildings,
            show_street_graph: args.street_graph,
            mask: args.mask,
        })
        .map(|figures| {
            if let Some(f) = figures {
                println!(
                    "road mask: visible road {:.2} % of the frame ({} of {} pixels); with buildings hidden {:.2} %; buildings leave {:.1} % of it in view",
                    100.0 * f.visible_share(),
                    f.visible,
                    f.pixels,
                    100.0 * f.without_buildings_share(),
                    100.0 * f.unhidden_share()
                );
            }
        })
        .map_err(CliError::from)
    }
    #[cfg(not(feature = "gui"))]
    {
        let _ = args;
        Err(CliError::Unsupported(
            "`sprawl shot` renders in 3D and needs the `gui` feature (build without --no-default-features)".into(),
        ))
    }
}

/// `sprawl run`: grows the city and writes the map, the statistics and the world.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let threads = args.threads.map(|t| t as usize);
    let mut app = match (&args.load, &args.level) {
        (Some(world), _) => {
            let save = crate::io::save::read_save(world)?;
            let mut app = headless_app(threads);
            for note in crate::io::save::load_into(app.world_mut(), save, world)? {
                if !args.quiet {
                    eprintln!("note: {note}");
                }
            }
            app
        }
        (None, Some(level)) => {
            let mut loaded = Level::load(level)?;
            if !args.quiet {
                for note in &loaded.notes {
                    eprintln!("note: {}: {note}", level.display());
                }
            }
            if let Some(s) = args.seed {
                loaded.seed = s;
            }
            if let Some(t) = args.terrain_seed {
                match &mut loaded.terrain {
                    crate::io::level::TerrainSource::Generated(g) => g.seed = t,
                    _ => {
                        return Err(CliError::Unsupported(format!(
                            "--terrain-seed {t} needs a level with generated terrain; {} has a heightmap",
                            level.display()
                        )));
                    }
                }
            }
            let app = city_app_from_level(&loaded, level, threads)?;
            if !args.quiet
                && let Some(notes) = app
                    .world()
                    .get_resource::<crate::sim::setup::TerrainNotes>()
            {
                for note in &notes.0 {
                    eprintln!("note: {}: {note}", level.display());
                }
            }
            app
        }
        (None, None) => unreachable!("clap requires --level or --load"),
    };
    if let Some(seed) = args.seed.filter(|_| args.load.is_some()) {
        return Err(CliError::Unsupported(format!(
            "--seed {seed} cannot change a saved world; it keeps its own random streams"
        )));
    }
    app.world_mut().resource_mut::<StatsHistory>().every = args.stats_every;
    std::fs::create_dir_all(&args.out).map_err(|source| CliError::OutDir {
        path: args.out.clone(),
        source,
    })?;
    // stats.csv is streamed as rows are made; the history kept in memory
    // (and in world.ron) is thinned, the file keeps every row.
    let mut csv = AtomicWriter::create(&args.out.join("stats.csv"))?;
    csv.write(&format!("{}\n", StatsRow::CSV_HEADER))?;
    let mut last_row = None;
    for row in &app.world().resource::<StatsHistory>().rows {
        csv.write(&format!("{}\n", row.csv()))?;
        last_row = Some(row.tick);
    }
    let started = Instant::now();
    let mut last_report = Instant::now();
    for done in 1..=args.ticks {
        step(&mut app, 1);
        let world = app.world();
        let tick = world.resource::<SimClock>().tick;
        if let Some(row) = &world.resource::<StatsHistory>().latest
            && row.tick == tick
        {
            csv.write(&format!("{}\n", row.csv()))?;
            last_row = Some(tick);
        }
        if !args.quiet && (last_report.elapsed().as_secs_f32() >= 1.0 || done == args.ticks) {
            last_report = Instant::now();
            report_progress(&app, done, args.ticks, started);
        }
    }
    let world = app.world();
    let tick = world.resource::<SimClock>().tick;
    if last_row != Some(tick)
        && let Some(row) = row_now(world)
    {
        csv.write(&format!("{}\n", row.csv()))?;
    }
    if args.map_colour == MapColour::Landuse {
        write_map_of(&app, &args.out.join("map.png"), args.scale)?;
    } else {
        write_export_map(
            app.world(),
            &args.out.join("map.png"),
            args.scale as f32,
            args.map_colour,
        )?;
    }
    csv.commit()?;
    let metrics = city_metrics(app.world_mut()).expect("a city was founded or loaded");
    write_metrics(&args.out.join("metrics.json"), &metrics)?;
    crate::io::save::save_world(app.world(), &args.out.join("world.ron"))?;
    if !args.quiet {
        let out = args.out.display();
        eprintln!("wrote {out}/map.png, {out}/stats.csv, {out}/metrics.json and {out}/world.ron");
    }
    Ok(())
}

/// `sprawl export`: grows or loads a city and writes it for other tools.
pub fn export(args: &ExportArgs) -> Result<(), CliError> {
    let mut app = match (&args.load, &args.level) {
        (Some(world), _) => {
            let save = crate::io::save::read_save(world)?;
            let mut app = headless_app(None);
            for note in crate::io::save::load_into(app.world_mut(), save, world)? {
                eprintln!("note: {note}");
            }
            app
        }
        (None, Some(level)) => {
            let mut app = city_app(level, args.seed, None)?;
            let ticks = args.ticks.unwrap_or(0);
            eprintln!("export: growing {} for {ticks} ticks", level.display());
            step(&mut app, ticks);
            app
        }
        (None, None) => unreachable!("clap requires --load or --level"),
    };
    crate::sim::streets::refresh(app.world_mut());
    let world = app.world();
    let grid = world.resource::<crate::sim::grid::PatchGrid>();
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let rect = match args.region {
        None => crate::io::gltf::whole_map(grid),
        Some((x0, y0, x1, y1)) => {
            if x0 < 0 || y0 < 0 || x1 > w || y1 > h {
                return Err(CliError::Unsupported(format!(
                    "--region {x0},{y0},{x1},{y1} is off the {w}x{h} map (expected 0 <= X0 < X1 <= {w} and 0 <= Y0 < Y1 <= {h})"
                )));
            }
            (
                bevy::math::IVec2::new(x0, y0),
                bevy::math::IVec2::new(x1, y1),
            )
        }
    };
    if let Some(path) = &args.geojson {
        let place = crate::io::geojson::Placement {
            origin: args.origin,
            local_metres: args.local_metres,
        };
        crate::io::geojson::write_rect_geojson(
            path,
            grid,
            world.resource::<crate::sim::streets::StreetGraph>(),
            &place,
            rect,
        )?;
        eprintln!("export: wrote {}", path.display());
    }
    if let Some(path) = &args.map {
        write_export_map(world, path, args.scale, args.map_colour)?;
        eprintln!("export: wrote {}", path.display());
    }
    if let Some(path) = &args.gltf {
        let layout = world.resource::<CityLayout>();
        let look = crate::scene::geometry::Look::near(
            world.resource::<SimParams>().max_density,
            layout.water_level,
            world.resource::<crate::sim::SimClock>().tick,
        );
        if args.per_chunk {
            let files = crate::io::gltf::chunk_glbs(
                grid,
                world.resource::<crate::sim::streets::StreetGraph>(),
                rect,
                layout.colour_top(),
                look,
                |k, n| {
                    if k == n || k % 16 == 1 {
                        eprintln!("export: chunk {k} of {n}");
                    }
                },
            );
            let stem = path.with_extension("");
            let stem_name = stem
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let mut index = Vec::new();
            for f in &files {
                let name = format!("{stem_name}_{}_{}.glb", f.chunk.0, f.chunk.1);
                crate::io::atomic::write_atomic(&stem.with_file_name(&name), &f.bytes)?;
                let m = crate::sim::units::METRES_PER_PATCH;
                index.push(serde_json::json!({
                    "file": name,
                    "chunk": [f.chunk.0, f.chunk.1],
                    "patches": { "min": [f.rect.0.x, f.rect.0.y], "max": [f.rect.1.x, f.rect.1.y] },
                    "metres": { "min_x": f.rect.0.x as f32 * m, "min_z": f.rect.0.y as f32 * m,
                                "max_x": f.rect.1.x as f32 * m, "max_z": f.rect.1.y as f32 * m },
                    "triangles": f.summary.triangles,
                }));
            }
            let index_path = stem.with_file_name(format!("{stem_name}_index.json"));
            let text = serde_json::to_string_pretty(&serde_json::json!({
                "format": "sprawl-chunks", "units": "metres, Y up, x east, z south",
                "chunks": index
            }))
            .expect("the index serialises");
            crate::io::atomic::write_atomic(&index_path, text.as_bytes())?;
            eprintln!(
                "export: wrote {} chunk files and {}",
                files.len(),
                index_path.display()
            );
        } else {
            let summary = crate::io::gltf::write_rect_glb(
                path,
                grid,
                world.resource::<crate::sim::streets::StreetGraph>(),
                rect,
                layout.colour_top(),
                look,
            )?;
            eprintln!(
                "export: wrote {} ({} nodes, {} vertices, {} triangles, {:.1} MiB)",
                path.display(),
                summary.nodes,
                summary.vertices,
                summary.triangles,
                summary.bytes as f64 / (1024.0 * 1024.0)
            );
        }
    }
    Ok(())
}

/// Writes `sprawl export --map`: the map at `scale` pixels a patch, coloured by `colour`.
fn write_export_map(
    world: &bevy::prelude::World,
    path: &Path,
    scale: f32,
    colour: MapColour,
) -> Result<(), CliError> {
    use crate::scene::geometry::{Overlay, overlay_colour};
    let grid = world.resource::<PatchGrid>();
    let layout = world.resource::<CityLayout>();
    let params = world.resource::<SimParams>();
    let side = (grid.width().max(grid.height()) as f32 * scale).ceil() as u32;
    if side > crate::io::map::MAX_MAP_SIDE {
        return Err(CliError::Unsupported(format!(
            "--map at --scale {scale} would be {side} pixels a side (at most {}); lower --scale",
            crate::io::map::MAX_MAP_SIDE
        )));
    }
    let overlay = match colour {
        MapColour::Landuse => Overlay::None,
        MapColour::Value => Overlay::LandValue,
        MapColour::RoadDistance => Overlay::RoadDistance,
        MapColour::Density => Overlay::Density,
        MapColour::Elevation => Overlay::Elevation,
        MapColour::Zones => Overlay::Zones,
        MapColour::LandUses => Overlay::LandUses,
        MapColour::IndustryValue => Overlay::IndustryValue,
        MapColour::ParkWalk => Overlay::ParkWalk,
        MapColour::SchoolWalk => Overlay::SchoolWalk,
        MapColour::Age => Overlay::Age,
        MapColour::Lots => Overlay::Lots,
    };
    let now = world
        .get_resource::<crate::sim::SimClock>()
        .map_or(0, |c| c.tick);
    let ctx = crate::sim::value::ValueContext::new(grid, params, layout);
    let img = crate::io::map::render_scaled(grid, scale, |i| {
        overlay_colour(&ctx, overlay, i, now).unwrap_or_else(|| {
            crate::scene::palette::patch_colour(
                grid,
                i,
                layout.colour_top(),
                layout.colour_floor(),
                params.max_density,
            )
        })
    });
    crate::io::atomic::write_atomic(path, &crate::io::map::encode_png(&img))?;
    Ok(())
}

/// Largest street-graph picture `sprawl metrics --graph-png` draws, pixels.
pub const MAX_PICTURE_PIXELS: u64 = 1 << 28;

/// `sprawl metrics`: measures a saved world and prints the figures.
pub fn metrics(args: &MetricsArgs) -> Result<(), CliError> {
    let save = crate::io::save::read_save(&args.load)?;
    let mut app = headless_app(Some(1));
    for note in crate::io::save::load_into(app.world_mut(), save, &args.load)? {
        eprintln!("note: {note}");
    }
    let metrics = city_metrics(app.world_mut()).expect("a world was loaded");
    if let Some(path) = &args.graph_png {
        let world = app.world();
        let grid = world.resource::<crate::sim::grid::PatchGrid>();
        let (w, h) = args
            .crop
            .map_or((grid.width() as u64, grid.height() as u64), |c| {
                (
                    c.2.min(grid.width() as i32) as u64,
                    c.3.min(grid.height() as i32) as u64,
                )
            });
        let pixels = w * h * (args.scale as u64).pow(2);
        if pixels > MAX_PICTURE_PIXELS {
            return Err(CliError::Unsupported(format!(
                "--graph-png at --scale {} would be {pixels} pixels (at most {MAX_PICTURE_PIXELS}); lower --scale or give --crop",
                args.scale
            )));
        }
        let crop = args
            .crop
            .map(|(x, y, w, h)| (bevy::math::IVec2::new(x, y), bevy::math::IVec2::new(w, h)));
        let img = crate::io::map::render_street_graph(
            world.resource::<crate::sim::grid::PatchGrid>(),
            world.resource::<crate::sim::streets::StreetGraph>(),
            args.scale,
            crop,
        );
        crate::io::atomic::write_atomic(path, &crate::io::map::encode_png(&img))?;
    }
    if args.json {
        print!("{}", crate::io::metrics::to_json(&metrics));
    } else {
        print!("{}", crate::io::metrics::to_text(&metrics));
    }
    Ok(())
}

fn report_progress(app: &App, done: u32, total: u32, started: Instant) {
    let stats = app.world().resource::<CityStats>();
    let secs = started.elapsed().as_secs_f32().max(1e-3);
    eprintln!(
        "tick {done}/{total} ({:.0}%)  roads {}  buildings {}  population {}  {:.0} ticks/s",
        100.0 * done as f32 / total.max(1) as f32,
        stats.road_patches,
        stats.buildings.iter().sum::<u32>(),
        stats.total_population(),
        done as f32 / secs
    );
}

/// Writes the top-down map of the app's city to `path`.
pub fn write_map_of(app: &App, path: &Path, scale: u32) -> Result<(), CliError> {
    let world = app.world();
    let grid = world.resource::<PatchGrid>();
    let layout = world.resource::<CityLayout>();
    let params = world.resource::<SimParams>();
    write_map(
        path,
        grid,
        layout.colour_top(),
        layout.colour_floor(),
        params.max_density,
        scale,
    )?;
    Ok(())
}
