//! Land value, section 4 of the paper: what a patch is worth to a developer
//! of a given kind, broken into named terms so the inspector can show why.
//!
//! Commercial land gains with road density and closeness to roads;
//! residential land loses with road density. Both gain from neighbours of
//! their own kind, lose from density disparities, and prize land near water
//! and slightly above the city's mean elevation at founding. A departure,
//! accessibility ([`crate::sim::access`]), is worth more to commerce than
//! to housing and sets the density a site demands, so a downtown grows where
//! the city is quickest to reach.

use bevy::math::IVec2;
use serde::{Deserialize, Serialize};

use crate::sim::grid::{LandUse, PatchGrid, UNSTAMPED};
use crate::sim::params::SimParams;
use crate::sim::roads::road_density;
use crate::sim::setup::CityLayout;

/// The terms a patch's value is made of, for one land use and density.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ValueTerms {
    /// Closeness to water.
    pub water: f32,
    /// Closeness to the preferred elevation (a little above the city mean).
    pub elevation: f32,
    /// Cost of steep ground (zero or negative; a departure, model 9).
    #[serde(default)]
    pub slope: f32,
    /// Road density term (positive for commercial in dense networks, negative for residential).
    pub road_density: f32,
    /// Closeness to the nearest road.
    pub road_proximity: f32,
    /// Accessibility: how quickly the city's seeds are reached along the
    /// roads (a departure from the paper, see [`crate::sim::access`]).
    #[serde(default)]
    pub access: f32,
    /// Neighbours of the same use (positive) and of the other use (negative).
    pub cluster: f32,
    /// Penalty for differing from the neighbourhood's density.
    pub disparity: f32,
    /// Worth of this density at this site (peaks at the site's demand).
    pub demand: f32,
    /// Bonus from a painted zone asking for this use.
    pub zone: f32,
    /// Pull of painted honey for this use.
    pub honey: f32,
    /// Loss from neighbours that are a nuisance: industry within 100 m, to
    /// housing and commerce; housing within 100 m, to industry.
    #[serde(default)]
    pub nuisance: f32,
    /// Worth of parks within 200 m, to housing.
    #[serde(default)]
    pub amenity: f32,
    /// Worth of a primary road close by, to industry.
    #[serde(default)]
    pub primary: f32,
    /// Loss from grades steeper than works want, to industry.
    #[serde(default)]
    pub flat: f32,
}

impl ValueTerms {
    /// The value: the sum of all terms.
    pub fn total(&self) -> f32 {
        self.land() + self.use_terms()
    }

    /// The terms any use gets from the land itself (water, elevation, slope).
    pub fn land(&self) -> f32 {
        self.water + self.elevation + self.slope
    }

    /// The terms that depend on what is built there.
    pub fn use_terms(&self) -> f32 {
        self.road_density
            + self.road_proximity
            + self.access
            + self.cluster
            + self.disparity
            + self.demand
            + self.zone
            + self.honey
            + self.nuisance
            + self.amenity
            + self.primary
            + self.flat
    }
}

/// What the value functions read besides the grid.
pub struct ValueContext<'a> {
    /// The grid.
    pub grid: &'a PatchGrid,
    /// Model parameters.
    pub params: &'a SimParams,
    /// City-wide constants, among them the elevation term's fixed
    /// reference ([`CityLayout::seed_elevation`]: the mean elevation of the
    /// land within the city's reach at founding, which does not climb with
    /// what is built).
    pub layout: &'a CityLayout,
}

impl<'a> ValueContext<'a> {
    /// The value functions on `grid` under `params` and `layout`.
    pub fn new(grid: &'a PatchGrid, params: &'a SimParams, layout: &'a CityLayout) -> Self {
        Self {
            grid,
            params,
            layout,
        }
    }
}

/// The value terms of a site that do not depend on the density built
/// there, and what the rest is computed from.
struct Site {
    terms: ValueTerms,
    mean_density: Option<f32>,
    target: f32,
    max_density: f32,
    disparity: f32,
    tolerance: f32,
    tolerance_share: f32,
    density_demand: f32,
}

