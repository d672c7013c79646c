//! The two-phase tick every rule set follows: agents plan in parallel on
//! the grid as their phase began, then their plans commit one by one in
//! agent-id order. Each plan records the window of the grid it read; a plan
//! whose window holds something an earlier commit of the same phase wrote
//! is planned again, on the grid as it now stands, from the agent's state
//! before the phase. A plan that read nothing another changed is exactly
//! the plan the agent would have made in turn, so the world equals one
//! agent after another, whatever the number of threads.

use bevy::math::IVec2;
use bevy::prelude::Resource;

/// Threads the simulation's parallel phases use (1: plan one agent after
/// another on the calling thread). Set by [`crate::sim::headless_app`]; the
/// game uses one per core. The world is the same for any number.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimThreads(pub usize);

/// How the two-phase tick runs (not part of the world).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TickOptions {
    /// Plan every agent again at commit time, on the grid as it then stands:
    /// one agent after another, as a sequential tick would. The result must
    /// be the same as without; tests check that it is.
    pub replan_every_agent: bool,
}

/// Counts and times of the two-phase tick's work, for the benchmark (not
/// part of the world, and not deterministic: it holds wall-clock times).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct TickProfile {
    /// Plans made in parallel, per rule set (extenders, connectors, developers).
    pub plans: [u64; 3],
    /// Of those, plans made again at commit time because they read what an
    /// earlier commit of the same phase wrote.
    pub replans: [u64; 3],
    /// Seconds spent planning (the parallel part), per rule set.
    pub plan_seconds: [f64; 3],
    /// Seconds spent committing, re-planning included (the sequential part).
    pub commit_seconds: [f64; 3],
    /// Ticks whose agents were planned one after another as they committed
    /// (too few agents, one thread, or [`Adaptive`]'s pause after a crowded
    /// tick), per rule set.
    pub sequential_ticks: [u64; 3],
}

/// Index of a rule set in [`TickProfile`]'s arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Road extenders.
    Extenders = 0,
    /// Road connectors.
    Connectors = 1,
    /// Building developers.
    Developers = 2,
}

