//! Files in and out: level files, atomic writes, the map image, the stats
//! CSV and `metrics.json`.

pub mod atomic;
pub mod level;
pub mod map;
pub mod metrics;
pub mod save;
