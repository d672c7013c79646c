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
    /// Distance (patches of 10 m) over which the water bonus halves. Default 10.
    pub water_falloff: f32,
    /// Worth of land at the preferred elevation. Default 0.5.
    pub elevation: f32,
    /// Preferred height above the city's mean elevation, as a fraction of the terrain relief. Default 0.05.
    pub elevation_preference: f32,
    /// How far from the preferred height (fraction of relief) the bonus fades out. Default 0.15.
    pub elevation_tolerance: f32,
    /// Cost of steep land (value lost per 10 % of grade above
    /// `slope_free`): building on slopes takes earthworks, so towns keep to
    /// the valleys and flats. Default 0 (the paper's model).
    #[serde(default = "default_slope")]
    pub slope: f32,
    /// Grade (percent) up to which land costs nothing extra. Default 5.
    #[serde(default = "default_slope_free")]
    pub slope_free: f32,
    /// Worth of neighbours of the same land use (fraction of the neighbourhood). Default 1.0.
    pub cluster: f32,
    /// Penalty for neighbours of the other built land use. Default 0.4.
    pub mixing: f32,
    /// Penalty per unit of density difference to the neighbourhood mean beyond
    /// the free band (`disparity_tolerance`), relative to the max density. Default 3.0.
    pub disparity: f32,
    /// Density difference to the neighbourhood mean (storeys) that costs
    /// nothing. Default 0.25.
    pub disparity_tolerance: f32,
    /// Further free difference per storey of the neighbourhood mean (taller
    /// districts tolerate taller steps). Default 0.1.
    pub disparity_tolerance_share: f32,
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
    /// Worth of accessibility to commercial land (a departure: see
    /// [`crate::sim::access`]). Default 5.0.
    pub commercial_access: f32,
    /// Worth of accessibility to residential land: less than commerce's,
    /// so commerce outbids housing where the city is quickest to reach (the
    /// steeper bid-rent curve). Default 0.5.
    pub residential_access: f32,
    /// Travel time to the city's seeds, seconds, over which accessibility
    /// halves. Default 25.
    pub access_halving_s: f32,
    /// Share of a site's density demand that comes from its accessibility
    /// (the rest from its neighbourhood). Default 1.0.
    pub access_demand: f32,
    /// How much the land's own terms (water, elevation) raise its density
    /// demand: prized land is built denser. Default 0.3.
    pub land_demand: f32,
    /// Street speed for accessibility, km/h. Default 30.
    pub street_speed_kmh: f32,
    /// Primary road speed for accessibility, km/h. Default 60.
    pub primary_speed_kmh: f32,
    /// How far below the going value of comparable land nearby a new
    /// building may still be built (value units), for every tick its
    /// developer has gone without building and one more. Default 0.05.
    pub going_value_slack: f32,
    /// How far below the other use's bid for the same plot a building may
    /// still be built (value units): land goes to the use that values it
    /// most, give or take this. Default 0.1.
    pub rival_bid_slack: f32,
    /// How far below commerce's bid for a plot housing may still be built
    /// (value units): wide, as housing is the default use. Default 1.0.
    pub housing_yield_slack: f32,
    /// Accessibility (0 to 1) above which housing bids against commerce
    /// everywhere, not only where commerce has taken root: the land
    /// quickest to reach is bid up by commerce, and housing that cannot
    /// match the bid (within `housing_yield_slack`) goes elsewhere. Above 1:
    /// never (model version 8). Default 0.35.
    pub contested_access: f32,
    /// Share of commercial frontage's worth that scales with accessibility
    /// (what passes by): 0 keeps the paper's constant frontage. Default 1.0.
    pub frontage_access: f32,
    /// Housing's loss of value beside industry, at full nuisance (see
    /// `nuisance_patches`). Default 5.0.
    pub industry_nuisance: f32,
    /// Industrial (for housing) or residential (for industry) patches
    /// within 100 m at which the nuisance is full. Default 15.
    pub nuisance_patches: f32,
    /// Commerce's loss of value beside industry, at full nuisance (shops
    /// and offices want no works next door either). Default 3.0.
    pub commerce_nuisance: f32,
    /// Industry's loss of value beside housing, at full nuisance. Default 2.5.
    pub industrial_housing: f32,
    /// Industry's worth of accessibility: negative, as works cannot pay
    /// what commerce and housing bid for the land quickest to reach (the
    /// bid-rent ordering of urban economics), so they keep to the edge.
    /// Default -2.0.
    pub industrial_access: f32,
    /// Industry's worth of a primary road close by (fading to nothing 300 m
    /// away): works want the trunk roads. Default 1.5.
    pub industrial_primary: f32,
    /// Industry's worth of water close by (on top of the water term any use
    /// gets; halving over `water_falloff`). Default 0.6.
    pub industrial_water: f32,
    /// Industry's loss per percent of grade above `industrial_flat_grade`:
    /// works want flat land. Default 0.15.
    pub industrial_slope: f32,
    /// Grade (percent) up to which land is flat enough for works. Default 2.
    pub industrial_flat_grade: f32,
    /// Industry's worth of being right on a street (yards and gates).
    /// Default 0.5.
    pub industrial_frontage: f32,
    /// Housing's worth of parks within 200 m, at `park_patches` of park.
    /// Default 0.4.
    pub park_amenity: f32,
    /// Park patches within 200 m at which the amenity is full. Default 60.
    pub park_patches: f32,
}

fn default_slope() -> f32 {
    0.0
}

fn default_slope_free() -> f32 {
    5.0
}

