//! `sprawl bench`: grows a large city and measures simulation speed, memory
//! and the cost of building the 3D geometry (full build, one dirty chunk).
//! Targets live here, never in timed tests.

use std::path::PathBuf;
use std::time::Instant;

use crate::cli::{CliError, city_app_from_level};
use crate::io::level::{GeneratedTerrain, Level, TerrainSource};
use bevy::math::{IVec2, Vec3};

use crate::scene::cache::ChunkCache;
use crate::scene::geometry::{self, Detail, MeshData};
use crate::sim::agents::AgentCounts;
use crate::sim::grid::PatchGrid;
use crate::sim::params::SimParams;
use crate::sim::stats::CityStats;
use crate::sim::step;

/// What to benchmark.
#[derive(Clone, Debug, clap::Args)]
pub struct BenchArgs {
    /// Grid side of the generated benchmark map (ignored with --level).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Ticks to grow.
    #[arg(long, default_value_t = 3000)]
    pub ticks: u32,
    /// Benchmark this level instead of a generated map.
    #[arg(long, value_name = "FILE")]
    pub level: Option<PathBuf>,
    /// Agents per kind are the defaults times this factor (with the generated map).
    #[arg(long, default_value_t = 8.0)]
    pub agent_scale: f32,
    /// Threads the simulation's parallel phases use (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Instead: grow a 256x256 city, then put every count and radius at the
    /// top of its range at once and report the slowest tick.
    #[arg(long)]
    pub worst_case: bool,
}

/// Longest a worst-case tick may take (the dev profile's target, milliseconds).
const WORST_CASE_LIMIT_MS: f64 = 100.0;

/// Ticks the worst case is timed over, after the grown city switches to maxima.
const WORST_CASE_TICKS: u32 = 200;