impl Site {
    /// The site's terms at `density`.
    fn at(&self, density: u16) -> ValueTerms {
        let mut t = self.terms;
        let d = density as f32;
        if let Some(mean) = self.mean_density {
            // Steps within the tolerance are free, and taller districts
            // tolerate taller steps; beyond it developers avoid standing
            // above or below their neighbours.
            let tolerance = self.tolerance + self.tolerance_share * mean;
            let gap = ((d - mean).abs() - tolerance).max(0.0);
            t.disparity = -self.disparity * gap / self.max_density;
        }
        t.demand = self.density_demand * (1.0 - (d - self.target).abs() / self.max_density);
        t
    }
}

/// What the neighbourhood of a site looks like to a developer.
struct Neighbourhood {
    same: f32,
    other: f32,
    built: f32,
    mean_density: Option<f32>,
}

impl ValueContext<'_> {
    /// Value of bare land at patch `i`: only water, elevation and slope count.
    pub fn land_terms(&self, i: usize) -> ValueTerms {
        let w = &self.params.value;
        let water_d = self.grid.water_distance[i];
        let water = if water_d == UNSTAMPED {
            0.0
        } else {
            w.water * halving(water_d, w.water_falloff)
        };
        let relief = self.layout.relief.max(1e-3);
        let preferred = self.layout.seed_elevation + w.elevation_preference * relief;
        let off = (self.grid.elevation[i] - preferred).abs() / (w.elevation_tolerance * relief);
        let steep = (crate::sim::terrain::slope_at(self.grid, i) - w.slope_free).max(0.0);
        ValueTerms {
            water,
            elevation: w.elevation * (1.0 - off).max(0.0),
            slope: -w.slope * steep / 10.0,
            ..Default::default()
        }
    }

    /// What the land at patch `i` offers works, from what no developer of
    /// a phase changes (the terrain, water, primaries and the housing
    /// count as the phase began): where industrial developers look when
    /// they move on.
    pub fn industrial_land(&self, i: usize) -> f32 {
        let mut t = self.land_terms(i);
        self.works_terms(i, &mut t);
        t.total()
    }

    /// The terms of works at patch `i` that read only the land, the
    /// primaries, the roads' accessibility and the housing count (none of
    /// which a developer of the phase changes): a trunk road close by,
    /// water, flat ground, no housing near, land away from the centre.
    fn works_terms(&self, i: usize, t: &mut ValueTerms) {
        self.works_terms_at(i, t, self.accessibility(self.grid.position(i)));
    }

    /// [`Self::works_terms`] with the site's accessibility read already.
    fn works_terms_at(&self, i: usize, t: &mut ValueTerms, access: f32) {
        let w = &self.params.value;
        let primary = self.grid.primary_distance[i];
        if primary != UNSTAMPED {
            t.primary = w.industrial_primary * (1.0 - primary as f32 / 300.0).max(0.0);
        }
        let water_d = self.grid.water_distance[i];
        if water_d != UNSTAMPED {
            t.water += w.industrial_water * halving(water_d, w.water_falloff);
        }
        let grade = crate::sim::terrain::slope_at(self.grid, i);
        t.flat = -w.industrial_slope * (grade - w.industrial_flat_grade).max(0.0);
        let homes = self.grid.housing_count[i] as f32;
        t.nuisance = -w.industrial_housing * (homes / w.nuisance_patches.max(1.0)).min(1.0);
        t.access = w.industrial_access * access;
    }

    /// Value of patch `p` to a developer of `kind` building at `density`;
    /// patches of plot `own_plot` are ignored when looking at the neighbours.
    pub fn terms(&self, p: IVec2, kind: LandUse, density: u16, own_plot: u32) -> ValueTerms {
        self.site(p, kind, own_plot).at(density)
    }

    /// The value of patch `p` to a developer of `kind` at `density` and at
    /// one storey more (the same as two calls of [`Self::terms`], reading
    /// the neighbourhood and the roads once).
    pub fn terms_and_one_more(
        &self,
        p: IVec2,
        kind: LandUse,
        density: u16,
        own_plot: u32,
    ) -> (ValueTerms, ValueTerms) {
        let site = self.site(p, kind, own_plot);
        (site.at(density), site.at(density + 1))
    }

    /// Everything of the value of `p` to `kind` that does not depend on the
    /// density built there.
    fn site(&self, p: IVec2, kind: LandUse, own_plot: u32) -> Site {
        self.site_in(&self.surroundings(p, own_plot), p, kind)
    }

    /// The value of patch `p` to a developer of each of `kinds` at
    /// `density`, no plot left out of the neighbours (the same as a call of
    /// [`Self::terms`] with `own_plot` 0 for each), reading the roads once
    /// and the neighbours from `sums` (made by [`Self::neighbour_sums`] over
    /// a box holding `p`): for the patches of a plot, a fraction of the work
    /// of scanning each one's neighbourhood.
    pub fn terms_for_in<const N: usize>(
        &self,
        sums: &NeighbourSums,
        p: IVec2,
        kinds: [LandUse; N],
        density: u16,
    ) -> [ValueTerms; N] {
        let around = self.surroundings_with(p, self.neighbours_from(sums, p));
        kinds.map(|kind| self.site_in(&around, p, kind).at(density))
    }

    /// Summed-area tables of the developed neighbours (homes, shops, works
    /// and their density) over the box `lo..=hi` grown by the neighbourhood
    /// radius and clamped to the grid, for [`Self::terms_for_in`].
    pub fn neighbour_sums(&self, lo: IVec2, hi: IVec2) -> NeighbourSums {
        let r = IVec2::splat(self.params.neighbourhood_radius as i32);
        let (lo, hi) = (self.grid.clamp(lo - r), self.grid.clamp(hi + r));
        let side = (hi.x - lo.x + 2) as usize;
        let rows = (hi.y - lo.y + 2) as usize;
        let mut sums = vec![[0u32; 4]; side * rows];
        for y in 0..rows - 1 {
            let mut row = [0u32; 4];
            for x in 0..side - 1 {
                let i = self.grid.index(lo + IVec2::new(x as i32, y as i32));
                let cell = neighbour_cell(self.grid.land_use[i], self.grid.density[i]);
                let above = sums[y * side + x + 1];
                for k in 0..4 {
                    row[k] += cell[k];
                    sums[(y + 1) * side + x + 1][k] = above[k] + row[k];
                }
            }
        }
        NeighbourSums { lo, hi, side, sums }
    }

    /// [`Self::neighbours`] of `p` (no plot left out) from `sums`.
    fn neighbours_from(&self, sums: &NeighbourSums, p: IVec2) -> Neighbours {
        let r = IVec2::splat(self.params.neighbourhood_radius as i32);
        let lo = self.grid.clamp(p - r);
        let hi = self.grid.clamp(p + r);
        debug_assert!(lo.cmpge(sums.lo).all() && hi.cmple(sums.hi).all());
        let at = |q: IVec2| {
            let l = q - sums.lo;
            sums.sums[l.y as usize * sums.side + l.x as usize]
        };
        // Inclusive box lo..=hi: corners at hi + 1 and lo.
        let (a, b, c, d) = (
            at(hi + IVec2::ONE),
            at(IVec2::new(lo.x, hi.y + 1)),
            at(IVec2::new(hi.x + 1, lo.y)),
            at(lo),
        );
        // The window's sums, less the centre's own cell.
        let i = self.grid.index(p);
        let centre = neighbour_cell(self.grid.land_use[i], self.grid.density[i]);
        Neighbours {
            cells: ((hi.x - lo.x + 1) * (hi.y - lo.y + 1)) as u32 - 1,
            counts: std::array::from_fn(|k| a[k] + d[k] - b[k] - c[k] - centre[k]),
        }
    }

    /// What the value of `p` reads of the place whatever use is built
    /// there: the land's terms, the roads, accessibility and the built
    /// neighbours (patches of plot `own_plot` left out).
    fn surroundings(&self, p: IVec2, own_plot: u32) -> Surroundings {
        self.surroundings_with(p, self.neighbours(p, own_plot))
    }

    /// [`Self::surroundings`] with the neighbours counted already.
    fn surroundings_with(&self, p: IVec2, hood: Neighbours) -> Surroundings {
        let i = self.grid.index(p);
        Surroundings {
            land: self.land_terms(i),
            road_density: road_density(self.grid, self.layout, i),
            // Frontage on a primary counts as on a street (commercial strips).
            road_distance: self.grid.road_access(i) as f32,
            access: self.accessibility(p),
            hood,
        }
    }

    /// [`Self::site`] from the surroundings of `p` read once.
    fn site_in(&self, around: &Surroundings, p: IVec2, kind: LandUse) -> Site {
        let w = &self.params.value;
        let i = self.grid.index(p);
        let mut t = around.land;
        let rd = around.road_density;
        let dist = around.road_distance;
        let reach = self.params.service_distance as f32 + 1.0;
        // Commercial wants the frontage itself; residential prefers a patch or two back.
        let frontage = 1.0 / dist.max(1.0);
        let set_back = (1.0 - (dist - 2.0).abs() / reach).clamp(0.0, 1.0);
        let hood = around.hood.of(kind);
        let max_density = self.params.max_density_for(kind) as f32;
        let access = around.access;
        let demand;
        match kind {
            LandUse::Commercial => {
                let pivot = w.commercial_road_pivot.max(1e-3);
                t.road_density =
                    w.commercial_road_density * ((rd - pivot) / pivot).clamp(-1.5, 1.5);
                // Frontage is worth what passes by it: most where the city
                // is quickest to reach.
                let passing = 1.0 - w.frontage_access + w.frontage_access * access;
                t.road_proximity = w.commercial_road_proximity * frontage * passing;
                // Agglomeration: dense neighbours raise the demand, so downtowns grow up
                // where the network is densest.
                let crowd = hood.mean_density.unwrap_or(0.0) / max_density;
                demand = (rd / (1.25 * pivot)).min(1.0) * (0.4 * hood.built + 0.6 * crowd);
                t.access = w.commercial_access * access;
                let works = self.grid.industry_count[i] as f32;
                t.nuisance = -w.commerce_nuisance * (works / w.nuisance_patches.max(1.0)).min(1.0);
            }
            LandUse::Industrial => {
                // Works want flat land by a trunk road and water, away from
                // housing; they take frontage for their yards and little
                // from accessibility or the crowd.
                t.road_proximity = w.industrial_frontage * frontage;
                self.works_terms_at(i, &mut t, access);
                demand = 0.3 * hood.built;
            }
            _ => {
                let pivot = w.residential_road_pivot.max(1e-3);
                t.road_density =
                    w.residential_road_density * ((pivot - rd) / pivot).clamp(-1.5, 0.5);
                t.road_proximity = w.residential_road_proximity * set_back;
                let crowd = hood.mean_density.unwrap_or(0.0) / max_density;
                demand = 0.3 * hood.built * hood.built + 0.3 * crowd;
                t.access = w.residential_access * access;
                let works = self.grid.industry_count[i] as f32;
                t.nuisance = -w.industry_nuisance * (works / w.nuisance_patches.max(1.0)).min(1.0);
                let parks = self.grid.park_count[i] as f32;
                t.amenity = w.park_amenity * (parks / w.park_patches.max(1.0)).min(1.0);
            }
        }
        t.cluster = w.cluster * hood.same - w.mixing * hood.other;
        let sweet = crate::sim::grid::Zone::honey_index(kind)
            .map_or(0.0, |h| self.grid.honey[h][i] as f32 / 255.0);
        // Accessible land is bid up and built denser (the bid-rent gradient);
        // honey also raises the demand: painted honey grows a dense district.
        let share = w.access_demand.clamp(0.0, 1.0);
        // Land the land terms prize (water, elevation) is bid up too.
        let prized = w.land_demand * t.land().max(0.0);
        let demand = (share * access + (1.0 - share) * demand + prized + 0.5 * sweet).min(1.0);
        let target = 1.0 + demand * (max_density - 1.0);
        if self.grid.zone[i].favours(kind) {
            t.zone = w.zone;
        }
        t.honey = w.honey * sweet;
        Site {
            terms: t,
            mean_density: hood.mean_density,
            target,
            max_density,
            disparity: w.disparity,
            tolerance: w.disparity_tolerance,
            tolerance_share: w.disparity_tolerance_share,
            density_demand: w.density_demand,
        }
    }

    /// Accessibility of patch `p`, 0 to 1: one half for every
    /// `access_halving_s` of travel time to the city's seeds along the
    /// roads, 0 where no road within the roaming distance reaches one.
    pub fn accessibility(&self, p: IVec2) -> f32 {
        let i = self.grid.index(p);
        let roam = self.params.developer_roam_distance as i32 + 1;
        let radius = (self.grid.road_distance[i] as i32 + 1).min(roam);
        let t = crate::sim::access::time_at(self.grid, p, radius);
        if t == crate::sim::access::UNREACHED {
            return 0.0;
        }
        let halving = self.params.value.access_halving_s.max(1.0) * 10.0;
        access_halving(t, halving)
    }

    /// The value patch `i` has now: for a building, that of its use at its
    /// density; for open land, the best a new building (density 1) of any
    /// developed use would have there; 0 on roads, water and public land. Computed from the grid as
    /// it stands, never stored.
    pub fn current_value(&self, i: usize) -> f32 {
        if self.grid.is_road(i) || self.grid.water[i] {
            return 0.0;
        }
        let p = self.grid.position(i);
        match self.grid.land_use[i] {
            LandUse::Empty => LandUse::BUILT
                .iter()
                .map(|&kind| self.terms(p, kind, 1, 0).total())
                .fold(f32::MIN, f32::max),
            kind if kind.is_public() => 0.0,
            kind => self
                .terms(p, kind, self.grid.density[i], self.grid.plot_id[i])
                .total(),
        }
    }

    /// The built neighbours of `p` within `neighbourhood_radius`, counted
    /// by use (patches of plot `own_plot` and `p` itself left out).
    fn neighbours(&self, p: IVec2, own_plot: u32) -> Neighbours {
        let r = self.params.neighbourhood_radius as i32;
        let mut n = Neighbours::default();
        let grid = self.grid;
        let lo = grid.clamp(p - IVec2::splat(r));
        let hi = grid.clamp(p + IVec2::splat(r));
        let width = grid.width() as usize;
        let centre = grid.index(p);
        // Row by row over slices (asked for every value a developer weighs).
        for y in lo.y..=hi.y {
            let start = y as usize * width + lo.x as usize;
            let end = y as usize * width + hi.x as usize + 1;
            let rows = grid.land_use[start..end]
                .iter()
                .zip(&grid.plot_id[start..end])
                .zip(&grid.density[start..end]);
            // Branch-free (the same integers as testing each cell), summed
            // in locals so the row's loop stays tight.
            let mut row = [0u32; 5];
            for (k, ((&use_, &plot), &density)) in rows.enumerate() {
                let kept = !((start + k == centre) | (own_plot != 0 && plot == own_plot)) as u32;
                let [h, c, w, d] = neighbour_cell(use_, density);
                row[0] += kept;
                row[1] += h * kept;
                row[2] += c * kept;
                row[3] += w * kept;
                row[4] += d * kept;
            }
            n.cells += row[0];
            for k in 0..4 {
                n.counts[k] += row[k + 1];
            }
        }
        n
    }
}

