//! Every tunable parameter of the model, with its documented default.
//!
//! A level file may give as few of these as it likes: anything left out takes
//! the default written next to the field. [`SimParams::validate`] is the one
//! place that decides what is in range, so the CLI, the level loader and the
//! overseer UI all reject the same values.

use bevy::prelude::Resource;
use serde::{Deserialize, Serialize};

/// How roads are laid in a region: on a grid, near a grid, or freely.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadStyle {
    /// Distance between grid lines, in patches. Default 8.
    pub grid_spacing: u32,
    /// How far (in patches) a road may stray from the nearest grid line.
    /// 0 keeps every road exactly on the grid; half the spacing or more is fully organic. Default 8.
    pub grid_deviation: f32,
}

impl Default for RoadStyle {
    fn default() -> Self {
        Self {
            grid_spacing: 8,
            grid_deviation: 8.0,
        }
    }
}

impl RoadStyle {
    /// A style where roads follow no grid at all.
    pub fn organic() -> Self {
        Self::default()
    }

    /// Whether this style imposes no grid at all.
    pub fn is_organic(&self) -> bool {
        self.grid_deviation * 2.0 >= self.grid_spacing as f32
    }

    /// Distance of `coord` (relative to the grid origin) to the nearest grid line.
    fn line_offset(&self, coord: i32) -> i32 {
        let s = self.grid_spacing.max(1) as i32;
        let m = coord.rem_euclid(s);
        m.min(s - m)
    }

    /// Distance of patch `(dx, dy)` (relative to the grid origin) to the nearest grid line.
    pub fn grid_offset(&self, dx: i32, dy: i32) -> i32 {
        self.line_offset(dx).min(self.line_offset(dy))
    }

    /// Whether a road may run through the patch at `(dx, dy)` from the grid origin.
    pub fn allows(&self, dx: i32, dy: i32) -> bool {
        self.is_organic() || self.grid_offset(dx, dy) as f32 <= self.grid_deviation
    }
}

/// Weights of the developers' value functions (section 4 of the paper).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ValueWeights {
    /// Worth of land right next to water, fading with distance. Default 0.4.
    pub water: f32,
    /// Distance (patches) over which the water bonus halves. Default 10.
    pub water_falloff: f32,
    /// Worth of land at the preferred elevation. Default 0.3.
    pub elevation: f32,
    /// Preferred height above the city's mean elevation, as a fraction of the terrain relief. Default 0.05.
    pub elevation_preference: f32,
    /// How far from the preferred height (fraction of relief) the bonus fades out. Default 0.15.
    pub elevation_tolerance: f32,
    /// Worth of neighbours of the same land use (fraction of the neighbourhood). Default 1.0.
    pub cluster: f32,
    /// Penalty for neighbours of the other built land use. Default 0.4.
    pub mixing: f32,
    /// Penalty per unit of density difference to the neighbourhood mean, relative to the max density. Default 2.0.
    pub disparity: f32,
    /// How much commercial developers like road density. Default 2.5.
    pub commercial_road_density: f32,
    /// Road density (fraction of road patches nearby) at which commercial land breaks even. Default 0.2.
    pub commercial_road_pivot: f32,
    /// How much commercial developers like being right on a road. Default 1.0.
    pub commercial_road_proximity: f32,
    /// How much residential developers dislike road density. Default 2.0.
    pub residential_road_density: f32,
    /// Road density above which residential land loses value. Default 0.16.
    pub residential_road_pivot: f32,
    /// How much residential developers like being near (not on) a road. Default 0.2.
    pub residential_road_proximity: f32,
    /// Worth of density that meets the site's demand: the gain that makes developers build up. Default 1.0.
    pub density_demand: f32,
    /// Bonus for building the land use a painted zone asks for. Default 1.0.
    pub zone: f32,
    /// Pull of painted honey on the developer kind it attracts, at full strength. Default 1.5.
    pub honey: f32,
}

impl Default for ValueWeights {
    fn default() -> Self {
        Self {
            water: 0.4,
            water_falloff: 10.0,
            elevation: 0.3,
            elevation_preference: 0.05,
            elevation_tolerance: 0.15,
            cluster: 1.0,
            mixing: 0.4,
            disparity: 2.0,
            commercial_road_density: 2.5,
            commercial_road_pivot: 0.2,
            commercial_road_proximity: 1.0,
            residential_road_density: 2.0,
            residential_road_pivot: 0.16,
            residential_road_proximity: 0.2,
            density_demand: 1.0,
            zone: 1.0,
            honey: 1.5,
        }
    }
}