/// `sprawl bench --worst-case`: the work one tick can take with every count
/// and radius at its maximum at once, on a grown 256x256 city.
fn worst_case(args: &BenchArgs) -> Result<(), CliError> {
    let mut level = bench_level(256, 1.0);
    // Founding-time radii at their maxima too.
    for mut f in level.params.fields_mut() {
        if !f.live {
            set_to_max(&mut f);
        }
    }
    let mut app = city_app_from_level(&level, std::path::Path::new("<bench>"), args.threads)?;
    let grow = args.ticks.min(3000);
    step(&mut app, grow);
    {
        let mut params = app.world_mut().resource_mut::<SimParams>();
        for mut f in params.fields_mut() {
            if f.group != crate::sim::params::ParamGroup::Value {
                set_to_max(&mut f);
            }
        }
        params.validate().map_err(CliError::Unsupported)?;
    }
    let t = Instant::now();
    step(&mut app, 1);
    let first_ms = t.elapsed().as_secs_f64() * 1000.0;
    let mut times = Vec::new();
    for _ in 0..WORST_CASE_TICKS {
        let t = Instant::now();
        step(&mut app, 1);
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    let agents: u32 = app.world().resource::<AgentCounts>().0.iter().sum();
    let stats = app.world().resource::<CityStats>();
    let slowest = times.iter().copied().fold(first_ms, f64::max);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let p99 = sorted[(sorted.len() * 99 / 100).min(sorted.len() - 1)];
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let profile = if cfg!(debug_assertions) {
        "dev"
    } else {
        "release"
    };
    println!(
        "worst case         256x256 grown {grow} ticks, then every count and radius at its maximum"
    );
    println!("profile            {profile}");
    println!("agents             {agents}");
    println!(
        "city               {} road patches, {} buildings",
        stats.road_patches,
        stats.buildings.iter().sum::<u32>()
    );
    print_profile(app.world());
    println!("first tick         {first_ms:.1} ms (with the births)");
    println!(
        "slowest tick       {slowest:.1} ms of {} (99th percentile {p99:.1} ms, mean {mean:.1} ms); limit {WORST_CASE_LIMIT_MS} ms",
        WORST_CASE_TICKS + 1
    );
    if slowest > WORST_CASE_LIMIT_MS {
        return Err(CliError::Unsupported(format!(
            "the worst case took {slowest:.1} ms a tick, over the limit of {WORST_CASE_LIMIT_MS} ms"
        )));
    }
    Ok(())
}

/// Prints the threads and each rule set's planning and committing time.
fn print_profile(world: &bevy::prelude::World) {
    let profile = world.resource::<crate::sim::parallel::TickProfile>();
    let threads = world
        .get_resource::<crate::sim::parallel::SimThreads>()
        .map_or(0, |t| t.0);
    println!("threads            {threads}");
    for (k, name) in ["extenders", "connectors", "developers"].iter().enumerate() {
        println!(
            "{name:<18} planning {:.2} s, committing {:.2} s; {} plans, {:.1} % made again after a conflict; {} ticks planned one agent after another",
            profile.plan_seconds[k],
            profile.commit_seconds[k],
            profile.plans[k],
            100.0 * profile.replans[k] as f64 / profile.plans[k].max(1) as f64,
            profile.sequential_ticks[k]
        );
    }
}

fn set_to_max(f: &mut crate::sim::params::ParamField<'_>) {
    use crate::sim::params::ParamSlot;
    match &mut f.slot {
        ParamSlot::U32(v) => **v = f.max as u32,
        ParamSlot::U16(v) => **v = f.max as u16,
        ParamSlot::F32(v) => **v = f.max,
        ParamSlot::Bool(v) => **v = true,
    }
}

/// The benchmark's level: hills, water, one seed in the middle, many agents.
pub fn bench_level(size: u32, agent_scale: f32) -> Level {
    let d = SimParams::default();
    let scale = |n: u32| ((n as f32) * agent_scale).round() as u32;
    Level {
        name: format!("bench {size}x{size}"),
        size: (size, size),
        seed: 1,
        terrain: TerrainSource::Generated(GeneratedTerrain {
            seed: 7,
            frequency: 3.0,
            water_level: 0.22,
            ..Default::default()
        }),
        city_seeds: vec![(size as i32 / 2, size as i32 / 2)],
        params: SimParams {
            extenders: scale(d.extenders),
            connectors: scale(d.connectors),
            residential_developers: scale(d.residential_developers),
            commercial_developers: scale(d.commercial_developers),
            ..d
        },
        ..Default::default()
    }
}

/// Runs the benchmark and prints its figures on stdout.
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    if args.worst_case {
        return worst_case(args);
    }
    let level = match &args.level {
        Some(path) => Level::load(path)?,
        None => bench_level(args.size, args.agent_scale),
    };
    let mut app = city_app_from_level(&level, std::path::Path::new("<bench>"), args.threads)?;
    let started = Instant::now();
    step(&mut app, args.ticks);
    let secs = started.elapsed().as_secs_f64();
    let world = app.world();
    let agents: u32 = world.resource::<AgentCounts>().0.iter().sum();
    let stats = world.resource::<CityStats>();
    let grid = world.resource::<PatchGrid>();
    let max_density = world.resource::<SimParams>().max_density;
    let water_level = world
        .resource::<crate::sim::setup::CityLayout>()
        .water_level;
    println!("map                {}x{}", grid.width(), grid.height());
    println!("agents             {agents}");
    println!(
        "ticks              {} in {:.2} s ({:.0} ticks/s)",
        args.ticks,
        secs,
        args.ticks as f64 / secs
    );
    println!(
        "agent-steps/s      {:.0}",
        agents as f64 * args.ticks as f64 / secs
    );
    print_profile(world);
    println!(
        "city               {} road patches, {} buildings, population {}",
        stats.road_patches,
        stats.buildings.iter().sum::<u32>(),
        stats.total_population()
    );
    println!(
        "grid memory        {:.1} MiB",
        grid_bytes(grid) as f64 / (1024.0 * 1024.0)
    );
    let graph = world.resource::<crate::sim::streets::StreetGraph>();
    let t = Instant::now();
    let rebuilt = crate::sim::streets::StreetGraph::build(grid);
    let rebuild_ms = t.elapsed().as_secs_f64() * 1000.0;
    println!(
        "street graph       {} nodes, {} edges; {} updates took {:.0} ms ({:.1} % of the run, {:.0} us a tick); a full rebuild {rebuild_ms:.0} ms",
        rebuilt.node_count(),
        rebuilt.edge_count(),
        graph.updates,
        graph.update_seconds * 1000.0,
        100.0 * graph.update_seconds / secs,
        graph.update_seconds * 1e6 / args.ticks.max(1) as f64
    );

    let layout = world.resource::<crate::sim::setup::CityLayout>();
    let now = world.resource::<crate::sim::SimClock>().tick;
    let look = geometry::Look::near(max_density, water_level, now);
    // The first build of the view: every chunk's near and far meshes
    // (through fresh caches, merged) and its trees.
    let t = Instant::now();
    let (cw, ch) = grid.chunk_counts();
    let mut chunks = Vec::new();
    let mut far_meshes = Vec::new();
    let mut trees = 0;
    for c in (0..ch).flat_map(|cy| (0..cw).map(move |cx| (cx, cy))) {
        let (lo, hi) = geometry::chunk_rect(grid, c);
        let mut cache = Default::default();
        let [near, far] = geometry::rect_lods_cached(grid, graph, lo, hi, look, &mut cache).lods;
        chunks.push((c, near.mesh));
        far_meshes.push(far.mesh);
        trees += cache.trees().len();
    }
    let full_ms = t.elapsed().as_secs_f64() * 1000.0;
    let triangles: usize = chunks.iter().map(|(_, m)| m.triangles()).sum();
    let far: usize = far_meshes.iter().map(|m| m.triangles()).sum();
    let drawn = chunks.iter().filter(|(_, m)| !m.is_empty()).count();
    println!(
        "mesh full build    {full_ms:.1} ms for {} chunks, as the view's first build (near and far meshes through fresh caches, merged; trees placed)",
        chunks.len()
    );
    println!("city triangles     {triangles} near detail, {far} far");
    // The view's entities (see render::city): the terrain, the sea where
    // there is one, the lakes where there are any, a near and a far mesh
    // per chunk with roads or buildings, and a tree per tree.
    let size = IVec2::new(grid.width() as i32, grid.height() as i32);
    let water = usize::from(grid.has_sea(water_level))
        + usize::from(!geometry::lake_mesh(grid, IVec2::ZERO, size, water_level).is_empty());
    println!(
        "mesh entities      {} ({drawn} chunks with roads or buildings, a near and a far mesh each; terrain; {water} of water) and {trees} trees, each an instance of one of two meshes",
        2 * drawn + 1 + water
    );
    in_view(grid, graph, layout, &chunks, &far_meshes);
    let busiest = chunks
        .iter()
        .max_by_key(|(_, m)| m.triangles())
        .map(|(c, _)| *c)
        .unwrap_or((0, 0));
    dirty_chunk(grid, graph, busiest, look);
    Ok(())
}

