//! `sprawl batch`: many cities at once. One city per agent seed, each grown
//! by its own `sprawl run` process (so a batch uses every core, and a crash
//! stays in its seed), then a summary of their final statistics and
//! `metrics.json` figures with the mean, standard deviation and 10th and
//! 90th percentiles of every figure.
//!
//! `--shard I/N` runs every N-th seed of the range, so that the array jobs of
//! a cluster scheduler (Slurm, Kubernetes indexed jobs) split one batch over
//! machines; `--merge DIR...` joins the shards' rows into one summary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use clap::Args;

use crate::cli::CliError;
use crate::io::atomic::write_atomic;
use crate::io::metrics::read_metrics;
use crate::sim::city_metrics::CityMetrics;
use crate::sim::stats::StatsRow;

/// Arguments of `sprawl batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Level file (RON) every city grows from.
    #[arg(long, value_name = "FILE", required_unless_present = "merge")]
    pub level: Option<PathBuf>,
    /// Agent seeds, as A..B (both included).
    #[arg(long, value_name = "A..B", value_parser = parse_seeds, required_unless_present = "merge")]
    pub seeds: Option<(u64, u64)>,
    /// Vary a generated terrain's seed with the agent seed (terrain seed = agent seed).
    #[arg(long)]
    pub terrain_seeds: bool,
    /// Ticks each city runs.
    #[arg(long, value_name = "N", required_unless_present = "merge")]
    pub ticks: Option<u32>,
    /// Folder for the cities (DIR/seed-S/) and the summary.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Cities grown at once (default: one per core).
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Run only the seeds whose position in the range, modulo N, is I (I from 0).
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(u32, u32)>,
    /// A stats.csv row every M ticks, in each city.
    #[arg(long, value_name = "M", default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    pub stats_every: u32,
    /// Instead of growing cities: join the summaries found in these folders
    /// (the shards of one batch) into OUT/summary.csv.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["level", "seeds", "ticks", "shard"])]
    pub merge: Vec<PathBuf>,
}

fn parse_seeds(text: &str) -> Result<(u64, u64), String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("expected A..B such as 1..8, got `{text}`"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u64>()
            .map_err(|_| format!("seeds must be whole numbers, got `{text}`"))
    };
    let (a, b) = (parse(a)?, parse(b)?);
    if b < a || b - a >= MAX_SEEDS {
        return Err(format!(
            "the range {a}..{b} must run upwards and hold at most {MAX_SEEDS} seeds"
        ));
    }
    Ok((a, b))
}

fn parse_shard(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected I/N with 0 <= I < N, such as 0/4, got `{text}`");
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n) = (
        i.trim().parse::<u32>().map_err(|_| bad())?,
        n.trim().parse::<u32>().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Most seeds one batch may hold.
pub const MAX_SEEDS: u64 = 100_000;

/// The figures of a summary, after the seed columns: those of the last
/// row of `stats.csv`, then those of `metrics.json`.
fn figure_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = StatsRow::CSV_HEADER.split(',').collect();
    names.extend(CityMetrics::figure_names());
    names
}

/// One city's final figures.
#[derive(Clone, Debug)]
struct SeedRow {
    seed: u64,
    terrain_seed: Option<u32>,
    figures: Vec<f64>,
}