impl Default for ValueWeights {
    fn default() -> Self {
        Self {
            water: 0.4,
            water_falloff: 10.0,
            elevation: 0.5,
            elevation_preference: 0.05,
            elevation_tolerance: 0.15,
            slope: default_slope(),
            slope_free: default_slope_free(),
            cluster: 1.0,
            mixing: 0.4,
            disparity: 3.0,
            disparity_tolerance: 0.25,
            disparity_tolerance_share: 0.1,
            commercial_road_density: 2.5,
            commercial_road_pivot: 0.2,
            commercial_road_proximity: 1.0,
            residential_road_density: 2.0,
            residential_road_pivot: 0.16,
            residential_road_proximity: 0.2,
            density_demand: 1.0,
            zone: 1.0,
            honey: 1.5,
            commercial_access: 5.0,
            residential_access: 0.5,
            access_halving_s: 25.0,
            access_demand: 1.0,
            land_demand: 0.3,
            street_speed_kmh: 30.0,
            primary_speed_kmh: 60.0,
            going_value_slack: 0.05,
            rival_bid_slack: 0.1,
            housing_yield_slack: 1.0,
            frontage_access: 1.0,
            contested_access: 0.35,
            industry_nuisance: 5.0,
            nuisance_patches: 15.0,
            commerce_nuisance: 3.0,
            industrial_housing: 2.5,
            industrial_access: -2.0,
            industrial_primary: 1.5,
            industrial_water: 0.6,
            industrial_slope: 0.15,
            industrial_flat_grade: 2.0,
            industrial_frontage: 0.5,
            park_amenity: 0.4,
            park_patches: 60.0,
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

    /// Radius (patches of 10 m) within which a road patch stamps its distance. Default 16.
    pub road_stamp_radius: u32,
    /// Land farther than this from a road (patches of 10 m) is unserviced. Default 4.
    pub service_distance: u32,
    /// Extenders never roam farther than this (patches of 10 m) from developed land. Default 6.
    pub extender_roam_distance: u32,
    /// Patches an extender walks per tick. Default 12.
    pub extender_steps: u32,
    /// How strongly extenders walk towards land the land terms prize
    /// (water, elevation): a step that loses `dv` of land value is taken
    /// with probability `exp(-bias * dv)`, so extenders linger, and streets
    /// grow first, where land is worth most (a departure: the paper's
    /// extenders read no value). 0 walks at random. Default 6.
    pub extender_value_bias: f32,
    /// Longest road segment (patches of 10 m) an agent may propose. Default 24.
    pub max_segment_length: u32,
    /// Longest allowed ratio of a segment's length to the straight distance between its ends. Default 2.0.
    pub max_detour: f32,
    /// Largest fraction of road patches around a new segment's start. Default 0.3.
    pub max_road_density: f32,
    /// Half-size (patches of 10 m) of the square window in which road density is counted. Default 4.
    pub road_density_radius: u32,
    /// No new junction closer than this (patches of 10 m) to an existing intersection. Default 2.
    pub min_intersection_spacing: u32,
    /// Steepest grade (percent) a road may climb, measured between each of
    /// its patches and the patch [`GRADE_RUN`](crate::sim::units::GRADE_RUN)
    /// steps back (30 m), so one rough patch does not block a road and a
    /// steady climb is caught; no single step rises more than the whole
    /// three-step allowance. Default 15.
    pub max_road_grade: f32,
    /// The pre-units slope field (metres per patch step) of old levels and
    /// saves; [`SimParams::migrate`] turns it into `max_road_grade`. Never written.
    #[serde(
        rename = "max_road_slope",
        skip_serializing,
        deserialize_with = "plain_some"
    )]
    pub legacy_max_road_slope: Option<f32>,
    /// Extra path cost per metre of elevation change, so roads avoid hills. Default 1.0.
    pub slope_cost: f32,
    /// Buildings up to this density may be cut through (demolished) by a new road; denser ones block it. Default 6.
    pub max_demolish_density: u16,
    /// Longest stretch of water (patches of 10 m) a road may bridge; 0 forbids bridges. Default 6.
    pub max_bridge_length: u32,
    /// The road style outside any road region. Default: organic (spacing 8, deviation 8).
    pub road_style: RoadStyle,
    /// Origin of the road grid as (x, y). Default: the first city seed.
    pub grid_origin: Option<(i32, i32)>,
    /// Radius (patches of 10 m) within which a connector samples a road patch to reach. Default 10.
    pub connector_radius: u32,
    /// A connector builds when the network path is longer than k times the Manhattan distance. Default 2.0.
    pub connector_k: f32,
    /// Road patches a connector wanders per tick. Default 4.
    pub connector_steps: u32,
    /// Length (patches of 10 m) of each arm of the road cross laid at a city seed. Default 4.
    pub seed_road_length: u32,

