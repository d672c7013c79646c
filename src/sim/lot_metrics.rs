//! The figures of the lots and the buildings' ages (the `lots` section of
//! `metrics.json`): how many lots stand and how many have a street
//! frontage, and for each private use the area, frontage and aspect ratio
//! of the lots its buildings stand on (medians and histograms); the age of
//! every standing building (ticks since it was built or last replaced by
//! one of another form), rebuilds and demolitions.
//!
//! A scan of the lots and plots: for reports, never for the tick.

use serde::{Deserialize, Serialize};

use crate::sim::city_metrics::median;
use crate::sim::grid::{LandUse, PatchGrid};
use crate::sim::lots::{Shape, frontage, min_rect_sides};
use crate::sim::stats::CityStats;
use crate::sim::units::{METRES_PER_PATCH, square_metres};

/// Width of an age bin, ticks.
pub const AGE_BIN_TICKS: u32 = 1000;
/// Width of a lot-area bin, m².
pub const AREA_BIN_M2: f64 = 200.0;
/// Width of a frontage bin, m.
pub const FRONTAGE_BIN_M: f64 = 10.0;
/// Width of an aspect-ratio bin.
pub const ASPECT_BIN: f64 = 0.5;

/// A histogram: the count in each bin of `width`, from 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Width of each bin (in the figure's unit).
    pub width: f64,
    /// Counts, bin 0 first (`[0, width)`); the last bin holds everything
    /// beyond.
    pub counts: Vec<u32>,
}

impl Histogram {
    fn of(values: &[f64], width: f64, bins: usize) -> Self {
        let mut counts = vec![0u32; bins];
        for v in values {
            let k = ((v / width).floor().max(0.0) as usize).min(bins - 1);
            counts[k] += 1;
        }
        Self { width, counts }
    }
}

/// The lots one use's buildings stand on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UseLots {
    /// Lots (built on by this use).
    pub lots: u32,
    /// Median lot area, m².
    pub median_area_m2: Option<f64>,
    /// Median street frontage, m (patch edges facing a road).
    pub median_frontage_m: Option<f64>,
    /// Median aspect ratio (long side over short side of the lot's
    /// minimum rectangle).
    pub median_aspect: Option<f64>,
    /// Lot areas, bins of [`AREA_BIN_M2`].
    pub area_histogram: Histogram,
    /// Frontages, bins of [`FRONTAGE_BIN_M`].
    pub frontage_histogram: Histogram,
    /// Aspect ratios, bins of [`ASPECT_BIN`].
    pub aspect_histogram: Histogram,
}

/// Ages of the standing buildings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgeFigures {
    /// Standing buildings (homes, commerce, works, civic buildings).
    pub buildings: u32,
    /// Their median age, ticks.
    pub median_ticks: Option<f64>,
    /// Ages, bins of [`AGE_BIN_TICKS`] ticks.
    pub histogram: Histogram,
    /// Buildings replaced by one of another form so far.
    pub rebuilt: u32,
    /// Plots demolished by roads so far.
    pub demolished: u32,
}

/// The lot and age figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LotFigures {
    /// Lots standing (vacant or built on).
    pub lots: u32,
    /// Vacant lots.
    pub vacant: u32,
    /// Share of the standing lots with a street frontage (a patch
    /// 4-adjacent to a road).
    pub frontage_share: Option<f64>,
    /// Homes' lots.
    pub residential: UseLots,
    /// Commerce's lots.
    pub commercial: UseLots,
    /// Industry's lots.
    pub industrial: UseLots,
    /// Building ages.
    pub age: AgeFigures,
    /// Building footprints after the road buffer's clip (measured on the
    /// scene's geometry by the edges that write `metrics.json`; empty when
    /// not measured).
    pub footprints: FootprintFigures,
}

/// Building footprints, as drawn: each lot's rectangle inset by its use's
/// setback and clipped clear of the road buffer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FootprintFigures {
    /// Buildings measured (homes, commerce, works on lots).
    pub buildings: u32,
    /// Buildings left with no footprint (too little clear of the roads).
    pub dropped: u32,
    /// Median footprint of homes, commerce and works, m².
    pub median_area_m2: [Option<f64>; 3],
    /// Median share of its lot a footprint covers, homes, commerce, works.
    pub median_coverage: [Option<f64>; 3],
}

/// The slot of a private use in the per-use figures: homes 0, commerce 1,
/// works 2; `None` for any other use.
pub fn private_slot(kind: LandUse) -> Option<usize> {
    match kind {
        LandUse::Residential => Some(0),
        LandUse::Commercial => Some(1),
        LandUse::Industrial => Some(2),
        _ => None,
    }
}

/// Area (m²), frontage (m) and aspect ratio of a lot.
pub fn lot_measures(grid: &PatchGrid, shape: &Shape) -> (f64, f64, f64) {
    let area = square_metres(shape.area() as f64);
    let front = frontage(grid, shape.patches()) as f64 * METRES_PER_PATCH as f64;
    let patches: Vec<_> = shape.patches().collect();
    let (long, short) = min_rect_sides(&patches);
    (area, front, (long / short.max(1e-6)) as f64)
}

/// Measures the lots and ages of a city at `tick`.
pub fn lot_figures(grid: &PatchGrid, stats: Option<&CityStats>, tick: u32) -> LotFigures {
    let mut out = LotFigures::default();
    let mut fronted = 0u32;
    for lot in &grid.lots {
        if lot.size.x == 0 {
            continue;
        }
        out.lots += 1;
        let first = lot.patches().next().map(|q| grid.index(q));
        if first.is_some_and(|i| grid.plot_id[i] == 0) {
            out.vacant += 1;
        }
        if frontage(grid, lot.patches()) > 0 {
            fronted += 1;
        }
    }
    out.frontage_share = (out.lots > 0).then(|| fronted as f64 / out.lots as f64);
    let mut per_use: [(Vec<f64>, Vec<f64>, Vec<f64>); 3] = Default::default();
    let mut ages = Vec::new();
    for plot in &grid.plots {
        let kind = plot.land_use;
        if !(kind.is_developed() || kind == LandUse::Civic) {
            continue;
        }
        ages.push(tick.saturating_sub(plot.rebuilt) as f64);
        let Some(slot) = private_slot(kind) else {
            continue;
        };
        if plot.lot == 0 {
            continue;
        }
        let (a, f, r) = lot_measures(grid, &plot.shape());
        per_use[slot].0.push(a);
        per_use[slot].1.push(f);
        per_use[slot].2.push(r);
    }
    let figures = |(a, f, r): (Vec<f64>, Vec<f64>, Vec<f64>)| UseLots {
        lots: a.len() as u32,
        area_histogram: Histogram::of(&a, AREA_BIN_M2, 33),
        frontage_histogram: Histogram::of(&f, FRONTAGE_BIN_M, 17),
        aspect_histogram: Histogram::of(&r, ASPECT_BIN, 13),
        median_area_m2: median(a),
        median_frontage_m: median(f),
        median_aspect: median(r),
    };
    let [res, com, ind] = per_use;
    out.residential = figures(res);
    out.commercial = figures(com);
    out.industrial = figures(ind);
    let bins = (tick / AGE_BIN_TICKS + 1) as usize;
    out.age = AgeFigures {
        buildings: ages.len() as u32,
        histogram: Histogram::of(&ages, AGE_BIN_TICKS as f64, bins.max(1)),
        median_ticks: median(ages),
        rebuilt: stats.map_or(0, |s| s.rebuilt),
        demolished: stats.map_or(0, |s| s.demolished),
    };
    out
}