impl SeedRow {
    /// Equal figure for figure (bit for bit, so a missing figure equals itself).
    fn same(&self, other: &SeedRow) -> bool {
        self.seed == other.seed
            && self.terrain_seed == other.terrain_seed
            && self.figures.len() == other.figures.len()
            && self
                .figures
                .iter()
                .zip(&other.figures)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// `sprawl batch`.
pub fn batch(args: &BatchArgs) -> Result<(), CliError> {
    std::fs::create_dir_all(&args.out).map_err(|source| CliError::OutDir {
        path: args.out.clone(),
        source,
    })?;
    if !args.merge.is_empty() {
        return merge(&args.merge, &args.out);
    }
    let (level, (a, b), ticks) = match (&args.level, args.seeds, args.ticks) {
        (Some(l), Some(s), Some(t)) => (l, s, t),
        _ => unreachable!("clap requires --level, --seeds and --ticks without --merge"),
    };
    // Checked once here, so a bad level is one line, not one per seed.
    let loaded = crate::io::level::Level::load(level)?;
    if args.terrain_seeds
        && !matches!(
            loaded.terrain,
            crate::io::level::TerrainSource::Generated(_)
        )
    {
        return Err(CliError::Unsupported(format!(
            "--terrain-seeds needs a level with generated terrain; {} has a heightmap",
            level.display()
        )));
    }
    let seeds: Vec<u64> = (a..=b)
        .enumerate()
        .filter(|(k, _)| {
            args.shard
                .is_none_or(|(i, n)| *k as u64 % n as u64 == i as u64)
        })
        .map(|(_, s)| s)
        .collect();
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |j| j as usize,
    );
    let exe = std::env::current_exe().map_err(|e| {
        CliError::Unsupported(format!("cannot find the sprawl executable to run: {e}"))
    })?;
    let mut running: Vec<(u64, Child)> = Vec::new();
    let mut queue = seeds.iter().copied();
    let mut failed = Vec::new();
    let mut done = 0;
    loop {
        while running.len() < jobs {
            let Some(seed) = queue.next() else { break };
            let mut cmd = Command::new(&exe);
            cmd.arg("run")
                .arg("--level")
                .arg(level)
                .args(["--seed", &seed.to_string()])
                .args(["--ticks", &ticks.to_string()])
                .args(["--stats-every", &args.stats_every.to_string()])
                .args(["--threads", "1", "--quiet", "--out"])
                .arg(args.out.join(format!("seed-{seed}")))
                .stdout(Stdio::null())
                .stderr(Stdio::piped());
            if args.terrain_seeds {
                cmd.args(["--terrain-seed", &terrain_seed(seed).to_string()]);
            }
            let child = cmd.spawn().map_err(|e| {
                CliError::Unsupported(format!("cannot start {}: {e}", exe.display()))
            })?;
            running.push((seed, child));
        }
        if running.is_empty() {
            break;
        }
        let (seed, child) = running.remove(0);
        let output = child
            .wait_with_output()
            .map_err(|e| CliError::Unsupported(format!("seed {seed}: lost its process: {e}")))?;
        done += 1;
        if output.status.success() {
            eprintln!("batch: seed {seed} done ({done}/{})", seeds.len());
        } else {
            let why = String::from_utf8_lossy(&output.stderr);
            let line = why.lines().last().unwrap_or("failed");
            let line = line.trim_start_matches("error: ").to_string();
            eprintln!("batch: seed {seed} failed: {line}");
            failed.push(format!("seed {seed}: {line}"));
        }
    }
    let mut rows = Vec::new();
    for &seed in &seeds {
        let dir = args.out.join(format!("seed-{seed}"));
        let read = last_row(&dir.join("stats.csv")).and_then(|figures| {
            read_metrics(&dir.join("metrics.json"))
                .map(|m| (figures, m))
                .map_err(|e| e.to_string())
        });
        if let Err(why) = &read
            && !failed
                .iter()
                .any(|f: &String| f.starts_with(&format!("seed {seed}:")))
        {
            eprintln!("batch: seed {seed}: {why}");
            failed.push(format!("seed {seed}: {why}"));
        }
        if let Ok((mut figures, metrics)) = read {
            figures.extend(metrics.figures().into_iter().map(|(_, v)| v));
            rows.push(SeedRow {
                seed,
                terrain_seed: args.terrain_seeds.then(|| terrain_seed(seed)),
                figures,
            });
        }
    }
    let name = match args.shard {
        Some((i, n)) => format!("summary-{i}-of-{n}.csv"),
        None => "summary.csv".to_string(),
    };
    let path = args.out.join(&name);
    write_atomic(&path, summary_csv(&rows).as_bytes())?;
    eprintln!("batch: wrote {} ({} cities)", path.display(), rows.len());
    if !failed.is_empty() {
        return Err(CliError::Unsupported(format!(
            "{} of {} cities failed: {}",
            failed.len(),
            seeds.len(),
            failed.join("; ")
        )));
    }
    Ok(())
}

/// The terrain seed a batch with `--terrain-seeds` gives agent seed `seed`.
fn terrain_seed(seed: u64) -> u32 {
    seed as u32
}

/// The figures of the last row of a `stats.csv`.
fn last_row(path: &Path) -> Result<Vec<f64>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let line = text
        .lines()
        .skip(1)
        .last()
        .ok_or_else(|| format!("{}: no rows", path.display()))?;
    line.split(',')
        .map(|v| {
            v.parse::<f64>()
                .map_err(|_| format!("{}: `{v}` is not a number", path.display()))
        })
        .collect()
}

