use sprawl::io::level::{GeneratedTerrain, Level, TerrainSource};
use sprawl::sim::grid::{LandUse, PatchGrid};
use sprawl::sim::metrics;
use sprawl::sim::stats::CityStats;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut level = if args[1] == "small" {
        Level {
            size: (128, 128),
            seed: 5,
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
        }
    } else {
        Level::load(std::path::Path::new(&args[1])).unwrap()
    };
    let ticks: u32 = args[2].parse().unwrap();
    if let Some(k) = args.get(3) {
        level.params.connector_k = k.parse().unwrap();
    }
    if let Some(d) = args.get(4) {
        level.params.road_style.grid_deviation = d.parse().unwrap();
    }
    if let Some(s) = args.get(5) {
        level.seed = s.parse().unwrap();
    }
    let mut app = sprawl::sim::headless_app(Some(1));
    sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
    sprawl::sim::step(&mut app, ticks);
    println!("{:?}", app.world().resource::<CityStats>());
    let g = app.world().resource::<PatchGrid>();
    println!("{:?}", metrics::network_shape(g));
    println!("res {:?}", metrics::siting(g, LandUse::Residential, 4));
    println!("com {:?}", metrics::siting(g, LandUse::Commercial, 4));
}