    /// Developers roam within this distance (patches of 10 m) of a road. Default 4.
    pub developer_roam_distance: u32,
    /// Farthest a developer hops (patches of 10 m) in one tick. Default 4.
    pub developer_hop: u32,
    /// Largest area (patches of 100 m²) of the lots a block is first cut
    /// into (see [`crate::sim::lots`]); a developer cuts them again to its
    /// use's sizes. Default 24 (2,400 m²).
    pub block_lot_max: u32,
    /// How far a lot cut strays from the middle of the side it crosses, as
    /// a fraction of that side (Vanegas et al.'s irregularity). Default 0.3.
    pub lot_irregularity: f32,
    /// The pre-lots plot size (model versions up to 10: plots were random
    /// squares up to this side); read from old files and dropped with a
    /// note, since plots are now lots. Never written.
    #[serde(
        rename = "max_plot_side",
        skip_serializing,
        deserialize_with = "plain_some_u32"
    )]
    pub legacy_max_plot_side: Option<u32>,
    /// Highest density a building may reach. Default 24.
    pub max_density: u16,
    /// Half-size (patches of 10 m) of the neighbourhood developers look at. Default 2.
    pub neighbourhood_radius: u32,
    /// Weights of the value functions.
    pub value: ValueWeights,
    /// Residents per density unit of a residential patch. A density unit is
    /// one storey over the building's footprint on its patch (about 58 m² of
    /// floor: the patch less the gap round the block), and a resident takes
    /// about 40 m² of floor, so 1.5. Read by the statistics and by the civic
    /// and cemetery planners, which count residents. Default 1.5.
    pub residents_per_density: f32,
    /// Jobs per density unit of a commercial patch: about 58 m² of floor at
    /// about 25 m² a job, so 2.3. Statistics only. Default 2.3.
    pub jobs_per_density: f32,

    // Rules the paper does not state (see the README's table of departures).
    /// Ticks without building after which a developer moves to a road patch
    /// elsewhere in the city (the sweetest of a few); 0 never. Default 25.
    pub developer_restless_ticks: u32,
    /// Random hops a developer weighs each tick, taking the one with the most honey. Default 3.
    pub developer_hop_candidates: u32,
    /// Road patches a restless developer weighs before moving. Default 4.
    pub developer_relocate_candidates: u32,
    /// Proposals in a row without a new segment after which a connector moves
    /// to one of the newest roads; 0 never. Default 12.
    pub connector_restless_misses: u32,
    /// Share of the road patches, newest first, a restless connector moves to. Default 0.2.
    pub connector_newest_share: f32,
    /// Whether a wandering connector stops at a dead end it passes. Default true.
    pub connectors_stop_at_dead_ends: bool,
    /// Farthest (patches of 10 m) a connector searches the network for a way round. Default 96.
    pub connector_search_cap: u32,
    /// Whether the land straight ahead of a dead end is kept free of
    /// buildings, so its road can always be extended. Default true.
    pub dead_ends_kept_free: bool,
    /// Patches beyond `service_distance` of that free corridor. Default 1.
    pub dead_end_corridor: u32,
    /// Whether an agent that finds itself off the city (an extender beyond
    /// every developed-distance stamp, a connector off the roads) returns to
    /// a city seed; otherwise it stays where it is. Default true.
    pub strays_return_to_seeds: bool,
    /// Share of a segment's inner patches that may touch an existing road
    /// (plus one) before it counts as hugging the road and is refused. Default 0.25.
    pub max_hugging_share: f32,
    /// Whether a dead end left at most `min_intersection_spacing` patches
    /// past a junction that a new segment makes (a stub of pavement, not a
    /// street) is taken up when the segment is laid. Default true.
    pub stubs_pruned: bool,
    /// Extra path cost (patch steps) per patch of bridge. Default 5.
    pub bridge_cost: u32,
    /// Whether streets bridge at a slant where no crossing along x or y
    /// leaves the bank: at one of the twelve slanting headings of
    /// `grid::BRIDGE_HEADINGS`, the banks' centres from one more than
    /// `grid::MIN_SLANTING_SPAN` to one more than `max_bridge_length`
    /// patches apart (see `sim::pathfind`). Default false (on in
    /// `levels/diagonal.ron`).
    pub slanting_street_bridges: bool,
    /// Extra path cost (patch steps) of demolishing a building, per density unit plus one. Default 2.
    pub demolish_cost: u32,

    // Primary roads (the paper's first near-future goal; see `sim::primaries`).
    /// Number of primary road builder agents; 0 builds no primaries. Default 2.
    pub primary_builders: u32,
    /// Primaries led from the city out to the map's edge, spread in direction. Default 4.
    pub primary_exits: u32,
    /// Metres between arterials: built land farther than half of this from
    /// every primary gets a new one. Default 600.
    pub primary_spacing: f32,
    /// Least distance (metres) between two street junctions along a primary;
    /// on grid-styled land, the grid spacing. Default 100.
    pub primary_junction_spacing: f32,
    /// Distance (metres) from a shoreline at which a primary likes to run
    /// along it. Default 30.
    pub shore_setback: f32,
    /// Steepest grade (percent over 30 m) a primary may climb. Default 8.
    pub max_primary_grade: f32,
    /// Longest bridge (metres) a primary may build. Default 300.
    pub max_primary_bridge: f32,
    /// Half-size (patches of 10 m) of the window each piece of a primary's
    /// route is searched in, one piece per builder per tick. Default 40.
    pub primary_search_radius: u32,
    /// Extra route cost, per metre, of high ground relative to the land
    /// within 200 m (valley floors cost nothing extra). Default 0.6.
    pub primary_valley_weight: f32,
    /// Route discount, per metre, for running at `shore_setback` from a shore. Default 0.3.
    pub primary_shore_weight: f32,
    /// Extra route cost, per metre, of a grade at the limit (growing with its square). Default 1.5.
    pub primary_grade_weight: f32,
    /// Route cost of a metre of primary bridge, against 1 for open land. Default 4.
    pub primary_bridge_cost: f32,
    /// Number of industrial developer agents. Default 16.
    pub industrial_developers: u32,
    /// Tallest an industrial building grows (storeys of sheds and works). Default 3.
    pub industrial_max_density: u16,
    /// Jobs per industrial density unit (works hold fewer people per floor
    /// than offices). Default 1.0.
    pub industrial_jobs_per_density: f32,
    /// Share of the floor of commerce and industry together (density
    /// units) that works hold at most: industrial developers build while
    /// they hold less (the town's demand for works). Default 0.11.
    pub industrial_floor_share: f32,
    /// Park planner agents (0: no parks). Default 1.
    pub park_planners: u32,
    /// Walking distance along the streets within which a home counts as
    /// served by a park, metres. Default 400.
    pub park_walk_m: f32,
    /// Unserved home patches near one another that call for a new park. Default 20.
    pub park_trigger_homes: u32,
    /// Smallest park laid out, patches (50: half a hectare). Default 50.
    pub park_min_patches: u32,
    /// Largest park laid out at once, patches. Default 100.
    pub park_max_patches: u32,
    /// Civic planner agents (0: no town hall or schools). Default 1.
    pub civic_planners: u32,
    /// Walking distance along the streets within which a home counts as
    /// served by a school, metres. Default 800.
    pub school_walk_m: f32,
    /// Residents beyond every school's walk, near one another, that call
    /// for a new school. Default 300.
    pub school_trigger_residents: u32,
    /// Cemetery planner agents (0: no cemeteries). Default 1.
    pub cemetery_planners: u32,
    /// Residents per cemetery: one more is laid out at the town's edge each
    /// time the town grows by this many. Default 30000.
    pub residents_per_cemetery: u32,
    /// Size of a cemetery, patches. Default 120.
    pub cemetery_patches: u32,
    /// Ticks between a planner's looks at the city. Default 10.
    pub planner_interval: u32,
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
            extender_steps: 12,
            extender_value_bias: 6.0,
            max_segment_length: 24,
            max_detour: 2.0,
            max_road_density: 0.3,
            road_density_radius: 4,
            min_intersection_spacing: 2,
            max_road_grade: 15.0,
            legacy_max_road_slope: None,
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
            block_lot_max: 24,
            lot_irregularity: 0.3,
            legacy_max_plot_side: None,
            max_density: 24,
            neighbourhood_radius: 2,
            value: ValueWeights::default(),
            residents_per_density: 1.5,
            jobs_per_density: 2.3,
            developer_restless_ticks: 25,
            developer_hop_candidates: 3,
            developer_relocate_candidates: 4,
            connector_restless_misses: 12,
            connector_newest_share: 0.2,
            connectors_stop_at_dead_ends: true,
            connector_search_cap: 96,
            dead_ends_kept_free: true,
            dead_end_corridor: 1,
            strays_return_to_seeds: true,
            max_hugging_share: 0.25,
            stubs_pruned: true,
            bridge_cost: 5,
            slanting_street_bridges: false,
            demolish_cost: 2,
            primary_builders: 2,
            primary_exits: 4,
            primary_spacing: 600.0,
            primary_junction_spacing: 100.0,
            shore_setback: 30.0,
            max_primary_grade: 8.0,
            max_primary_bridge: 300.0,
            primary_search_radius: 40,
            primary_valley_weight: 0.6,
            primary_shore_weight: 0.3,
            primary_grade_weight: 1.5,
            primary_bridge_cost: 4.0,
            industrial_developers: 16,
            industrial_max_density: 3,
            industrial_jobs_per_density: 1.0,
            industrial_floor_share: 0.11,
            park_planners: 1,
            park_walk_m: 400.0,
            park_trigger_homes: 20,
            park_min_patches: 50,
            park_max_patches: 100,
            civic_planners: 1,
            school_walk_m: 800.0,
            school_trigger_residents: 300,
            cemetery_planners: 1,
            residents_per_cemetery: 30000,
            cemetery_patches: 120,
            planner_interval: 10,
        }
    }
}

