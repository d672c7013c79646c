//! Files in and out: level files, elevation images, atomic writes, the map image, the stats
//! CSV, `metrics.json` and the GeoJSON and glTF exports.

pub mod atomic;
pub mod dem;
pub mod geojson;
pub mod gltf;
pub mod level;
pub mod map;
pub mod metrics;
pub mod save;
