//! The figures of the land uses (the `land_uses` section of `metrics.json`):
//! where industry, parks, civic buildings and cemeteries stand against the
//! homes, measured on a grown city. Contiguity is 8-connected; distances to
//! parks and schools are walked along the streets
//! ([`crate::sim::services`], on fields built anew here, not the running
//! ones); parks, civic land and cemeteries are part of the urban footprint
//! but not of net density or R.
//!
//! A scan of the whole map: for reports, never for the tick.

use bevy::math::{IVec2, Vec2};
use serde::{Deserialize, Serialize};

use crate::sim::grid::{LAND_USES, LandUse, PatchGrid};
use crate::sim::params::SimParams;
use crate::sim::services::{self, Service};
use crate::sim::units::{METRES_PER_PATCH, square_metres};

/// Radius of "near" for the industry and housing figures, patches (100 m).
pub const NEAR_PATCHES: i32 = 10;

/// The land-use figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LandUseFigures {
    /// Patches of each use, `LandUse` order (empty first: 0).
    pub patches: [u32; LAND_USES],
    /// Share of the urban footprint (patches built on, laid out or carrying
    /// a road) each use takes, `LandUse` order.
    pub footprint_share: [f64; LAND_USES],
    /// Mean grade (percent) of industrial land.
    pub industry_slope_percent: Option<f64>,
    /// Mean grade (percent) of residential land.
    pub housing_slope_percent: Option<f64>,
    /// Of the land (not water) within 100 m of industry, the share that is residential.
    pub residential_near_industry: Option<f64>,
    /// Of the land within 100 m of residential patches, the share that is residential.
    pub residential_near_housing: Option<f64>,
    /// Parks: 8-connected components of park patches.
    pub parks: u32,
    /// Median park area, hectares.
    pub park_median_ha: Option<f64>,
    /// Share of the residents within `park_walk_m` of a park along the streets.
    pub residents_near_park: f64,
    /// Schools (civic buildings other than the town hall).
    pub schools: u32,
    /// Whether the town hall stands.
    pub town_hall: bool,
    /// Share of the residents within `school_walk_m` of a school along the streets.
    pub residents_near_school: f64,
    /// Cemeteries: 8-connected components of cemetery patches.
    pub cemeteries: u32,
    /// Mean distance of cemetery land from the density centre, metres.
    pub cemetery_distance_m: Option<f64>,
    /// The nearest cemetery's centre to the density centre, metres.
    pub cemetery_nearest_m: Option<f64>,
    /// Median distance of a home (residential patch) from the density centre, metres.
    pub home_median_distance_m: Option<f64>,
}

