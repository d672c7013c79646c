//! The overseer's hand on the map: brushes that paint zones, no-build
//! areas, road-style regions and honey, an eraser, undo and redo, extra
//! city seeds, and the patch inspector. Painting steers the agents through
//! the layers they already read; it never builds anything itself.

use std::collections::HashSet;

use bevy::math::IVec2;
use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::grid::{LandUse, PatchGrid, RoadClass, Zone};
use crate::sim::params::{RoadStyle, SimParams};
use crate::sim::roads::{lay_road, style_at};
use crate::sim::setup::CityLayout;
use crate::sim::stats::CityStats;
use crate::sim::value::{ValueContext, ValueTerms};

/// What a brush puts down.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PaintTool {
    /// A land-use zone, or no-build ([`Zone::Unzoned`] clears zones only).
    Zone(Zone),
    /// Honey drawing developers of one kind, 1 to 255.
    Honey {
        /// Which developers it attracts.
        kind: LandUse,
        /// How strongly, 0 to 255.
        strength: u8,
    },
    /// A road-style region: a grid with its spacing and deviation, or organic.
    RoadStyle(RoadStyle),
    /// Clears zones, honey and road styles.
    Eraser,
}

/// Everything a brush can change on one patch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PaintState {
    /// Painted zone.
    pub zone: Zone,
    /// Road-style index.
    pub road_style: u8,
    /// Honey for residential and commercial developers.
    pub honey: [u8; 2],
}

/// One undoable action: the patches it touched, before and after.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PaintEdit {
    patches: Vec<u32>,
    before: Vec<PaintState>,
    after: Vec<PaintState>,
}

impl PaintEdit {
    /// Number of patches the edit changed.
    pub fn len(&self) -> usize {
        self.patches.len()
    }

    /// Whether the edit changed nothing.
    pub fn is_empty(&self) -> bool {
        self.patches.is_empty()
    }
}

fn read_state(grid: &PatchGrid, i: usize) -> PaintState {
    PaintState {
        zone: grid.zone[i],
        road_style: grid.road_style[i],
        honey: [grid.honey[0][i], grid.honey[1][i]],
    }
}

fn write_state(grid: &mut PatchGrid, i: usize, s: PaintState) {
    grid.zone[i] = s.zone;
    grid.road_style[i] = s.road_style;
    grid.honey[0][i] = s.honey[0];
    grid.honey[1][i] = s.honey[1];
}

/// Accumulates the dabs of one brush stroke into a single edit.
#[derive(Default)]
pub struct Stroke {
    edit: PaintEdit,
    touched: HashSet<u32>,
}

impl Stroke {
    /// Paints a disc of `radius` patches around `centre` with `tool`.
    pub fn dab(
        &mut self,
        grid: &mut PatchGrid,
        layout: &mut CityLayout,
        tool: PaintTool,
        centre: IVec2,
        radius: f32,
    ) {
        let style_index = match tool {
            PaintTool::RoadStyle(style) => Some(style_slot(layout, style)),
            _ => None,
        };
        let r = radius.max(0.0).ceil() as i32;
        for p in grid.window(centre, r).collect::<Vec<_>>() {
            let d = (p - centre).as_vec2().length();
            if d > radius.max(0.5) {
                continue;
            }
            let i = grid.index(p);
            let old = read_state(grid, i);
            let mut new = old;
            match tool {
                PaintTool::Zone(zone) => new.zone = zone,
                PaintTool::Honey { kind, strength } => {
                    if let Some(h) = Zone::honey_index(kind) {
                        // Soft edges: full strength in the middle, fading out at the rim.
                        let t = d / radius.max(1.0);
                        let falloff = 1.0 - t * t * 0.6;
                        new.honey[h] = new.honey[h].max((strength as f32 * falloff) as u8);
                    }
                }
                PaintTool::RoadStyle(_) => new.road_style = style_index.unwrap_or(0),
                PaintTool::Eraser => {
                    new = PaintState {
                        zone: Zone::Unzoned,
                        road_style: 0,
                        honey: [0, 0],
                    }
                }
            }
            if new == old {
                continue;
            }
            if self.touched.insert(i as u32) {
                self.edit.patches.push(i as u32);
                self.edit.before.push(old);
                self.edit.after.push(new);
            } else if let Some(k) = self.edit.patches.iter().rposition(|&q| q == i as u32) {
                self.edit.after[k] = new;
            }
            write_state(grid, i, new);
        }
    }

    /// The finished stroke as one undoable edit.
    pub fn finish(self) -> PaintEdit {
        self.edit
    }
}

