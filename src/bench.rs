//! `sprawl bench`: grows a large city and measures simulation speed, memory
//! and the cost of building the 3D geometry (full build, one dirty chunk).
//! Targets live here, never in timed tests.

use std::path::PathBuf;
use std::time::Instant;

use crate::cli::{CliError, city_app_from_level};
use crate::io::level::{GeneratedTerrain, Level, TerrainSource};
use crate::scene::geometry;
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
            "{name:<18} planning {:.2} s, committing {:.2} s; {} plans, {:.1} % made again after a conflict",
            profile.plan_seconds[k],
            profile.commit_seconds[k],
            profile.plans[k],
            100.0 * profile.replans[k] as f64 / profile.plans[k].max(1) as f64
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

    let t = Instant::now();
    let chunks = geometry::all_chunks(grid, graph, max_density, water_level);
    let full_ms = t.elapsed().as_secs_f64() * 1000.0;
    let triangles: usize = chunks.iter().map(|(_, m)| m.triangles()).sum();
    let (busiest, _) = chunks
        .iter()
        .max_by_key(|(_, m)| m.triangles())
        .map(|(c, m)| (*c, m.triangles()))
        .unwrap_or(((0, 0), 0));
    let t = Instant::now();
    let rounds = 20;
    for _ in 0..rounds {
        std::hint::black_box(geometry::chunk_mesh(
            grid,
            graph,
            busiest,
            max_density,
            water_level,
        ));
    }
    let chunk_ms = t.elapsed().as_secs_f64() * 1000.0 / rounds as f64;
    println!(
        "mesh full build    {full_ms:.1} ms for {} chunks",
        chunks.len()
    );
    println!("mesh dirty chunk   {chunk_ms:.2} ms (busiest chunk, near detail)");
    // The far level of detail (plain blocks), which chunks beyond the
    // view's LOD distance draw: the view builds both for every chunk.
    let t = Instant::now();
    let far: usize = chunks
        .iter()
        .map(|(c, _)| {
            geometry::chunk_mesh_at(
                grid,
                graph,
                *c,
                max_density,
                water_level,
                geometry::Detail::Far,
            )
            .triangles()
        })
        .sum();
    let far_ms = t.elapsed().as_secs_f64() * 1000.0;
    let drawn = chunks.iter().filter(|(_, m)| !m.is_empty()).count();
    println!("city triangles     {triangles} near detail, {far} far ({far_ms:.1} ms to build)");
    println!(
        "mesh entities      {} (a near and a far mesh for each of {drawn} chunks with roads or buildings, terrain, water)",
        2 * drawn + 2
    );
    Ok(())
}

fn grid_bytes(grid: &PatchGrid) -> usize {
    let n = grid.len();
    // elevation f32 + value f32 + water bool + 4 u16 stamps + density u16 + plot u32 + tick u32 + 4 u8 layers
    n * (4 + 4 + 1 + 2 * 4 + 2 + 4 + 4 + 4)
        + grid.plots.len() * std::mem::size_of::<crate::sim::grid::Plot>()
        + grid.road_patches.len() * 4
}
