//! Files in and out: level files, atomic writes, the map image and the stats CSV.

pub mod atomic;
pub mod level;
pub mod map;
pub mod save;