/// Every model parameter. Each field's default is in its doc comment.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// Number of road extender agents. Default 6.
    pub extenders: u32,
    /// Number of road connector agents. Default 8.
    pub connectors: u32,
    /// Number of residential developer agents. Default 60.
    pub residential_developers: u32,
    /// Number of commercial developer agents. Default 30.
    pub commercial_developers: u32,

    /// Radius (patches) within which a road patch stamps its distance. Default 16.
    pub road_stamp_radius: u32,
    /// Land farther than this from a road (patches) is unserviced. Default 4.
    pub service_distance: u32,
    /// Extenders never roam farther than this (patches) from developed land. Default 6.
    pub extender_roam_distance: u32,
    /// Patches an extender walks per tick. Default 3.
    pub extender_steps: u32,
    /// Longest road segment (patches) an agent may propose. Default 24.
    pub max_segment_length: u32,
    /// Longest allowed ratio of a segment's length to the straight distance between its ends. Default 2.0.
    pub max_detour: f32,
    /// Largest fraction of road patches around a new segment's start. Default 0.3.
    pub max_road_density: f32,
    /// Half-size (patches) of the square window in which road density is counted. Default 4.
    pub road_density_radius: u32,
    /// No new junction closer than this (patches) to an existing intersection. Default 2.
    pub min_intersection_spacing: u32,
    /// Steepest elevation change (metres) a road may take between two patches. Default 3.0.
    pub max_road_slope: f32,
    /// Extra path cost per metre of elevation change, so roads avoid hills. Default 1.0.
    pub slope_cost: f32,
    /// Buildings up to this density may be cut through (demolished) by a new road; denser ones block it. Default 6.
    pub max_demolish_density: u16,
    /// Longest stretch of water (patches) a road may bridge; 0 forbids bridges. Default 6.
    pub max_bridge_length: u32,
    /// The road style outside any road region. Default: organic (spacing 8, deviation 8).
    pub road_style: RoadStyle,
    /// Origin of the road grid as (x, y). Default: the first city seed.
    pub grid_origin: Option<(i32, i32)>,
    /// Radius (patches) within which a connector samples a road patch to reach. Default 10.
    pub connector_radius: u32,
    /// A connector builds when the network path is longer than k times the Manhattan distance. Default 2.0.
    pub connector_k: f32,
    /// Road patches a connector wanders per tick. Default 4.
    pub connector_steps: u32,
    /// Length (patches) of each arm of the road cross laid at a city seed. Default 4.
    pub seed_road_length: u32,

    /// Developers roam within this distance (patches) of a road. Default 4.
    pub developer_roam_distance: u32,
    /// Farthest a developer hops (patches) in one tick. Default 4.
    pub developer_hop: u32,
    /// Largest plot side (patches); plots span 1x1 up to this square. Default 3.
    pub max_plot_side: u32,
    /// Highest density a building may reach. Default 24.
    pub max_density: u16,
    /// Half-size (patches) of the neighbourhood developers look at. Default 2.
    pub neighbourhood_radius: u32,
    /// Weights of the value functions.
    pub value: ValueWeights,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            extenders: 6,
            connectors: 8,
            residential_developers: 60,
            commercial_developers: 30,
            road_stamp_radius: 16,
            service_distance: 4,
            extender_roam_distance: 6,
            extender_steps: 3,
            max_segment_length: 24,
            max_detour: 2.0,
            max_road_density: 0.3,
            road_density_radius: 4,
            min_intersection_spacing: 2,
            max_road_slope: 3.0,
            slope_cost: 1.0,
            max_demolish_density: 6,
            max_bridge_length: 6,
            road_style: RoadStyle::default(),
            grid_origin: None,
            connector_radius: 10,
            connector_k: 2.0,
            connector_steps: 4,
            seed_road_length: 4,
            developer_roam_distance: 4,
            developer_hop: 4,
            max_plot_side: 3,
            max_density: 24,
            neighbourhood_radius: 2,
            value: ValueWeights::default(),
        }
    }
}