/// What a patch adds to its neighbours' counts: one home, shop or works
/// (the three developed uses, [`LandUse::is_developed`]; open land and
/// public land are neither neighbours of the same use nor of another),
/// and its density if it is one of them.
fn neighbour_cell(use_: LandUse, density: u16) -> [u32; 4] {
    [
        (use_ == LandUse::Residential) as u32,
        (use_ == LandUse::Commercial) as u32,
        (use_ == LandUse::Industrial) as u32,
        use_.is_developed() as u32 * density as u32,
    ]
}

/// Summed-area tables of a box of the grid for
/// [`ValueContext::terms_for_in`]: for every corner, the homes, shops and
/// works above and to the left of it and their summed density.
pub struct NeighbourSums {
    lo: IVec2,
    hi: IVec2,
    side: usize,
    sums: Vec<[u32; 4]>,
}

/// What [`ValueContext::surroundings`] reads.
struct Surroundings {
    land: ValueTerms,
    road_density: f32,
    road_distance: f32,
    access: f32,
    hood: Neighbours,
}

/// The neighbours of a site: the cells looked at, and the sums of their
/// [`neighbour_cell`]s (homes, shops, works, their density).
#[derive(Default)]
struct Neighbours {
    cells: u32,
    counts: [u32; 4],
}