/// The `p`-quantile (0..1) of sorted values, interpolated linearly.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The summary: a row per seed, then mean, sd (sample), p10 and p90 per figure.
fn summary_csv(rows: &[SeedRow]) -> String {
    let names = figure_names();
    let mut out = format!("seed,terrain_seed,{}\n", names.join(","));
    for r in rows {
        // Seed rows keep every digit, so merged shards recompute the same statistics.
        let figures: Vec<String> = r.figures.iter().map(|v| exact(*v)).collect();
        out.push_str(&format!(
            "{},{},{}\n",
            r.seed,
            r.terrain_seed.map_or(String::new(), |t| t.to_string()),
            figures.join(",")
        ));
    }
    let n = rows.len();
    let column = |k: usize| -> Vec<f64> {
        // A figure a city has no value for (NaN) is left out of its statistics.
        let mut v: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.figures.get(k).copied())
            .filter(|v| !v.is_nan())
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let stats: [(&str, Box<dyn Fn(&[f64]) -> f64>); 4] = [
        (
            "mean",
            Box::new(|v: &[f64]| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            }),
        ),
        (
            "sd",
            Box::new(|v: &[f64]| {
                if v.len() < 2 {
                    return if v.is_empty() { f64::NAN } else { 0.0 };
                }
                let m = v.iter().sum::<f64>() / v.len() as f64;
                (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
            }),
        ),
        ("p10", Box::new(|v: &[f64]| quantile(v, 0.1))),
        ("p90", Box::new(|v: &[f64]| quantile(v, 0.9))),
    ];
    if n > 0 {
        for (name, f) in &stats {
            let values: Vec<String> = (0..names.len()).map(|k| fmt(f(&column(k)))).collect();
            out.push_str(&format!("{name},,{}\n", values.join(",")));
        }
    }
    out
}

/// `v` with every digit it needs to read back exactly (empty for NaN).
fn exact(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v}")
    }
}

fn fmt(v: f64) -> String {
    if v.is_nan() {
        return String::new();
    }
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        format!("{v:.4}")
    }
}

/// Reads the per-seed rows of the summaries in `dirs` and writes one summary to `out`.
fn merge(dirs: &[PathBuf], out: &Path) -> Result<(), CliError> {
    let mut rows: BTreeMap<u64, SeedRow> = BTreeMap::new();
    let expected = format!("seed,terrain_seed,{}", figure_names().join(","));
    for dir in dirs {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| {
                CliError::Unsupported(format!("{}: cannot read folder: {e}", dir.display()))
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("summary") && n.ends_with(".csv"))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(CliError::Unsupported(format!(
                "{}: no summary*.csv to merge",
                dir.display()
            )));
        }
        for file in files {
            let text = std::fs::read_to_string(&file).map_err(|e| {
                CliError::Unsupported(format!("{}: cannot read: {e}", file.display()))
            })?;
            let mut lines = text.lines();
            if lines.next() != Some(expected.as_str()) {
                return Err(CliError::Unsupported(format!(
                    "{}: not a sprawl batch summary (its header differs)",
                    file.display()
                )));
            }
            for (n, line) in lines.enumerate() {
                let mut cells = line.split(',');
                let Some(Ok(seed)) = cells.next().map(str::parse::<u64>) else {
                    continue; // mean, sd, p10, p90
                };
                let bad = || {
                    CliError::Unsupported(format!(
                        "{}:{}: a seed row that is not numbers",
                        file.display(),
                        n + 2
                    ))
                };
                let terrain_seed = match cells.next() {
                    Some("") => None,
                    Some(t) => Some(t.parse::<u32>().map_err(|_| bad())?),
                    None => return Err(bad()),
                };
                let figures = cells
                    .map(|v| match v {
                        "" => Ok(f64::NAN),
                        v => v.parse::<f64>().map_err(|_| bad()),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let row = SeedRow {
                    seed,
                    terrain_seed,
                    figures,
                };
                if let Some(old) = rows.insert(seed, row.clone())
                    && !old.same(&row)
                {
                    return Err(CliError::Unsupported(format!(
                        "seed {seed} appears twice with different figures ({})",
                        file.display()
                    )));
                }
            }
        }
    }
    let rows: Vec<SeedRow> = rows.into_values().collect();
    let path = out.join("summary.csv");
    write_atomic(&path, summary_csv(&rows).as_bytes())?;
    eprintln!(
        "batch: merged {} cities into {}",
        rows.len(),
        path.display()
    );
    Ok(())
}
