//! Lots (issue 14): cut from blocks and along the frontier, every one with
//! a street frontage, rasterised by patch centre; buildings on footprints
//! inside their lots and clear of the roads; lot sizes ordered by use; a
//! split that stays put when an unrelated street is added; and ages that
//! restart when a building is replaced by one of another form. One shared
//! fixture grows the small test level on four seeds; the lot medians are
//! read from the value tests' default fixture (the README's batch).

use std::sync::OnceLock;

use bevy::math::{IVec2, Vec2};
use sprawl::scene::buildings::{plot_footprint, setback};
use sprawl::scene::streets::RoadBuffer;
use sprawl::sim::grid::{LandUse, ORTHOGONAL, PatchGrid, RoadClass};
use sprawl::sim::lots::{self, Limits, Shape, form_of, frontage, ring_area};
use sprawl::sim::setup::CityLayout;
use sprawl::sim::stats::CityStats;
use sprawl::sim::streets::StreetGraph;

use crate::common::{grow, small_level};
use crate::value::{SEEDS, Variant, figures};

/// A grown small city.
struct City {
    grid: PatchGrid,
    graph: StreetGraph,
    stats: CityStats,
    layout: CityLayout,
    tick: u32,
}

/// Ticks each small city grows.
const TICKS: u32 = 1500;