impl Neighbours {
    /// The neighbourhood as a developer of `kind` sees it.
    fn of(&self, kind: LandUse) -> Neighbourhood {
        let built: u32 = self.counts[..3].iter().sum();
        let same = match kind {
            LandUse::Residential => self.counts[0],
            LandUse::Commercial => self.counts[1],
            LandUse::Industrial => self.counts[2],
            _ => 0,
        };
        let other = built - same;
        let cells = self.cells.max(1) as f32;
        Neighbourhood {
            same: same as f32 / cells,
            other: other as f32 / cells,
            built: built as f32 / cells,
            mean_density: (built > 0).then(|| self.counts[3] as f32 / built as f32),
        }
    }
}

/// Distances [`halving`] keeps a table for.
const HALVING_TABLE: usize = 4096;

thread_local! {
    /// `0.5^(d / falloff)` for d below [`HALVING_TABLE`], for the falloff
    /// (as bits) it was made for: the water term is asked for constantly,
    /// with few distinct distances.
    static HALVINGS: std::cell::RefCell<(u32, Vec<f32>)> = const { std::cell::RefCell::new((u32::MAX, Vec::new())) };
}

/// Travel times (tenths of a second) [`access_halving`] keeps a table for.
const ACCESS_TABLE: usize = 16384;