/// 8-connected components of the patches of `kind`: their sizes (patches)
/// and centres (patches).
fn components(grid: &PatchGrid, kind: LandUse) -> Vec<(u32, Vec2)> {
    let mut seen = vec![false; grid.len()];
    let mut out = Vec::new();
    for start in 0..grid.len() {
        if seen[start] || grid.land_use[start] != kind {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let (mut n, mut sum) = (0u32, Vec2::ZERO);
        while let Some(i) = stack.pop() {
            n += 1;
            let p = grid.position(i);
            sum += p.as_vec2();
            for q in grid.window(p, 1) {
                let j = grid.index(q);
                if !seen[j] && grid.land_use[j] == kind {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        out.push((n, sum / n as f32));
    }
    out
}

/// The patches within `NEAR_PATCHES` (a disc) of any patch of `kind`.
fn near(grid: &PatchGrid, kind: LandUse) -> Vec<bool> {
    let mut mask = vec![false; grid.len()];
    let r2 = NEAR_PATCHES * NEAR_PATCHES;
    for i in (0..grid.len()).filter(|&i| grid.land_use[i] == kind) {
        let p = grid.position(i);
        for q in grid.window(p, NEAR_PATCHES) {
            if (q - p).length_squared() <= r2 {
                mask[grid.index(q)] = true;
            }
        }
    }
    mask
}

/// Of the land in `mask`, the share that is residential.
fn residential_share(grid: &PatchGrid, mask: &[bool]) -> Option<f64> {
    let (mut land, mut homes) = (0u32, 0u32);
    for i in (0..grid.len()).filter(|&i| mask[i] && !grid.water[i]) {
        land += 1;
        homes += (grid.land_use[i] == LandUse::Residential) as u32;
    }
    (land > 0).then(|| homes as f64 / land as f64)
}

/// The share of the residents within `service`'s walk, on a field built anew.
fn residents_served(grid: &PatchGrid, service: Service, params: &SimParams) -> f64 {
    let cap = service.cap(params);
    let steps = services::build(grid, service, cap);
    let limit = cap as f32 * METRES_PER_PATCH;
    let (mut all, mut served) = (0u64, 0u64);
    for i in (0..grid.len()).filter(|&i| grid.land_use[i] == LandUse::Residential) {
        let d = grid.density[i] as u64;
        all += d;
        if services::walk_from(grid, &steps, grid.position(i), params).is_some_and(|m| m <= limit) {
            served += d;
        }
    }
    if all == 0 {
        0.0
    } else {
        served as f64 / all as f64
    }
}

/// Measures the land uses; `centre_m` is the density centre (metres) the
/// `density` section found.
pub fn land_use_figures(
    grid: &PatchGrid,
    params: &SimParams,
    centre_m: [f32; 2],
) -> LandUseFigures {
    let mut patches = [0u32; LAND_USES];
    let mut slope_sum = [0f64; LAND_USES];
    let mut footprint = 0u32;
    for i in 0..grid.len() {
        let k = grid.land_use[i];
        patches[k as usize] += 1;
        if matches!(k, LandUse::Industrial | LandUse::Residential) {
            slope_sum[k as usize] += crate::sim::terrain::slope_at(grid, i) as f64;
        }
        footprint += (grid.is_road(i) || k != LandUse::Empty) as u32;
    }
    let mut footprint_share = [0.0; LAND_USES];
    for (share, &n) in footprint_share.iter_mut().zip(&patches).skip(1) {
        *share = if footprint > 0 {
            n as f64 / footprint as f64
        } else {
            0.0
        };
    }
    let mean_slope = |k: LandUse| {
        let n = patches[k as usize];
        (n > 0).then(|| slope_sum[k as usize] / n as f64)
    };
    let (ind, res) = (LandUse::Industrial, LandUse::Residential);
    let ha = |n: u32| square_metres(n as f64) / 10_000.0;
    let parks = components(grid, LandUse::Park);
    let cemeteries = components(grid, LandUse::Cemetery);
    let centre = Vec2::new(centre_m[0], centre_m[1]);
    let metres = |p: Vec2| (p + 0.5) * METRES_PER_PATCH;
    let homes: Vec<f64> = (0..grid.len())
        .filter(|&i| grid.land_use[i] == res)
        .map(|i| (metres(grid.position(i).as_vec2()) - centre).length() as f64)
        .collect();
    let cemetery_land: Vec<f64> = (0..grid.len())
        .filter(|&i| grid.land_use[i] == LandUse::Cemetery)
        .map(|i| (metres(grid.position(i).as_vec2()) - centre).length() as f64)
        .collect();
    let schools = grid
        .plots
        .iter()
        .enumerate()
        .filter(|(k, p)| p.land_use == LandUse::Civic && *k as u32 + 1 != grid.town_hall)
        .count() as u32;
    LandUseFigures {
        patches,
        footprint_share,
        industry_slope_percent: mean_slope(ind),
        housing_slope_percent: mean_slope(res),
        residential_near_industry: (patches[ind as usize] > 0)
            .then(|| residential_share(grid, &near(grid, ind)))
            .flatten(),
        residential_near_housing: (patches[res as usize] > 0)
            .then(|| residential_share(grid, &near(grid, res)))
            .flatten(),
        parks: parks.len() as u32,
        park_median_ha: crate::sim::city_metrics::median(parks.iter().map(|c| ha(c.0)).collect()),
        residents_near_park: residents_served(grid, Service::Park, params),
        schools,
        town_hall: grid.town_hall != 0,
        residents_near_school: residents_served(grid, Service::School, params),
        cemeteries: cemeteries.len() as u32,
        cemetery_distance_m: (!cemetery_land.is_empty())
            .then(|| cemetery_land.iter().sum::<f64>() / cemetery_land.len() as f64),
        cemetery_nearest_m: cemeteries
            .iter()
            .map(|c| (metres(c.1) - centre).length() as f64)
            .min_by(f64::total_cmp),
        home_median_distance_m: crate::sim::city_metrics::median(homes),
    }
}

/// Whether `p` holds the town hall.
pub fn is_town_hall(grid: &PatchGrid, p: IVec2) -> bool {
    grid.town_hall != 0 && grid.plot_id[grid.index(p)] == grid.town_hall
}