fn fixture() -> &'static Vec<City> {
    static CITIES: OnceLock<Vec<City>> = OnceLock::new();
    CITIES.get_or_init(|| {
        std::thread::scope(|scope| {
            let handles: Vec<_> = SEEDS
                .iter()
                .map(|&seed| {
                    scope.spawn(move || {
                        let mut level = small_level();
                        level.seed = seed;
                        let mut app = grow(&level, TICKS);
                        sprawl::sim::streets::refresh(app.world_mut());
                        let world = app.world();
                        City {
                            grid: world.resource::<PatchGrid>().clone(),
                            graph: world.resource::<StreetGraph>().clone(),
                            stats: world.resource::<CityStats>().clone(),
                            layout: world.resource::<CityLayout>().clone(),
                            tick: world.resource::<sprawl::sim::SimClock>().tick,
                        }
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    })
}

/// Even-odd test of a point against rings.
fn inside(rings: &[Vec<Vec2>], p: Vec2) -> bool {
    let mut odd = false;
    for ring in rings {
        let n = ring.len();
        for k in 0..n {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                odd = !odd;
            }
        }
    }
    odd
}

#[test]
fn every_lot_has_a_frontage_and_holds_its_patches() {
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let grid = &city.grid;
        let (mut lots, mut vacant, mut patches) = (0, 0, 0);
        for (k, lot) in grid.lots.iter().enumerate() {
            if lot.size == IVec2::ZERO {
                continue;
            }
            let id = k as u32 + 1;
            lots += 1;
            assert!(lot.area() >= 1, "seed {seed}: lot {id} holds no patch");
            assert!(
                frontage(grid, lot.patches()) > 0,
                "seed {seed}: lot {id} at {} has no street frontage",
                lot.min
            );
            // The polygon in metres, rasterised by patch centre, gives back
            // exactly the lot's patches (its box and a patch round it).
            let rings = lot.rings(sprawl::sim::units::METRES_PER_PATCH);
            let area: f32 = rings.iter().map(|r| ring_area(r)).sum();
            assert!((area - lot.area() as f32 * 100.0).abs() < 1e-2, "{area}");
            for y in lot.min.y - 1..=lot.min.y + lot.size.y {
                for x in lot.min.x - 1..=lot.min.x + lot.size.x {
                    let q = IVec2::new(x, y);
                    let centre = (q.as_vec2() + Vec2::splat(0.5)) * 10.0;
                    assert_eq!(inside(&rings, centre), lot.contains(q));
                }
            }
            for q in lot.patches() {
                let i = grid.index(q);
                patches += 1;
                assert_eq!(grid.lot_id[i], id);
                assert!(!grid.is_road(i) && !grid.water[i]);
            }
            let first = grid.index(lot.patches().next().unwrap());
            if grid.plot_id[first] == 0 {
                vacant += 1;
                assert!(
                    lot.patches()
                        .all(|q| grid.land_use[grid.index(q)] == LandUse::Empty)
                );
            }
        }
        let layer = grid.lot_id.iter().filter(|id| **id != 0).count();
        assert_eq!(layer, patches, "the lot layer holds the lots' patches only");
        // Every building of a private use stands on a lot, covering it.
        let mut on_lots = 0;
        for plot in grid.plots.iter().filter(|p| p.land_use.is_developed()) {
            assert_ne!(plot.lot, 0, "seed {seed}: a building on no lot");
            assert_eq!(grid.lots[plot.lot as usize - 1], plot.shape());
            on_lots += 1;
        }
        println!("seed {seed}: {lots} lots ({vacant} vacant), {on_lots} buildings on lots");
        assert!(on_lots > 100);
    }
}

#[test]
fn footprints_stay_inside_their_lots_and_clear_of_the_roads() {
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let (grid, graph) = (&city.grid, &city.graph);
        let whole = RoadBuffer::whole(graph);
        let (mut n, mut dropped, mut covered) = (0, 0, 0.0f64);
        for plot in grid.plots.iter().filter(|p| p.land_use.is_developed()) {
            n += 1;
            let (r_min, r_size) = plot.rect_of_building();
            // The building's rectangle is the lot's own land.
            for y in 0..r_size.y {
                for x in 0..r_size.x {
                    assert!(plot.contains(r_min + IVec2::new(x, y)));
                }
            }
            let near = RoadBuffer::near(graph, grid, plot.min - IVec2::ONE, plot.min + plot.size);
            let Some((lo, hi)) = plot_footprint(plot, &near) else {
                dropped += 1;
                continue;
            };
            // Inside the lot's lines by at least the setback, clear of
            // every ribbon and junction of the city.
            let s = setback(plot.land_use) - 1e-4;
            assert!(
                lo.cmpge(r_min.as_vec2() + s).all()
                    && hi.cmple((r_min + r_size).as_vec2() - s).all()
            );
            assert!(
                whole.rect_clear(lo, hi, 0.0),
                "seed {seed}: a footprint at {lo} crosses a road"
            );
            covered += ((hi - lo).x * (hi - lo).y) as f64 / plot.area() as f64;
        }
        println!(
            "seed {seed}: {n} footprints, {dropped} left out, mean cover {:.2} of the lot",
            covered / (n - dropped) as f64
        );
        assert!(dropped * 100 < n, "{dropped} of {n} left out");
    }
}

#[test]
fn lot_sizes_are_ordered_by_use() {
    let res = figures(Variant::Default, |m| {
        m.lots.residential.median_area_m2.unwrap()
    });
    let com = figures(Variant::Default, |m| {
        m.lots.commercial.median_area_m2.unwrap()
    });
    let ind = figures(Variant::Default, |m| {
        m.lots.industrial.median_area_m2.unwrap()
    });
    let front = figures(Variant::Default, |m| m.lots.frontage_share.unwrap());
    println!(
        "median lot m²: homes {res:?}, commerce {com:?}, industry {ind:?}; frontage {front:?}"
    );
    for k in 0..SEEDS.len() {
        assert_eq!(front[k], 1.0, "every lot has a street frontage");
        assert!((250.0..=800.0).contains(&res[k]), "homes {}", res[k]);
        assert!((500.0..=2500.0).contains(&com[k]), "commerce {}", com[k]);
        assert!(ind[k] >= 2000.0, "industry {}", ind[k]);
        assert!(res[k] < com[k] && com[k] < ind[k]);
    }
}

#[test]
fn a_split_stays_put_when_an_unrelated_street_is_added() {
    let coarse = Limits {
        max_area: 24,
        max_frontage: lots::COARSE_FRONTAGE,
        irregularity: 0.3,
    };
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let grid = &city.grid;
        // Open land beside a street, where a developer would cut lots.
        let sites: Vec<IVec2> = (0..grid.len())
            .filter(|&i| lots::lottable(grid, i))
            .map(|i| grid.position(i))
            .filter(|p| ORTHOGONAL.iter().any(|d| grid.is_road_at(*p + *d)))
            .collect();
        assert!(sites.len() > 20, "seed {seed}: open land by the streets");
        let before: Vec<_> = sites
            .iter()
            .map(|p| lots::plan_lot(grid, coarse, *p, LandUse::Residential).0)
            .collect();
        // A new street somewhere else: across a vacant lot far from the
        // first site, or on open land.
        let mut after = grid.clone();
        let far = *sites.last().unwrap();
        let street: Vec<IVec2> = (0..3).map(|k| far + IVec2::new(k, 0)).collect();
        // The lots the street is laid over: vacant ones (it goes round
        // nothing built).
        let touched: Vec<u32> = street
            .iter()
            .filter_map(|q| after.try_index(*q))
            .filter(|i| after.land_use[*i] == LandUse::Empty)
            .map(|i| after.lot_id[i])
            .filter(|id| *id != 0)
            .collect();
        let kept: Vec<(usize, Shape)> = after
            .lots
            .iter()
            .copied()
            .enumerate()
            .filter(|(k, s)| s.size != IVec2::ZERO && !touched.contains(&(*k as u32 + 1)))
            .collect();
        for q in &street {
            if after
                .try_index(*q)
                .is_some_and(|i| after.land_use[i] == LandUse::Empty)
            {
                sprawl::sim::roads::lay_road(
                    &mut after,
                    &city.layout,
                    *q,
                    RoadClass::Tertiary,
                    city.tick,
                );
            }
        }
        // Every lot the street does not touch keeps its id and shape...
        for (k, shape) in &kept {
            assert_eq!(after.lots[*k], *shape, "seed {seed}: lot {} changed", k + 1);
        }
        for id in &touched {
            assert_eq!(
                after.lots[*id as usize - 1].size,
                IVec2::ZERO,
                "a touched vacant lot goes"
            );
        }
        // ...and a site whose block and windows the street leaves alone is
        // cut exactly as before.
        let (mut same, mut compared) = (0, 0);
        for (p, plan) in sites.iter().zip(&before) {
            let Some(plan) = plan else { continue };
            let clear = |q: IVec2| (q - far).abs().max_element() > 12;
            if !clear(plan.window.0) || !clear(plan.window.1) || !clear(*p) {
                continue;
            }
            let (lo, hi) = plan.window;
            if street
                .iter()
                .any(|q| q.cmpge(lo).all() && q.cmple(hi).all())
            {
                continue;
            }
            compared += 1;
            if lots::plan_lot(&after, coarse, *p, LandUse::Residential)
                .0
                .as_ref()
                == Some(plan)
            {
                same += 1;
            }
        }
        println!(
            "seed {seed}: {same} of {compared} cuts unchanged; {} lots kept",
            kept.len()
        );
        assert!(compared > 10);
        assert_eq!(same, compared);
    }
}

#[test]
fn rebuilding_restarts_age() {
    // Invariants on every seed: a building's age counts from its first
    // building or a later replacement, never past its last raise.
    for (city, seed) in fixture().iter().zip(SEEDS) {
        let grid = &city.grid;
        let mut standing = 0u32;
        for plot in grid.plots.iter().filter(|p| p.land_use.is_developed()) {
            standing += 1;
            let i = grid.index(plot.first_patch());
            assert!(plot.built <= plot.rebuilt && plot.rebuilt <= grid.tick_built[i]);
            if form_of(plot.land_use, grid.density[i]) == form_of(plot.land_use, 1) {
                assert_eq!(
                    plot.rebuilt, plot.built,
                    "seed {seed}: rebuilt without a step"
                );
            }
        }
        let ages = sprawl::sim::lot_metrics::lot_figures(grid, Some(&city.stats), city.tick).age;
        let civic = grid
            .plots
            .iter()
            .filter(|p| p.land_use == LandUse::Civic)
            .count() as u32;
        assert_eq!(ages.histogram.counts.iter().sum::<u32>(), standing + civic);
        println!(
            "seed {seed}: {standing} buildings ({} rebuilds, {} demolitions so far); median age {:?} ticks",
            city.stats.rebuilt, city.stats.demolished, ages.median_ticks
        );
    }
    // Houses one storey short of a terrace, followed on: each raised past
    // the step is replaced (its age restarts at that tick); the others
    // keep theirs.
    let mut app = grow(&small_level(), 1000);
    let watched: Vec<(u32, sprawl::sim::grid::Plot)> = {
        let grid = app.world().resource::<PatchGrid>();
        grid.plots
            .iter()
            .enumerate()
            .filter(|(_, p)| {
                p.land_use == LandUse::Residential
                    && grid.density[grid.index(p.first_patch())] == lots::HOUSE_MAX_STOREYS
            })
            .map(|(k, p)| (k as u32 + 1, *p))
            .collect()
    };
    sprawl::sim::step(&mut app, 500);
    let grid = app.world().resource::<PatchGrid>();
    let (mut raised, mut kept) = (0, 0);
    for (id, before) in &watched {
        let now = grid.plots[*id as usize - 1];
        if now.built != before.built || now.land_use != LandUse::Residential {
            continue; // demolished, and the id reused
        }
        let density = grid.density[grid.index(now.first_patch())];
        if density > lots::HOUSE_MAX_STOREYS {
            assert!(
                now.rebuilt > 1000,
                "a house raised to a terrace kept its age"
            );
            raised += 1;
        } else {
            assert_eq!(now.rebuilt, before.rebuilt);
            kept += 1;
        }
    }
    println!(
        "{} houses watched: {raised} became terraces (age restarted), {kept} stayed",
        watched.len()
    );
    assert!(raised > 0 && kept > 0);
}