/// The axis-aligned box of a mesh's vertices.
fn bounds(mesh: &MeshData) -> (Vec3, Vec3) {
    mesh.positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(Vec3::from(*p)), hi.max(Vec3::from(*p))),
    )
}

/// Prints what the game's default camera sees of the city: the chunk
/// meshes in its frustum at the detail their distance gives (as the
/// view's visibility ranges pick it, by the distance to the mesh's box's
/// centre), the trees within their range, and the terrain.
fn in_view(
    grid: &PatchGrid,
    graph: &crate::sim::streets::StreetGraph,
    layout: &crate::sim::setup::CityLayout,
    near: &[((u32, u32), MeshData)],
    far: &[MeshData],
) {
    use crate::scene::camera::{LOD_DISTANCE, TREE_DISTANCE, WINDOW, default_orbit};
    let orbit = default_orbit(grid, layout);
    let eye = orbit.eye();
    let frustum = orbit.frustum(WINDOW.0 as f32 / WINDOW.1 as f32);
    let (mut near_tris, mut far_tris, mut near_n, mut far_n) = (0, 0, 0, 0);
    for ((_, n), f) in near.iter().zip(far) {
        if n.is_empty() {
            continue;
        }
        let (lo, hi) = bounds(n);
        if eye.distance((lo + hi) / 2.0) < LOD_DISTANCE && frustum.intersects(lo, hi) {
            near_tris += n.triangles();
            near_n += 1;
        }
        let (lo, hi) = bounds(f);
        if eye.distance((lo + hi) / 2.0) >= LOD_DISTANCE && frustum.intersects(lo, hi) {
            far_tris += f.triangles();
            far_n += 1;
        }
    }
    let tree_tris = [false, true].map(|c| crate::scene::streets::tree_mesh(c).triangles());
    let (mut trees, mut tree_total) = (0, 0);
    for (c, _) in near {
        let (lo, hi) = geometry::chunk_rect(grid, *c);
        for tree in crate::scene::streets::trees(grid, graph, lo, hi) {
            let (at, _) = crate::scene::streets::tree_scale(&tree);
            if eye.distance(at) < TREE_DISTANCE && frustum.intersects(at, at) {
                trees += 1;
                tree_total += tree_tris[usize::from(tree.conifer)];
            }
        }
    }
    // The view's terrain is one mesh over the whole map (see render::city).
    let step = geometry::view_terrain_step(grid);
    let terrain = 2 * (grid.width() / step) as usize * (grid.height() / step) as usize;
    println!(
        "in view            default camera ({}x{}, {:.0} units from the first seed): {} triangles: {near_tris} in {near_n} near chunk meshes, {far_tris} in {far_n} far ones, {tree_total} in {trees} trees (by their roots), {terrain} in the whole terrain mesh",
        WINDOW.0,
        WINDOW.1,
        orbit.distance,
        near_tris + far_tris + tree_total + terrain
    );
}

