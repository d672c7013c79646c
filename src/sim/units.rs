//! The model's units. One patch is a square [`METRES_PER_PATCH`] metres on a
//! side; elevations are metres. Every rule with a physical meaning is stated
//! in these units: road grades in percent, spacings and radii in patches
//! (which the README and the parameter docs also give in metres).

/// Side of one patch, metres.
pub const METRES_PER_PATCH: f32 = 10.0;

/// Patch steps over which a road's grade is measured: each patch of a path
/// against the patch this many steps back (30 m), so one rough patch does
/// not block a road while a steady climb is caught.
pub const GRADE_RUN: usize = 3;

/// Width of a street (a tertiary road) from kerb line to kerb line, its
/// pavements included, metres. The 3D view draws ribbons this wide and
/// keeps buildings clear of half of it either side of the centreline.
pub const STREET_WIDTH_M: f32 = 8.0;
/// Width of a primary road, its pavements included, metres (a band of
/// two patches, 20 m, leaves a verge of 2 m either side for its trees).
pub const PRIMARY_WIDTH_M: f32 = 16.0;

/// Width of a road of `primary` class or not, metres.
pub fn road_width_m(primary: bool) -> f32 {
    if primary {
        PRIMARY_WIDTH_M
    } else {
        STREET_WIDTH_M
    }
}

/// `patches` in metres.
pub fn metres(patches: f32) -> f32 {
    patches * METRES_PER_PATCH
}

/// Area of `patches` patches, square metres.
pub fn square_metres(patches: f64) -> f64 {
    patches * (METRES_PER_PATCH as f64) * (METRES_PER_PATCH as f64)
}

/// Grade, percent, of a rise of `rise` metres over `steps` patch steps.
pub fn grade_percent(rise: f32, steps: usize) -> f32 {
    rise.abs() / (steps.max(1) as f32 * METRES_PER_PATCH) * 100.0
}

/// The most one patch step may rise under `max_grade` percent: the whole
/// allowance of a [`GRADE_RUN`]-step run.
pub fn max_step_rise(max_grade: f32) -> f32 {
    max_grade / 100.0 * METRES_PER_PATCH * GRADE_RUN as f32
}

/// Steepest grade (percent) along a chain of surface heights: each height
/// against the one [`GRADE_RUN`] steps back (against the first, for the
/// chain's first steps), over the run between them.
pub fn steepest_grade(heights: &[f32]) -> f32 {
    (1..heights.len())
        .map(|k| {
            let back = k.min(GRADE_RUN);
            grade_percent(heights[k] - heights[k - back], back)
        })
        .fold(0.0, f32::max)
}

/// Whether a chain of surface heights keeps to `max_grade` percent: no
/// [`GRADE_RUN`]-step run steeper, and no single step rising more than the
/// run's whole allowance.
pub fn keeps_grade(heights: &[f32], max_grade: f32) -> bool {
    let step = max_step_rise(max_grade);
    steepest_grade(heights) <= max_grade && heights.windows(2).all(|w| (w[1] - w[0]).abs() <= step)
}
