use sprawl::cli::city_app;
use sprawl::sim::grid::PatchGrid;
use sprawl::sim::stats::CityStats;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut app = city_app(std::path::Path::new(&args[1]), None, Some(1)).unwrap();
    sprawl::sim::step(&mut app, args[2].parse().unwrap());
    println!("{:?}", app.world().resource::<CityStats>());
    let g = app.world().resource::<PatchGrid>();
    let c = bevy::math::IVec2::new(110, 120);
    for y in -12..=12 {
        let mut line = String::new();
        for x in -12..=12 {
            let i = g.index(c + bevy::math::IVec2::new(x, y));
            let ch = if g.is_road(i) {
                '#'
            } else if g.water[i] {
                '~'
            } else if g.land_use[i] as u8 == 1 {
                'r'
            } else if g.land_use[i] as u8 == 2 {
                'c'
            } else {
                let d = g.road_distance[i];
                if d > 9 {
                    '.'
                } else {
                    char::from(b'0' + d as u8)
                }
            };
            line.push(ch);
        }
        println!("{line}");
    }
}
