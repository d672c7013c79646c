use sprawl::io::level::{GeneratedTerrain, Level, TerrainSource};
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::metrics;
use sprawl::sim::stats::CityStats;
fn main() {
    for k in [1.0f32, 5.0] {
        for seed in 1..=4u64 {
            let mut level = Level {
                size: (128, 128),
                seed,
                terrain: TerrainSource::Generated(GeneratedTerrain {
                    seed: 3,
                    octaves: 4,
                    frequency: 2.0,
                    water_level: 0.25,
                    relief: 40.0,
                    ..Default::default()
                }),
                city_seeds: vec![(64, 64)],
                ..Default::default()
            };
            level.params.connector_k = k;
            let mut app = sprawl::sim::headless_app(Some(1));
            sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
            sprawl::sim::step(&mut app, 1500);
            let s = app.world().resource::<CityStats>();
            let g = app.world().resource::<PatchGrid>();
            let n = metrics::network_shape(g);
            println!(
                "k={k} seed={seed} ext={} con={} patches={} loops/p={:.4} dead/p={:.4} demolished={} crej={:?} erej={:?}",
                s.extender_segments,
                s.connector_segments,
                n.patches,
                n.loops as f32 / n.patches as f32,
                n.dead_ends as f32 / n.patches as f32,
                s.demolished,
                s.connector_rejections,
                s.rejections
            );
        }
    }
}