/// Highest density any building may ever have, whatever `max_density` says:
/// the hard cap world files are checked against (a player may lower
/// `max_density` below what already stands, never raise it above this).
pub const MAX_DENSITY_CAP: u16 = 100;

/// Most city seeds a level may give.
pub const MAX_CITY_SEEDS: usize = 64;

/// The group a parameter is shown in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamGroup {
    /// Agent populations.
    Agents,
    /// Road agents and their constraint tests.
    Roads,
    /// Building developers.
    Developers,
    /// Weights of the value functions.
    Value,
    /// Rules the paper does not state.
    Departures,
    /// How density converts to people (the statistics; the civic and
    /// cemetery planners count residents with `residents_per_density`).
    People,
    /// Primary roads: their builders, spacing and route costs.
    Primaries,
    /// Industry, parks, civic buildings and cemeteries.
    LandUses,
}

/// Where a parameter's value lives, by type.
pub enum ParamSlot<'a> {
    /// A whole number.
    U32(&'a mut u32),
    /// A small whole number.
    U16(&'a mut u16),
    /// A real number.
    F32(&'a mut f32),
    /// A rule switched on or off.
    Bool(&'a mut bool),
}

/// One parameter with its documented range: the single source of what is in
/// range, read by validation, by clamping and by the Parameters panel.
pub struct ParamField<'a> {
    /// Field path as written in a level, e.g. `value.water`.
    pub name: &'static str,
    /// Label in the Parameters panel.
    pub label: &'static str,
    /// Panel group.
    pub group: ParamGroup,
    /// Smallest value in range.
    pub min: f32,
    /// Largest value in range.
    pub max: f32,
    /// Whether a change takes effect in a running city (false: fixed when founded).
    pub live: bool,
    /// The value.
    pub slot: ParamSlot<'a>,
}

impl ParamField<'_> {
    /// The value as a real number.
    pub fn get(&self) -> f32 {
        match &self.slot {
            ParamSlot::U32(v) => **v as f32,
            ParamSlot::U16(v) => **v as f32,
            ParamSlot::F32(v) => **v,
            ParamSlot::Bool(v) => **v as u8 as f32,
        }
    }

    /// The value as written in a level.
    pub fn value_text(&self) -> String {
        match &self.slot {
            ParamSlot::U32(v) => v.to_string(),
            ParamSlot::U16(v) => v.to_string(),
            ParamSlot::F32(v) => v.to_string(),
            ParamSlot::Bool(v) => v.to_string(),
        }
    }

    /// Whether the value is finite and within `min..=max`.
    pub fn in_range(&self) -> bool {
        let v = self.get();
        v.is_finite() && v >= self.min && v <= self.max
    }

    /// The range as written in messages and the README, e.g. `1 to 20`.
    pub fn range_text(&self) -> String {
        match self.slot {
            ParamSlot::F32(_) => format!("{} to {}", self.min, self.max),
            ParamSlot::Bool(_) => "false or true".into(),
            _ => format!("{} to {}", self.min as u64, self.max as u64),
        }
    }

    /// Moves the value into range (NaN becomes the minimum); true if it changed.
    pub fn clamp(&mut self) -> bool {
        if self.in_range() {
            return false;
        }
        let (lo, hi) = (self.min, self.max);
        match &mut self.slot {
            ParamSlot::U32(v) => **v = (**v as f32).clamp(lo, hi) as u32,
            ParamSlot::U16(v) => **v = (**v as f32).clamp(lo, hi) as u16,
            ParamSlot::F32(v) => **v = if v.is_nan() { lo } else { v.clamp(lo, hi) },
            ParamSlot::Bool(_) => {}
        }
        true
    }
}

macro_rules! field {
    ($group:ident, $name:literal, $label:literal, $kind:ident, $value:expr, $min:expr, $max:expr) => {
        field!($group, $name, $label, $kind, $value, $min, $max, true)
    };
    ($group:ident, $name:literal, $label:literal, $kind:ident, $value:expr, $min:expr, $max:expr, $live:expr) => {
        ParamField {
            name: $name,
            label: $label,
            group: ParamGroup::$group,
            min: $min as f32,
            max: $max as f32,
            live: $live,
            slot: ParamSlot::$kind($value),
        }
    };
}

impl SimParams {
    /// The tallest a building of `kind` may grow.
    pub fn max_density_for(&self, kind: crate::sim::grid::LandUse) -> u16 {
        match kind {
            crate::sim::grid::LandUse::Industrial => {
                self.industrial_max_density.min(self.max_density)
            }
            _ => self.max_density,
        }
    }

    /// Every numeric parameter with its documented range, in panel order.
    ///
    /// The ranges also bound the work of one tick: with every count and
    /// radius at its maximum at once, a tick of a grown 256x256 city stays
    /// within about 0.14 s in the dev profile (`sprawl bench --worst-case`,
    /// whose limit of 0.1 s model version 6 misses; see the README).
    #[rustfmt::skip]
    pub fn fields_mut(&mut self) -> Vec<ParamField<'_>> {
        let d = MAX_DENSITY_CAP;
        let v = &mut self.value;
        vec![
            field!(Agents, "extenders", "extenders", U32, &mut self.extenders, 0, 400),
            field!(Agents, "connectors", "connectors", U32, &mut self.connectors, 0, 400),
            field!(Agents, "residential_developers", "residential developers", U32, &mut self.residential_developers, 0, 2500),
            field!(Agents, "commercial_developers", "commercial developers", U32, &mut self.commercial_developers, 0, 2500),
            field!(Agents, "industrial_developers", "industrial developers", U32, &mut self.industrial_developers, 0, 2500),
            field!(Agents, "park_planners", "park planners (0: no parks)", U32, &mut self.park_planners, 0, 1),
            field!(Agents, "civic_planners", "civic planners (0: no civic buildings)", U32, &mut self.civic_planners, 0, 1),
            field!(Agents, "cemetery_planners", "cemetery planners (0: none)", U32, &mut self.cemetery_planners, 0, 1),
            field!(Roads, "road_style.grid_spacing", "grid spacing", U32, &mut self.road_style.grid_spacing, 1, 64),
            field!(Roads, "road_style.grid_deviation", "grid deviation (0 = on the grid)", F32, &mut self.road_style.grid_deviation, 0, 64),
            field!(Roads, "connector_k", "connector k (low = more loops)", F32, &mut self.connector_k, 1, 8),
            field!(Roads, "connector_radius", "connector radius", U32, &mut self.connector_radius, 1, 40),
            field!(Roads, "connector_steps", "connector steps per tick", U32, &mut self.connector_steps, 1, 20),
            field!(Roads, "service_distance", "service distance", U32, &mut self.service_distance, 1, 12),
            field!(Roads, "extender_roam_distance", "extender roam distance", U32, &mut self.extender_roam_distance, 0, 30),
            field!(Roads, "extender_steps", "extender steps per tick", U32, &mut self.extender_steps, 1, 20),
            field!(Roads, "extender_value_bias", "extenders' pull to valuable land", F32, &mut self.extender_value_bias, 0, 50),
            field!(Roads, "max_segment_length", "max segment length", U32, &mut self.max_segment_length, 1, 64),
            field!(Roads, "max_detour", "max detour", F32, &mut self.max_detour, 1, 5),
            field!(Roads, "max_road_density", "max road density", F32, &mut self.max_road_density, 0, 1),
            field!(Roads, "min_intersection_spacing", "intersection spacing", U32, &mut self.min_intersection_spacing, 0, 8),
            field!(Roads, "max_road_grade", "max road grade (% over 30 m)", F32, &mut self.max_road_grade, 0, 200),
            field!(Roads, "slope_cost", "slope cost", F32, &mut self.slope_cost, 0, 10),
            field!(Roads, "max_demolish_density", "roads may demolish up to density", U16, &mut self.max_demolish_density, 0, d),
            field!(Roads, "max_bridge_length", "longest bridge (0: none)", U32, &mut self.max_bridge_length, 0, 20),
            field!(Roads, "seed_road_length", "seed road arm length (new seeds)", U32, &mut self.seed_road_length, 0, 20),
            field!(Roads, "road_stamp_radius", "road stamp radius", U32, &mut self.road_stamp_radius, 2, 32, false),
            field!(Roads, "road_density_radius", "road density radius", U32, &mut self.road_density_radius, 1, 16, false),
            field!(Developers, "developer_roam_distance", "roam distance from roads", U32, &mut self.developer_roam_distance, 0, 12),
            field!(Developers, "developer_hop", "hop", U32, &mut self.developer_hop, 1, 16),
            field!(Developers, "block_lot_max", "block lots up to (patches)", U32, &mut self.block_lot_max, 1, 64),
            field!(Developers, "lot_irregularity", "lot cut irregularity", F32, &mut self.lot_irregularity, 0, 0.5),
            field!(Developers, "max_density", "max density", U16, &mut self.max_density, 1, d),
            field!(Developers, "neighbourhood_radius", "neighbourhood radius", U32, &mut self.neighbourhood_radius, 1, 6),
            field!(Value, "value.water", "water", F32, &mut v.water, -10, 10),
            field!(Value, "value.water_falloff", "water: distance it halves over", F32, &mut v.water_falloff, 0.5, 100),
            field!(Value, "value.elevation", "elevation", F32, &mut v.elevation, -10, 10),
            field!(Value, "value.elevation_preference", "preferred height above mean", F32, &mut v.elevation_preference, -1, 1),
            field!(Value, "value.elevation_tolerance", "elevation tolerance", F32, &mut v.elevation_tolerance, 0.01, 1),
            field!(Value, "value.slope", "steep land (penalty per 10 %)", F32, &mut v.slope, 0, 10),
            field!(Value, "value.slope_free", "grade free of the slope penalty, %", F32, &mut v.slope_free, 0, 100),
            field!(Value, "value.cluster", "same-use neighbours", F32, &mut v.cluster, -10, 10),
            field!(Value, "value.mixing", "other-use neighbours (penalty)", F32, &mut v.mixing, -10, 10),
            field!(Value, "value.disparity", "density disparity (penalty)", F32, &mut v.disparity, -10, 10),
            field!(Value, "value.disparity_tolerance", "disparity: free difference", F32, &mut v.disparity_tolerance, 0, 24),
            field!(Value, "value.disparity_tolerance_share", "disparity: free share of mean", F32, &mut v.disparity_tolerance_share, 0, 2),
            field!(Value, "value.commercial_road_density", "commercial: road density", F32, &mut v.commercial_road_density, -10, 10),
            field!(Value, "value.commercial_road_pivot", "commercial: break-even road density", F32, &mut v.commercial_road_pivot, 0.01, 1),
            field!(Value, "value.commercial_road_proximity", "commercial: frontage", F32, &mut v.commercial_road_proximity, -10, 10),
            field!(Value, "value.residential_road_density", "residential: road density (penalty)", F32, &mut v.residential_road_density, -10, 10),
            field!(Value, "value.residential_road_pivot", "residential: tolerated road density", F32, &mut v.residential_road_pivot, 0.01, 1),
            field!(Value, "value.residential_road_proximity", "residential: set back from road", F32, &mut v.residential_road_proximity, -10, 10),
            field!(Value, "value.density_demand", "density demand", F32, &mut v.density_demand, -10, 10),
            field!(Value, "value.zone", "painted zone bonus", F32, &mut v.zone, -10, 10),
            field!(Value, "value.honey", "honey pull", F32, &mut v.honey, -10, 10),
            field!(Value, "value.commercial_access", "commercial: accessibility", F32, &mut v.commercial_access, -10, 10),
            field!(Value, "value.residential_access", "residential: accessibility", F32, &mut v.residential_access, -10, 10),
            field!(Value, "value.access_halving_s", "accessibility halves over (s)", F32, &mut v.access_halving_s, 5, 3600),
            field!(Value, "value.access_demand", "demand from accessibility", F32, &mut v.access_demand, 0, 1),
            field!(Value, "value.land_demand", "demand from water and elevation", F32, &mut v.land_demand, 0, 10),
            field!(Value, "value.street_speed_kmh", "street speed (km/h)", F32, &mut v.street_speed_kmh, 5, 120),
            field!(Value, "value.primary_speed_kmh", "primary speed (km/h)", F32, &mut v.primary_speed_kmh, 5, 130),
            field!(Value, "value.going_value_slack", "below going value allowed", F32, &mut v.going_value_slack, 0, 10),
            field!(Value, "value.rival_bid_slack", "below the other use's bid allowed", F32, &mut v.rival_bid_slack, 0, 10),
            field!(Value, "value.housing_yield_slack", "housing below commerce's bid allowed", F32, &mut v.housing_yield_slack, 0, 10),
            field!(Value, "value.contested_access", "housing bids against commerce above accessibility", F32, &mut v.contested_access, 0, 2),
            field!(Value, "value.frontage_access", "commercial frontage from accessibility", F32, &mut v.frontage_access, 0, 1),
            field!(LandUses, "industrial_max_density", "industry: tallest works (storeys)", U16, &mut self.industrial_max_density, 1, d),
            field!(LandUses, "industrial_floor_share", "industry: share of the floor of commerce and industry at most", F32, &mut self.industrial_floor_share, 0, 1),
            field!(LandUses, "value.industry_nuisance", "housing: loss beside industry", F32, &mut v.industry_nuisance, 0, 10),
            field!(LandUses, "value.commerce_nuisance", "commerce: loss beside industry", F32, &mut v.commerce_nuisance, 0, 10),
            field!(LandUses, "value.nuisance_patches", "nuisance full at patches within 100 m", F32, &mut v.nuisance_patches, 1, 441),
            field!(LandUses, "value.industrial_housing", "industry: loss beside housing", F32, &mut v.industrial_housing, 0, 10),
            field!(LandUses, "value.industrial_access", "industry: accessibility (negative: keeps to the edge)", F32, &mut v.industrial_access, -10, 10),
            field!(LandUses, "value.industrial_primary", "industry: primary road close by", F32, &mut v.industrial_primary, -10, 10),
            field!(LandUses, "value.industrial_water", "industry: water close by", F32, &mut v.industrial_water, -10, 10),
            field!(LandUses, "value.industrial_slope", "industry: loss per % of grade", F32, &mut v.industrial_slope, 0, 10),
            field!(LandUses, "value.industrial_flat_grade", "industry: flat up to grade %", F32, &mut v.industrial_flat_grade, 0, 100),
            field!(LandUses, "value.industrial_frontage", "industry: street frontage", F32, &mut v.industrial_frontage, -10, 10),
            field!(LandUses, "value.park_amenity", "housing: parks within 200 m", F32, &mut v.park_amenity, -10, 10),
            field!(LandUses, "value.park_patches", "park amenity full at patches", F32, &mut v.park_patches, 1, 1681),
            field!(LandUses, "park_walk_m", "park within walk of homes (m)", F32, &mut self.park_walk_m, 50, 3000),
            field!(LandUses, "park_trigger_homes", "unserved homes that call for a park", U32, &mut self.park_trigger_homes, 1, 10000),
            field!(LandUses, "park_min_patches", "smallest park (patches)", U32, &mut self.park_min_patches, 1, 2000),
            field!(LandUses, "park_max_patches", "largest park (patches)", U32, &mut self.park_max_patches, 1, 2000),
            field!(LandUses, "school_walk_m", "school within walk of homes (m)", F32, &mut self.school_walk_m, 100, 5000),
            field!(LandUses, "school_trigger_residents", "unserved residents that call for a school", U32, &mut self.school_trigger_residents, 1, 100000),
            field!(LandUses, "residents_per_cemetery", "residents per cemetery", U32, &mut self.residents_per_cemetery, 100, 10000000),
            field!(LandUses, "cemetery_patches", "cemetery size (patches)", U32, &mut self.cemetery_patches, 4, 2000),
            field!(LandUses, "planner_interval", "ticks between planners' looks", U32, &mut self.planner_interval, 1, 1000),
            field!(Primaries, "primary_builders", "primary road builders (0: none)", U32, &mut self.primary_builders, 0, 4),
            field!(Primaries, "primary_exits", "primaries out to the map edge", U32, &mut self.primary_exits, 0, 16),
            field!(Primaries, "primary_spacing", "spacing of arterials (m)", F32, &mut self.primary_spacing, 100, 5000),
            field!(Primaries, "primary_junction_spacing", "street junctions along a primary at least (m)", F32, &mut self.primary_junction_spacing, 0, 1000),
            field!(Primaries, "shore_setback", "shore setback (m)", F32, &mut self.shore_setback, 0, 200),
            field!(Primaries, "max_primary_grade", "max primary grade (% over 30 m)", F32, &mut self.max_primary_grade, 0.5, 200),
            field!(Primaries, "max_primary_bridge", "longest primary bridge (m)", F32, &mut self.max_primary_bridge, 0, 2000),
            field!(Primaries, "primary_search_radius", "route piece window (patches)", U32, &mut self.primary_search_radius, 8, 64),
            field!(Primaries, "primary_valley_weight", "route cost of high ground", F32, &mut self.primary_valley_weight, 0, 10),
            field!(Primaries, "primary_shore_weight", "route discount along shores", F32, &mut self.primary_shore_weight, 0, 0.9),
            field!(Primaries, "primary_grade_weight", "route cost of grade", F32, &mut self.primary_grade_weight, 0, 20),
            field!(Primaries, "primary_bridge_cost", "route cost of a metre of bridge", F32, &mut self.primary_bridge_cost, 1, 50),
            field!(People, "residents_per_density", "residents per density unit", F32, &mut self.residents_per_density, 0, 20),
            field!(People, "jobs_per_density", "jobs per density unit", F32, &mut self.jobs_per_density, 0, 40),
            field!(People, "industrial_jobs_per_density", "jobs per industrial density unit", F32, &mut self.industrial_jobs_per_density, 0, 40),
            field!(Departures, "developer_restless_ticks", "developers move after idle ticks (0 never)", U32, &mut self.developer_restless_ticks, 0, 1000),
            field!(Departures, "developer_hop_candidates", "developer hop candidates", U32, &mut self.developer_hop_candidates, 1, 8),
            field!(Departures, "developer_relocate_candidates", "developer relocation candidates", U32, &mut self.developer_relocate_candidates, 1, 8),
            field!(Departures, "connector_restless_misses", "connectors move after misses (0 never)", U32, &mut self.connector_restless_misses, 0, 1000),
            field!(Departures, "connector_newest_share", "connectors move to the newest share of roads", F32, &mut self.connector_newest_share, 0.01, 1),
            field!(Departures, "connectors_stop_at_dead_ends", "connectors stop at dead ends", Bool, &mut self.connectors_stop_at_dead_ends, 0, 1),
            field!(Departures, "connector_search_cap", "connector network search cap", U32, &mut self.connector_search_cap, 8, 96),
            field!(Departures, "dead_ends_kept_free", "land ahead of dead ends kept free", Bool, &mut self.dead_ends_kept_free, 0, 1),
            field!(Departures, "dead_end_corridor", "free corridor beyond a dead end", U32, &mut self.dead_end_corridor, 0, 8),
            field!(Departures, "strays_return_to_seeds", "stray agents return to a seed", Bool, &mut self.strays_return_to_seeds, 0, 1),
            field!(Departures, "max_hugging_share", "share of a segment that may hug a road", F32, &mut self.max_hugging_share, 0, 1),
            field!(Departures, "stubs_pruned", "stubs past new junctions are taken up", Bool, &mut self.stubs_pruned, 0, 1),
            field!(Departures, "bridge_cost", "bridge cost per patch", U32, &mut self.bridge_cost, 0, 50),
            field!(Departures, "slanting_street_bridges", "streets bridge at a slant where not along x or y", Bool, &mut self.slanting_street_bridges, 0, 1),
            field!(Departures, "demolish_cost", "demolition cost per density", U32, &mut self.demolish_cost, 0, 50),
        ]
    }

    /// Turns fields of older files into today's: the pre-units
    /// `max_road_slope` (metres per 10 m patch step) becomes `max_road_grade`
    /// (the same rise per run, in percent). Returns a note per change, for the player.
    pub fn migrate(&mut self) -> Vec<String> {
        let mut notes = Vec::new();
        if let Some(slope) = self.legacy_max_road_slope.take() {
            let grade = slope * (100.0 / crate::sim::units::METRES_PER_PATCH);
            let (lo, hi, _) = Self::range_of("max_road_grade").expect("a parameter");
            // Out-of-range or NaN slopes keep their number, so validation
            // names the old field's value in the new one's terms.
            self.max_road_grade = if grade.is_finite() {
                grade.clamp(lo, hi)
            } else {
                grade
            };
            let clamped = if grade.is_finite() && self.max_road_grade != grade {
                format!(" (clamped to {})", self.max_road_grade)
            } else {
                String::new()
            };
            notes.push(format!(
                "max_road_slope {slope} m a patch is now max_road_grade {grade} %{clamped} (a grade measured over 30 m); a max_road_grade given beside it is replaced"
            ));
        }
        if let Some(side) = self.legacy_max_plot_side.take() {
            notes.push(format!(
                "max_plot_side {side} is dropped: plots are lots cut from blocks since model version 11 (see block_lot_max)"
            ));
        }
        notes
    }

    /// The documented range `(min, max)` of the parameter named `name` (as in
    /// [`SimParams::fields_mut`]), with its text for messages.
    pub fn range_of(name: &str) -> Option<(f32, f32, String)> {
        let mut p = SimParams::default();
        p.fields_mut()
            .into_iter()
            .find(|f| f.name == name)
            .map(|f| (f.min, f.max, f.range_text()))
    }

    /// Checks every value is in its documented range; the error names the
    /// field and the range.
    pub fn validate(&self) -> Result<(), String> {
        let mut copy = self.clone();
        for f in copy.fields_mut() {
            if !f.in_range() {
                return Err(format!(
                    "params.{} = {} is out of range (expected {})",
                    f.name,
                    f.value_text(),
                    f.range_text()
                ));
            }
        }
        if self.service_distance >= self.road_stamp_radius {
            return Err(format!(
                "params.service_distance ({}) must be smaller than params.road_stamp_radius ({})",
                self.service_distance, self.road_stamp_radius
            ));
        }
        if let Some(origin) = self.grid_origin {
            check_coordinate("params.grid_origin", origin)?;
        }
        Ok(())
    }

    /// Moves every value into its range (and `service_distance` below the
    /// stamp radius); returns one line per field it changed.
    pub fn clamp_to_ranges(&mut self) -> Vec<String> {
        let mut changed = Vec::new();
        for mut f in self.fields_mut() {
            let before = f.value_text();
            if f.clamp() {
                changed.push(format!(
                    "{} {before} is out of range ({}); set to {}",
                    f.name,
                    f.range_text(),
                    f.value_text()
                ));
            }
        }
        if self.service_distance >= self.road_stamp_radius {
            self.service_distance = self.road_stamp_radius - 1;
            changed.push(format!(
                "service_distance must stay below road_stamp_radius; set to {}",
                self.service_distance
            ));
        }
        changed
    }
}

