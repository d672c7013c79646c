//! Building developers, section 4 of the paper: residential and commercial
//! agents roam near the roads, propose plots on empty land and commit them
//! only when building raises the land's value; on a plot of their own kind
//! they raise its density when that raises the value.

use bevy::math::IVec2;
use bevy::prelude::*;
use rand::Rng;

use crate::sim::agents::{AgentId, AgentRng, Developer, Position};
use crate::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, Plot, Zone};
use crate::sim::journal::{BuildingRecord, CommitJournal, farthest_road};
use crate::sim::params::SimParams;
use crate::sim::roads::style_at;
use crate::sim::schedule::SimClock;
use crate::sim::setup::CityLayout;
use crate::sim::stats::CityStats;
use crate::sim::value::ValueContext;

/// Every developer hops, then tries to build or densify where it lands.
pub fn run_developers(
    mut grid: ResMut<PatchGrid>,
    params: Res<SimParams>,
    layout: Res<CityLayout>,
    clock: Res<SimClock>,
    mut stats: ResMut<CityStats>,
    mut journal: ResMut<CommitJournal>,
    mut agents: Query<(&AgentId, &mut Position, &mut AgentRng, &mut Developer)>,
) {
    let mut order: Vec<_> = agents.iter_mut().collect();
    order.sort_unstable_by_key(|(id, ..)| **id);
    for (_, mut pos, mut rng, mut dev) in order {
        let rng = &mut rng.0;
        let restless = params.developer_restless_ticks;
        if restless > 0 && dev.idle_ticks >= restless && !grid.road_patches.is_empty() {
            pos.0 = relocate(&grid, &params, dev.kind, rng);
            dev.idle_ticks = 0;
        }
        pos.0 = hop(&grid, &params, dev.kind, pos.0, rng);
        let site = Site {
            grid: &mut grid,
            params: &params,
            layout: &layout,
            stats: &mut stats,
            journal: &mut journal,
            tick: clock.tick,
        };
        if site.develop(pos.0, dev.kind, rng) {
            dev.idle_ticks = 0;
        } else {
            dev.idle_ticks = dev.idle_ticks.saturating_add(1);
        }
    }
}

/// A random hop that keeps the developer within its roaming distance of a
/// road. Of a few candidate hops it takes the one with the most honey for
/// its kind, so painted honey draws developers in.
fn hop(
    grid: &PatchGrid,
    params: &SimParams,
    kind: LandUse,
    pos: IVec2,
    rng: &mut impl Rng,
) -> IVec2 {
    let r = params.developer_hop as i32;
    let honey = Zone::honey_index(kind).map(|h| &grid.honey[h]);
    let mut best: Option<(u8, IVec2)> = None;
    for _ in 0..params.developer_hop_candidates {
        let next = pos + IVec2::new(rng.random_range(-r..=r), rng.random_range(-r..=r));
        let Some(i) = grid.try_index(next) else {
            continue;
        };
        if grid.water[i] || grid.road_distance[i] as u32 > params.developer_roam_distance {
            continue;
        }
        let sweet = honey.map_or(0, |h| h[i]);
        if best.is_none_or(|(b, _)| sweet > b) {
            best = Some((sweet, next));
        }
    }
    best.map_or(pos, |(_, p)| p)
}

/// A road patch somewhere in the city for a restless developer: the
/// sweetest of a few random ones, so honey draws developers from afar.
fn relocate(grid: &PatchGrid, params: &SimParams, kind: LandUse, rng: &mut impl Rng) -> IVec2 {
    let honey = Zone::honey_index(kind).map(|h| &grid.honey[h]);
    let mut best = (0u8, grid.road_patches[0]);
    for n in 0..params.developer_relocate_candidates {
        let i = grid.road_patches[rng.random_range(0..grid.road_patches.len())];
        let sweet = grid
            .window(grid.position(i as usize), 3)
            .map(|q| honey.map_or(0, |h| h[grid.index(q)]))
            .max()
            .unwrap_or(0);
        if n == 0 || sweet > best.0 {
            best = (sweet, i);
        }
    }
    grid.position(best.1 as usize)
}

/// Whether `p` lies within `reach` patches straight ahead of a dead-end road:
/// that corridor is kept free so the road can always be extended.
fn continues_dead_end(grid: &PatchGrid, p: IVec2, reach: i32) -> bool {
    ORTHOGONAL.iter().any(|&d| {
        (1..=reach).any(|k| {
            let tip = p - d * k;
            grid.is_road_at(tip) && grid.is_road_at(tip - d) && grid.road_neighbours(tip) == 1
        })
    })
}

/// Whether `p` lies on a grid line of a strict grid (deviation 0): those
/// lines are the pre-established pattern roads must follow, so nothing is
/// built on them.
fn reserved_for_grid(grid: &PatchGrid, layout: &CityLayout, params: &SimParams, p: IVec2) -> bool {
    let style = style_at(grid, layout, params, grid.index(p));
    let rel = p - layout.grid_origin;
    style.grid_deviation == 0.0 && style.grid_offset(rel.x, rel.y) == 0
}

/// Everything a developer needs to act on the patch it stands on.
struct Site<'a> {
    grid: &'a mut PatchGrid,
    params: &'a SimParams,
    layout: &'a CityLayout,
    stats: &'a mut CityStats,
    journal: &'a mut CommitJournal,
    tick: u32,
}