/// The index of `style` among the layout's road styles, adding it if new.
fn style_slot(layout: &mut CityLayout, style: RoadStyle) -> u8 {
    if let Some(k) = layout.region_styles.iter().position(|s| *s == style) {
        return (k + 1) as u8;
    }
    if layout.region_styles.len() < 255 {
        layout.region_styles.push(style);
        return layout.region_styles.len() as u8;
    }
    // The table is full: reuse the closest existing style rather than fail.
    let closest = layout
        .region_styles
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let d = |s: &RoadStyle| {
                (s.grid_spacing as f32 - style.grid_spacing as f32).abs()
                    + (s.grid_deviation - style.grid_deviation).abs()
            };
            d(a.1).total_cmp(&d(b.1))
        })
        .map_or(0, |(k, _)| k);
    (closest + 1) as u8
}

/// Undo and redo stacks of paint edits.
#[derive(Resource, Clone, Debug, Default)]
pub struct PaintHistory {
    undo: Vec<PaintEdit>,
    redo: Vec<PaintEdit>,
}

/// Most edits kept for undo.
const UNDO_LIMIT: usize = 200;

impl PaintHistory {
    /// Records a finished edit (clearing what could be redone).
    pub fn push(&mut self, edit: PaintEdit) {
        if edit.is_empty() {
            return;
        }
        self.undo.push(edit);
        if self.undo.len() > UNDO_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Reverts the last edit; false when there is none.
    pub fn undo(&mut self, grid: &mut PatchGrid) -> bool {
        let Some(edit) = self.undo.pop() else {
            return false;
        };
        for (k, &i) in edit.patches.iter().enumerate() {
            write_state(grid, i as usize, edit.before[k]);
        }
        self.redo.push(edit);
        true
    }

    /// Re-applies the last undone edit; false when there is none.
    pub fn redo(&mut self, grid: &mut PatchGrid) -> bool {
        let Some(edit) = self.redo.pop() else {
            return false;
        };
        for (k, &i) in edit.patches.iter().enumerate() {
            write_state(grid, i as usize, edit.after[k]);
        }
        self.undo.push(edit);
        true
    }

    /// Edits that can be undone.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Edits that can be redone.
    pub fn redo_len(&self) -> usize {
        self.redo.len()
    }

    /// Forgets everything (a new city was founded or loaded).
    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}

/// Why a city seed cannot be placed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SeedError {
    /// Outside the map.
    #[error("({0}, {1}) is outside the map")]
    OffMap(i32, i32),
    /// On water or a no-build zone.
    #[error("({0}, {1}) is on water or in a no-build zone")]
    NotBuildable(i32, i32),
    /// The world has no city yet.
    #[error("there is no city")]
    NoCity,
    /// The map already has as many seeds as a world may hold.
    #[error("the city already has {0} seeds, the most a world may hold")]
    TooMany(usize),
}

/// Most city seeds (the level's and placed ones) a world holds.
pub const MAX_SPAWN_POINTS: usize = 1024;

/// Places an extra city seed at `p`: a road cross, development around it,
/// and a spawn point for new agents.
pub fn add_city_seed(
    grid: &mut PatchGrid,
    layout: &mut CityLayout,
    params: &SimParams,
    stats: &mut CityStats,
    p: IVec2,
    tick: u32,
) -> Result<(), SeedError> {
    let i = grid.try_index(p).ok_or(SeedError::OffMap(p.x, p.y))?;
    if !grid.is_buildable_land(i) {
        return Err(SeedError::NotBuildable(p.x, p.y));
    }
    if layout.spawn_points.len() >= MAX_SPAWN_POINTS {
        return Err(SeedError::TooMany(layout.spawn_points.len()));
    }
    let style = style_at(grid, layout, params, i);
    let arm = params.seed_road_length as i32;
    let rel = p - layout.grid_origin;
    let centre = if style.is_organic() {
        p
    } else {
        let s = style.grid_spacing as i32;
        grid.clamp(layout.grid_origin + (rel.as_vec2() / s as f32).round().as_ivec2() * s)
    };
    for q in std::iter::once(centre).chain(
        crate::sim::grid::ORTHOGONAL
            .iter()
            .flat_map(|d| (1..=arm).map(move |k| centre + *d * k)),
    ) {
        if let Some(j) = grid.try_index(q)
            && grid.is_buildable_land(j)
            && grid.land_use[j] == LandUse::Empty
        {
            lay_road(grid, layout, q, RoadClass::Tertiary, tick);
        }
    }
    let (w, h) = (grid.width(), grid.height());
    PatchGrid::stamp_distance(&mut grid.developed_distance, w, h, p, layout.stamp_radius);
    layout.spawn_points.push(p);
    stats.road_patches = grid.road_patches.len() as u32;
    Ok(())
}