thread_local! {
    /// `0.5^(t / halving)` for t below [`ACCESS_TABLE`], for the halving
    /// (as bits) it was made for.
    static ACCESS_HALVINGS: std::cell::RefCell<(u32, Vec<f32>)> = const { std::cell::RefCell::new((u32::MAX, Vec::new())) };
}

/// `0.5^(t / halving)` (see [`tabled_halving`]): accessibility is asked for
/// with every value a developer weighs.
fn access_halving(t: u32, halving: f32) -> f32 {
    tabled_halving(&ACCESS_HALVINGS, ACCESS_TABLE, t, halving)
}

/// `0.5^(d / falloff)` (see [`tabled_halving`]).
fn halving(d: u16, falloff: f32) -> f32 {
    tabled_halving(&HALVINGS, HALVING_TABLE, d as u32, falloff)
}

/// `0.5^(x / scale)`, from the pinned `libm`, through `table` (the values
/// below `size` for the scale, as bits, it was made for), so the result is
/// the same bits either way.
fn tabled_halving(
    table: &'static std::thread::LocalKey<std::cell::RefCell<(u32, Vec<f32>)>>,
    size: usize,
    x: u32,
    scale: f32,
) -> f32 {
    let exact = |x: u32| libm::powf(0.5, x as f32 / scale);
    if x as usize >= size {
        return exact(x);
    }
    table.with(|cell| {
        let mut table = cell.borrow_mut();
        if table.0 != scale.to_bits() {
            table.1 = (0..size as u32).map(exact).collect();
            table.0 = scale.to_bits();
        }
        table.1[x as usize]
    })
}