/// Prints what a dirty chunk costs to rebuild as the view rebuilds it
/// (its near and far meshes and its trees), for the chunk with the most
/// triangles: when one building on it is raised a storey (the pieces
/// kept from the last rebuild give the rest), when it is drawn from
/// nothing (a chunk seen the first time), and at a step of weathering
/// (every building drawn again, the roads kept).
fn dirty_chunk(
    grid: &PatchGrid,
    graph: &crate::sim::streets::StreetGraph,
    chunk: (u32, u32),
    look: geometry::Look,
) {
    let (lo, hi) = geometry::chunk_rect(grid, chunk);
    let mut grid = grid.clone();
    let mut cache = crate::scene::cache::ChunkCache::default();
    // As the view does it: both levels of detail, each merged into one
    // mesh, and the trees placed where what they stand on changed; returns
    // the pieces drawn again.
    let rebuild = |grid: &PatchGrid, look: geometry::Look, cache: &mut ChunkCache| {
        std::hint::black_box(geometry::rect_lods_cached(grid, graph, lo, hi, look, cache));
        cache.lods[0].misses + cache.lods[1].misses
    };
    rebuild(&grid, look, &mut cache);
    let pieces = cache.lods[0].len() + cache.lods[1].len();
    // The median of `ROUNDS` timings of `f` (this machine's speed wanders
    // from run to run; the median keeps one slow round out).
    const ROUNDS: usize = 41;
    let median = |f: &mut dyn FnMut(usize)| -> f64 {
        let mut times: Vec<f64> = (0..ROUNDS)
            .map(|k| {
                let t = Instant::now();
                f(k);
                t.elapsed().as_secs_f64() * 1000.0
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[ROUNDS / 2]
    };
    // The first building of the chunk whose storeys can change.
    let building = (lo.y..hi.y)
        .flat_map(|y| (lo.x..hi.x).map(move |x| IVec2::new(x, y)))
        .find_map(|p| {
            let i = grid.index(p);
            let plot = grid.plot_at(i)?;
            (plot.first_patch() == p && !plot.land_use.is_open()).then_some(*plot)
        });
    let mut drawn = 0;
    let raised = building.map(|plot| {
        let patches: Vec<usize> = plot.patches().map(|q| grid.index(q)).collect();
        let d = grid.density[patches[0]];
        let up = if d < look.max_density { d + 1 } else { d - 1 };
        median(&mut |k| {
            for &i in &patches {
                grid.density[i] = if k % 2 == 0 { up } else { d };
            }
            drawn = rebuild(&grid, look, &mut cache);
        })
    });
    let unchanged = median(&mut |_| {
        rebuild(&grid, look, &mut cache);
    });
    let cold = median(&mut |_| {
        std::hint::black_box(geometry::rect_parts(&grid, graph, lo, hi, look).merged());
        std::hint::black_box(
            geometry::rect_parts(&grid, graph, lo, hi, look.at(Detail::Far)).merged(),
        );
        std::hint::black_box(crate::scene::streets::trees(&grid, graph, lo, hi));
    });
    let step = crate::scene::buildings::WEATHER_STEP_TICKS;
    let mut weathered = 0;
    let weathering = median(&mut |k| {
        let now = look.now + if k % 2 == 0 { step } else { 0 };
        weathered = rebuild(&grid, geometry::Look { now, ..look }, &mut cache);
    });
    println!(
        "mesh dirty chunk   busiest chunk {chunk:?} ({pieces} pieces, near and far), rebuilt as the view does (both meshes merged; trees placed again only where their land changed), median of {ROUNDS}:"
    );
    match raised {
        Some(ms) => println!(
            "                   {ms:.3} ms with one building raised a storey ({drawn} pieces drawn again)"
        ),
        None => println!("                   (no building on it to raise)"),
    }
    println!(
        "                   {unchanged:.3} ms unchanged; {cold:.3} ms drawn cold (no cache); {weathering:.3} ms at a step of weathering ({weathered} pieces drawn again)"
    );
}

fn grid_bytes(grid: &PatchGrid) -> usize {
    let n = grid.len();
    // elevation f32 + value f32 + water bool + 4 u16 stamps + density u16 + plot u32 + tick u32 + 4 u8 layers
    n * (4 + 4 + 1 + 2 * 4 + 2 + 4 + 4 + 4)
        + grid.plots.len() * std::mem::size_of::<crate::sim::grid::Plot>()
        + grid.road_patches.len() * 4
}