/// Places an extra city seed at `p` in the world's city (see
/// [`add_city_seed`]) and gives it its share of every agent population
/// ([`crate::sim::agents::settle_new_seed`]); returns how many agents were
/// born there.
pub fn plant_city_seed(world: &mut World, p: IVec2) -> Result<u32, SeedError> {
    let tick = world
        .get_resource::<crate::sim::SimClock>()
        .map_or(0, |c| c.tick);
    let (Some(params), Some(mut layout), Some(mut stats)) = (
        world.get_resource::<SimParams>().cloned(),
        world.get_resource::<CityLayout>().cloned(),
        world.get_resource::<CityStats>().cloned(),
    ) else {
        return Err(SeedError::NoCity);
    };
    let mut grid = world
        .get_resource_mut::<PatchGrid>()
        .ok_or(SeedError::NoCity)?;
    add_city_seed(&mut grid, &mut layout, &params, &mut stats, p, tick)?;
    world.insert_resource(layout);
    world.insert_resource(stats);
    Ok(crate::sim::agents::settle_new_seed(world, p))
}

/// What the inspector shows about one patch.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchReport {
    /// The patch.
    pub patch: IVec2,
    /// Elevation, metres.
    pub elevation: f32,
    /// Under water.
    pub water: bool,
    /// Road class.
    pub road: RoadClass,
    /// Land use.
    pub land_use: LandUse,
    /// Density.
    pub density: u16,
    /// The patch's value now ([`ValueContext::current_value`]).
    pub value: f32,
    /// Distance to the nearest road (patches; 65535 if none nearby).
    pub road_distance: u16,
    /// Painted zone.
    pub zone: Zone,
    /// Honey for residential and commercial developers.
    pub honey: [u8; 2],
    /// Tick it was last built or raised.
    pub tick_built: u32,
    /// Value terms for a residential building here at the current (or first) density.
    pub residential: ValueTerms,
    /// Value terms for a commercial building here.
    pub commercial: ValueTerms,
    /// Value terms for an industrial building here.
    pub industrial: ValueTerms,
    /// Walk along the streets to the nearest park, metres (`None` beyond the limit).
    pub park_walk_m: Option<f32>,
    /// Walk along the streets to the nearest school, metres.
    pub school_walk_m: Option<f32>,
    /// Whether the patch holds the town hall.
    pub town_hall: bool,
    /// The lot the patch lies in, if any: its id, area (m²), frontage (m)
    /// and whether it is built on.
    pub lot: Option<LotReport>,
    /// The building standing here, if any: the tick it first went up, the
    /// tick it was last replaced by one of another form, and its form.
    pub building: Option<(u32, u32, crate::sim::lots::BuildingForm)>,
}

/// A lot, as the inspector shows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LotReport {
    /// Lot id.
    pub id: u32,
    /// Area, m².
    pub area_m2: f64,
    /// Street frontage, m.
    pub frontage_m: f64,
    /// Aspect ratio (long over short side of its minimum rectangle).
    pub aspect: f64,
    /// Whether a building stands on it.
    pub built: bool,
}

/// Inspects patch `p`.
pub fn inspect(
    grid: &PatchGrid,
    params: &SimParams,
    layout: &CityLayout,
    p: IVec2,
) -> Option<PatchReport> {
    let i = grid.try_index(p)?;
    let ctx = ValueContext::new(grid, params, layout);
    let density = grid.density[i].max(1);
    let plot = grid.plot_id[i];
    Some(PatchReport {
        patch: p,
        elevation: grid.elevation[i],
        water: grid.water[i],
        road: grid.road[i],
        land_use: grid.land_use[i],
        density: grid.density[i],
        value: ctx.current_value(i),
        road_distance: grid.road_distance[i],
        zone: grid.zone[i],
        honey: [grid.honey[0][i], grid.honey[1][i]],
        tick_built: grid.tick_built[i],
        residential: ctx.terms(p, LandUse::Residential, density, plot),
        commercial: ctx.terms(p, LandUse::Commercial, density, plot),
        industrial: ctx.terms(
            p,
            LandUse::Industrial,
            density.min(params.max_density_for(LandUse::Industrial)),
            plot,
        ),
        park_walk_m: crate::sim::services::walk_from(grid, &grid.park_walk.steps, p, params),
        school_walk_m: crate::sim::services::walk_from(grid, &grid.school_walk.steps, p, params),
        town_hall: crate::sim::land_use_metrics::is_town_hall(grid, p),
        lot: match grid.lot_id[i] {
            0 => None,
            id => {
                let shape = grid.lots[id as usize - 1];
                let (area_m2, frontage_m, aspect) =
                    crate::sim::lot_metrics::lot_measures(grid, &shape);
                Some(LotReport {
                    id,
                    area_m2,
                    frontage_m,
                    aspect,
                    built: grid.plot_id[i] != 0,
                })
            }
        },
        building: grid
            .plot_at(i)
            .filter(|p| p.land_use != LandUse::Empty)
            .map(|p| {
                (
                    p.built,
                    p.rebuilt,
                    crate::sim::lots::form_of(p.land_use, grid.density[i]),
                )
            }),
    })
}
