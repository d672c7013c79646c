use sprawl::io::level::Level;
use sprawl::sim::grid::{LandUse, PatchGrid};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level = Level::load(std::path::Path::new(&args[1])).unwrap();
    let ticks: u32 = args[2].parse().unwrap();
    let mut app = sprawl::sim::headless_app(Some(1));
    sprawl::sim::setup::found_city(app.world_mut(), &level).unwrap();
    sprawl::sim::step(&mut app, ticks);
    let g = app.world().resource::<PatchGrid>();
    for kind in [LandUse::Residential, LandUse::Commercial] {
        let mut hist = [0u32; 25];
        for i in 0..g.len() {
            if g.land_use[i] == kind {
                hist[g.density[i] as usize] += 1;
            }
        }
        println!("{kind:?} {:?}", &hist[1..]);
    }
}