/// Most agents of one kind a level may ask for.
pub const MAX_AGENTS_PER_KIND: u32 = 100_000;
/// Largest radius parameter accepted, in patches.
pub const MAX_RADIUS: u32 = 256;

impl SimParams {
    /// Checks every value is usable; the error names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        let counts = [
            ("extenders", self.extenders),
            ("connectors", self.connectors),
            ("residential_developers", self.residential_developers),
            ("commercial_developers", self.commercial_developers),
        ];
        for (name, n) in counts {
            if n > MAX_AGENTS_PER_KIND {
                return Err(format!(
                    "params.{name} = {n} is above the maximum of {MAX_AGENTS_PER_KIND}"
                ));
            }
        }
        let radii = [
            ("road_stamp_radius", self.road_stamp_radius, 1),
            ("service_distance", self.service_distance, 1),
            ("extender_roam_distance", self.extender_roam_distance, 0),
            ("max_segment_length", self.max_segment_length, 1),
            ("road_density_radius", self.road_density_radius, 1),
            ("min_intersection_spacing", self.min_intersection_spacing, 0),
            ("connector_radius", self.connector_radius, 1),
            ("developer_roam_distance", self.developer_roam_distance, 0),
            ("developer_hop", self.developer_hop, 1),
            ("max_plot_side", self.max_plot_side, 1),
            ("neighbourhood_radius", self.neighbourhood_radius, 1),
            ("road_style.grid_spacing", self.road_style.grid_spacing, 1),
            ("max_bridge_length", self.max_bridge_length, 0),
        ];
        for (name, v, min) in radii {
            if v < min || v > MAX_RADIUS {
                return Err(format!(
                    "params.{name} = {v} is out of range (expected {min} to {MAX_RADIUS})"
                ));
            }
        }
        if self.service_distance >= self.road_stamp_radius {
            return Err(format!(
                "params.service_distance ({}) must be smaller than params.road_stamp_radius ({})",
                self.service_distance, self.road_stamp_radius
            ));
        }
        if self.max_density == 0 {
            return Err("params.max_density must be at least 1".into());
        }
        let positive = [
            ("max_detour", self.max_detour, 1.0),
            ("connector_k", self.connector_k, 1.0),
        ];
        for (name, v, min) in positive {
            if !v.is_finite() || v < min {
                return Err(format!(
                    "params.{name} = {v} is out of range (expected a number of at least {min})"
                ));
            }
        }
        let non_negative = [
            ("max_road_density", self.max_road_density),
            ("max_road_slope", self.max_road_slope),
            ("slope_cost", self.slope_cost),
            ("road_style.grid_deviation", self.road_style.grid_deviation),
        ];
        for (name, v) in non_negative {
            check_non_negative(name, v)?;
        }
        self.value.validate()
    }
}

impl ValueWeights {
    /// Checks every weight is a finite number, and the scales are positive.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            ("water", self.water),
            ("water_falloff", self.water_falloff),
            ("elevation", self.elevation),
            ("elevation_preference", self.elevation_preference),
            ("elevation_tolerance", self.elevation_tolerance),
            ("cluster", self.cluster),
            ("mixing", self.mixing),
            ("disparity", self.disparity),
            ("commercial_road_density", self.commercial_road_density),
            ("commercial_road_pivot", self.commercial_road_pivot),
            ("commercial_road_proximity", self.commercial_road_proximity),
            ("residential_road_density", self.residential_road_density),
            ("residential_road_pivot", self.residential_road_pivot),
            (
                "residential_road_proximity",
                self.residential_road_proximity,
            ),
            ("density_demand", self.density_demand),
            ("zone", self.zone),
            ("honey", self.honey),
        ];
        for (name, v) in all {
            if !v.is_finite() {
                return Err(format!("params.value.{name} = {v} is not a finite number"));
            }
        }
        for (name, v) in [
            ("water_falloff", self.water_falloff),
            ("elevation_tolerance", self.elevation_tolerance),
        ] {
            if v <= 0.0 {
                return Err(format!(
                    "params.value.{name} = {v} is out of range (expected a number above 0)"
                ));
            }
        }
        Ok(())
    }
}

fn check_non_negative(name: &str, v: f32) -> Result<(), String> {
    if !v.is_finite() || v < 0.0 {
        return Err(format!(
            "params.{name} = {v} is out of range (expected a number of at least 0)"
        ));
    }
    Ok(())
}