impl Site<'_> {
    /// Builds or densifies at `p`; true when something was built.
    fn develop(self, p: IVec2, kind: LandUse, rng: &mut impl Rng) -> bool {
        let i = self.grid.index(p);
        if self.grid.land_use[i] == kind {
            return self.densify(i, kind);
        }
        if !self.may_build(p, kind) {
            return false;
        }
        let plot = self.propose_plot(p, kind, rng);
        self.build(plot)
    }

    fn context(&self) -> ValueContext<'_> {
        ValueContext {
            grid: self.grid,
            params: self.params,
            layout: self.layout,
            city_elevation: self.stats.mean_built_elevation(self.layout.seed_elevation),
        }
    }

    /// Whether a developer of `kind` may put a new building on `p`.
    fn may_build(&self, p: IVec2, kind: LandUse) -> bool {
        let Some(i) = self.grid.try_index(p) else {
            return false;
        };
        self.grid.land_use[i] == LandUse::Empty
            && !self.grid.is_road(i)
            && self.grid.is_buildable_land(i)
            && self.grid.zone[i].allows(kind)
            && self.grid.road_distance[i] as u32 <= self.params.developer_roam_distance
            && !(self.params.dead_ends_kept_free
                && continues_dead_end(
                    self.grid,
                    p,
                    (self.params.service_distance + self.params.dead_end_corridor) as i32,
                ))
            && !reserved_for_grid(self.grid, self.layout, self.params, p)
    }

    /// A plot of random size containing `p`, or just `p` when that does not fit.
    fn propose_plot(&self, p: IVec2, kind: LandUse, rng: &mut impl Rng) -> Plot {
        let side = self.params.max_plot_side as i32;
        let size = IVec2::new(rng.random_range(1..=side), rng.random_range(1..=side));
        let offset = IVec2::new(rng.random_range(0..size.x), rng.random_range(0..size.y));
        let plot = Plot {
            min: p - offset,
            size,
            land_use: kind,
        };
        if plot.patches().all(|q| self.may_build(q, kind)) {
            plot
        } else {
            Plot {
                min: p,
                size: IVec2::ONE,
                land_use: kind,
            }
        }
    }

    /// Commits `plot` if the building raises the value of its land.
    fn build(self, plot: Plot) -> bool {
        let ctx = self.context();
        let (mut before, mut after) = (0.0, 0.0);
        for q in plot.patches() {
            let i = ctx.grid.index(q);
            before += ctx.land_terms(i).total();
            after += ctx.terms(q, plot.land_use, 1, 0).total();
        }
        if after <= before {
            return false;
        }
        let grid = self.grid;
        let id = grid.add_plot(plot);
        let kind = plot.land_use as usize;
        let (w, h) = (grid.width(), grid.height());
        for q in plot.patches() {
            let i = grid.index(q);
            grid.land_use[i] = plot.land_use;
            grid.density[i] = 1;
            grid.plot_id[i] = id;
            grid.tick_built[i] = self.tick;
            grid.mark_dirty(q);
            PatchGrid::stamp_distance(
                &mut grid.developed_distance,
                w,
                h,
                q,
                self.layout.stamp_radius,
            );
            self.stats.built_elevation_sum += grid.elevation[i] as f64;
        }
        self.stats.buildings[kind] = self.stats.buildings[kind].saturating_add(1);
        self.stats.built_patches[kind] += plot.area() as u32;
        self.stats.population[kind] += plot.area() as u64;
        if self.journal.enabled {
            record_building(
                self.journal,
                grid,
                self.params,
                self.layout,
                self.stats,
                self.tick,
                &plot,
                id,
                1,
                (before, after),
            );
        }
        true
    }

    /// Raises the density of the plot at `i` by one if that raises its value.
    fn densify(self, i: usize, kind: LandUse) -> bool {
        let Some(plot) = self.grid.plot_at(i).copied() else {
            return false;
        };
        let density = self.grid.density[i];
        if density >= self.params.max_density {
            return false;
        }
        let id = self.grid.plot_id[i];
        let ctx = self.context();
        let (mut before, mut after) = (0.0, 0.0);
        for q in plot.patches() {
            before += ctx.terms(q, kind, density, id).total();
            after += ctx.terms(q, kind, density + 1, id).total();
        }
        if after <= before {
            return false;
        }
        let grid = self.grid;
        for q in plot.patches() {
            let j = grid.index(q);
            grid.density[j] += 1;
            grid.tick_built[j] = self.tick;
            grid.mark_dirty(q);
        }
        self.stats.population[kind as usize] += plot.area() as u64;
        if self.journal.enabled {
            record_building(
                self.journal,
                grid,
                self.params,
                self.layout,
                self.stats,
                self.tick,
                &plot,
                id,
                density + 1,
                (before, after),
            );
        }
        true
    }
}

/// Writes a committed building (or densification) into the journal.
fn record_building(
    journal: &mut CommitJournal,
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    stats: &CityStats,
    tick: u32,
    plot: &Plot,
    id: u32,
    density: u16,
    (before, after): (f32, f32),
) {
    let ctx = ValueContext {
        grid,
        params,
        layout,
        city_elevation: stats.mean_built_elevation(layout.seed_elevation),
    };
    journal.buildings.push(BuildingRecord {
        tick,
        plot: id,
        land_use: plot.land_use,
        density,
        area: plot.area() as u32,
        farthest_road: farthest_road(grid, plot.patches()),
        value_before: before,
        value_after: after,
        terms: ctx.terms(plot.min, plot.land_use, density, id),
    });
}