/// The number of threads to plan on: `threads`, or one per core.
pub fn thread_count(threads: Option<usize>) -> usize {
    threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// Fewest road agents worth spreading over threads (their searches are
/// long; below this, planning them costs less than starting threads).
pub const ROAD_AGENTS_IN_PARALLEL: usize = 128;

/// Fewest developers worth spreading over threads (each plan is short).
pub const DEVELOPERS_IN_PARALLEL: usize = 1500;

/// Plans every start on `threads` threads (the calling one and `threads - 1`
/// scoped ones, each planning one contiguous share with a workspace of its
/// own); the plans come back in the starts' order. With one thread, or
/// fewer than `parallel_from` starts, it plans nothing and returns `None`:
/// the caller then plans each agent in turn as it commits, which is the
/// same world without the plans a conflict would throw away.
pub fn plan_all<S, P, W>(
    starts: &[S],
    threads: usize,
    parallel_from: usize,
    workspaces: &mut Vec<W>,
    make: impl Fn() -> W,
    plan: impl Fn(&S, &mut W) -> P + Sync,
) -> Option<Vec<P>>
where
    S: Sync,
    P: Send,
    W: Send,
{
    let threads = if starts.len() < parallel_from.max(2) {
        1
    } else {
        threads.clamp(1, starts.len())
    };
    while workspaces.len() < threads {
        workspaces.push(make());
    }
    if threads == 1 {
        return None;
    }
    let chunk = starts.len().div_ceil(threads);
    let plan = &plan;
    std::thread::scope(|scope| {
        let mut spaces = workspaces.iter_mut();
        let mut parts = starts.chunks(chunk);
        let (first, own) = (
            parts.next().unwrap_or(&[]),
            spaces.next().expect("a workspace"),
        );
        let handles: Vec<_> = parts
            .zip(spaces)
            .map(|(part, w)| {
                scope.spawn(move || part.iter().map(|s| plan(s, w)).collect::<Vec<P>>())
            })
            .collect();
        let mut plans: Vec<P> = first.iter().map(|s| plan(s, own)).collect();
        for h in handles {
            plans.extend(h.join().expect("a planning thread panicked"));
        }
        Some(plans)
    })
}

/// Whether a phase plans in parallel this tick: when most plans of the last
/// parallel tick were thrown away (agents crowding each other), planning
/// them all first is wasted work, so the phase plans one agent after
/// another for a while and then tries again. Either way the world is the
/// same; only the time differs.
#[derive(Default)]
pub struct Adaptive {
    /// Ticks left to plan one agent after another.
    sequential_for: u32,
}

/// Share of re-planned agents above which a phase stops planning ahead.
const MOSTLY_REPLANNED: f64 = 0.3;
/// Ticks a crowded phase plans one agent after another before trying again.
const SEQUENTIAL_TICKS: u32 = 50;

impl Adaptive {
    /// The thread count to plan on this tick.
    pub fn threads(&mut self, threads: usize) -> usize {
        if self.sequential_for > 0 {
            self.sequential_for -= 1;
            1
        } else {
            threads
        }
    }

    /// Records how a parallel tick went: `replans` of `plans` were redone.
    pub fn record(&mut self, plans: u64, replans: u64) {
        if plans > 0 && replans as f64 > MOSTLY_REPLANNED * plans as f64 {
            self.sequential_for = SEQUENTIAL_TICKS;
        }
    }
}

/// Patches the commits of one phase wrote, as a list (commits are few).
#[derive(Default)]
pub struct Written {
    cells: Vec<IVec2>,
    /// Whether the list of road patches grew (some plans read its end).
    pub roads_added: bool,
}

impl Written {
    /// Forgets everything (a new phase).
    pub fn clear(&mut self) {
        self.cells.clear();
        self.roads_added = false;
    }

    /// Notes that patch `p` was written.
    pub fn note(&mut self, p: IVec2) {
        self.cells.push(p);
    }

    /// Whether any written patch lies in the window `lo..=hi` grown by `margin`.
    pub fn near(&self, (lo, hi): (IVec2, IVec2), margin: i32) -> bool {
        let (lo, hi) = (lo - IVec2::splat(margin), hi + IVec2::splat(margin));
        self.cells
            .iter()
            .any(|c| c.x >= lo.x && c.y >= lo.y && c.x <= hi.x && c.y <= hi.y)
    }
}

/// A phase's plans made ahead, handed out one by one as the agents commit,
/// with the tick's counts for [`TickProfile`] and [`Adaptive`].
pub struct Planned<P> {
    plans: Option<Vec<Option<P>>>,
    phase: Phase,
    made: u64,
    redone: u64,
    committing: std::time::Instant,
}

impl<P> Planned<P> {
    /// The result of [`plan_all`] for `phase`, planned since `planning`.
    pub fn new(
        plans: Option<Vec<P>>,
        phase: Phase,
        planning: std::time::Instant,
        profile: &mut TickProfile,
    ) -> Self {
        profile.plan_seconds[phase as usize] += planning.elapsed().as_secs_f64();
        if plans.is_none() {
            profile.sequential_ticks[phase as usize] += 1;
        }
        Self {
            plans: plans.map(|v| v.into_iter().map(Some).collect()),
            phase,
            made: 0,
            redone: 0,
            committing: std::time::Instant::now(),
        }
    }

    /// Agent `k`'s plan made ahead, unless there is none or it must be made
    /// again: `redo` (every plan is), or `stale` says it read what an earlier
    /// commit of the phase wrote. `None`: plan the agent now.
    pub fn take(&mut self, k: usize, redo: bool, stale: impl FnOnce(&P) -> bool) -> Option<P> {
        let plan = self.plans.as_mut()?[k].take()?;
        self.made += 1;
        if redo || stale(&plan) {
            self.redone += 1;
            return None;
        }
        Some(plan)
    }

    /// Books the phase's counts and time once every agent has committed.
    pub fn finish(self, profile: &mut TickProfile, adaptive: &mut Adaptive) {
        let k = self.phase as usize;
        profile.plans[k] += self.made;
        profile.replans[k] += self.redone;
        profile.commit_seconds[k] += self.committing.elapsed().as_secs_f64();
        if self.plans.is_some() {
            adaptive.record(self.made, self.redone);
        }
    }
}