/// Reads a plain number (as old files wrote it) into `Some`.
fn plain_some<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f32>, D::Error> {
    f32::deserialize(d).map(Some)
}

fn plain_some_u32<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    u32::deserialize(d).map(Some)
}

/// Farthest coordinate (patches of 10 m, either sign) an area or grid origin may name.
pub const MAX_COORDINATE: i32 = 4 * crate::sim::grid::MAX_GRID_SIDE as i32;

/// Checks that the coordinate `name` = (x, y) lies within [`MAX_COORDINATE`] either way.
pub fn check_coordinate(name: &str, (x, y): (i32, i32)) -> Result<(), String> {
    if x.unsigned_abs() > MAX_COORDINATE as u32 || y.unsigned_abs() > MAX_COORDINATE as u32 {
        return Err(format!(
            "{name} = ({x}, {y}) is too far off the map (expected -{MAX_COORDINATE} to {MAX_COORDINATE} either way)"
        ));
    }
    Ok(())
}

impl RoadStyle {
    /// Checks a road region's style against the ranges of `road_style`.
    pub fn validate(&self, name: &str) -> Result<(), String> {
        for (field, v) in [
            ("grid_spacing", self.grid_spacing as f32),
            ("grid_deviation", self.grid_deviation),
        ] {
            let (lo, hi, range) = SimParams::range_of(&format!("road_style.{field}"))
                .expect("road styles have ranges");
            if !v.is_finite() || v < lo || v > hi {
                return Err(format!(
                    "{name}.{field} = {v} is out of range (expected {range})"
                ));
            }
        }
        Ok(())
    }
}
