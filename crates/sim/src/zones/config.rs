//! The zones domain's configuration and its errors.
//!
//! [`ZonesConfig`] deserializes with serde (every field has a default, unknown fields are
//! rejected) and is checked once by [`ZonesConfig::validate`]; after that the hot loops never
//! see a configuration error. Units are in the field names: `_m` metres, `_deg` degrees,
//! `_mps` metres per second; counts are plain numbers.

use infogive_core::CoreError;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Everything that can go wrong building a zones domain.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ZonesError {
    /// A configuration field outside its allowed range.
    #[error("zones.{field} = {found} is out of range, allowed: {allowed}")]
    Config {
        /// The field name, as spelled in the config.
        field: &'static str,
        /// The value found, as text.
        found: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A cube with its gap on each side does not fit on a table top: random placement
    /// would have no room to draw a centre from.
    #[error(
        "zones.object_half_size_m = {half_size_m} and zones.object_gap_m = {gap_m} do not fit on \
         a table top: placement keeps a cube's centre √2·object_half_size_m + object_gap_m inside \
         every edge, so allowed: 2·(√2·object_half_size_m + object_gap_m) < \
         min(zones.table_width_m, zones.table_depth_m) = {smallest_m}, found {footprint:.4}; {hint}",
        footprint = .footprint_m,
        hint = fit_hint(*.half_size_m, *.smallest_m)
    )]
    CubeDoesNotFit {
        /// `object_half_size_m`.
        half_size_m: f64,
        /// `object_gap_m`.
        gap_m: f64,
        /// 2·(√2·half + gap), metres.
        footprint_m: f64,
        /// The smaller side of a table top, metres.
        smallest_m: f64,
    },
    /// The candidate poses leave part of a table top outside every cone.
    #[error(
        "[zones]: the {cone} cone of the candidate poses does not cover the table tops \
         (point {point_m:?} of table {zone} is outside every pose's cone); widen \
         zones.{cone}_half_angle_deg or zones.{cone}_range_m, or raise zones.poses_tangential / zones.poses_radial",
        zone = .table + 1
    )]
    Coverage {
        /// `view` or `reach`.
        cone: &'static str,
        /// The table (0-based; the message counts from 1, as the zone labels do).
        table: usize,
        /// A table-top point (object centre height) no pose covers.
        point_m: [f64; 3],
    },
    /// Settling hit `settle_step_limit` before every object came to rest.
    #[error(
        "settling: the objects did not come to rest within zones.settle_step_limit = {steps} \
         steps (at rest: every object slower than zones.settle_speed_mps for \
         zones.settle_quiet_steps steps in a row; at the last step the fastest moved at \
         {max_speed:.4} m/s); raise zones.settle_step_limit (allowed 1..=100000) or lower \
         zones.drop_height_m (= {drop_height_m}, allowed [0.001, 0.5])",
        max_speed = .max_speed_mps
    )]
    NotAtRest {
        /// Physics steps run: the limit.
        steps: usize,
        /// The largest linear speed of an object at the last step, m/s.
        max_speed_mps: f64,
        /// `drop_height_m`, metres.
        drop_height_m: f64,
    },
    /// Rejection sampling found no collision-free position for an object.
    #[error(
        "placement: no collision-free position for object {object} after {tries} tries; \
         lower zones.n_objects or zones.object_half_size_m, or raise zones.placement_tries"
    )]
    Placement {
        /// The object (0-based).
        object: usize,
        /// Tries spent.
        tries: usize,
    },
    /// Core rejected the factor layout or the information space.
    #[error("zones: {0}")]
    Core(CoreError),
    /// An explicit object position given to the world builder is unusable.
    #[error("explicit position of object {object}: {detail}")]
    ExplicitPosition {
        /// The object (0-based).
        object: usize,
        /// What is wrong.
        detail: String,
    },
}

impl From<ZonesError> for CoreError {
    fn from(e: ZonesError) -> Self {
        CoreError::Domain(e.to_string())
    }
}

/// Configuration of the zones domain (§6.2), with each field's default and allowed range.
///
/// Frame: z up, gravity −9.81 m/s² along z, the robot's fixed base at the origin, the N
/// tables evenly spaced on a ring around it (table k at angle 2πk/N).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZonesConfig {
    /// Number of zones N, one table each (default 5). Allowed 2..=32.
    pub n_zones: usize,
    /// Number of objects M (default 5). Allowed 1..=64.
    pub n_objects: usize,
    /// Table top extent along the ring (tangential), metres (default 0.6). Allowed 0.1..=5.
    pub table_width_m: f64,
    /// Table top extent towards the robot (radial), metres (default 0.4). Allowed 0.1..=5.
    pub table_depth_m: f64,
    /// Height of the table top surface above the floor, metres (default 0.75). Allowed (0, 3].
    pub table_height_m: f64,
    /// Thickness of the table top slab, metres (default 0.04). Allowed 0.005..=0.5.
    pub table_thickness_m: f64,
    /// Sets the ring radius with `min_ring_radius_m`, metres (default 0.3). It is not the
    /// distance between adjacent tables: at the radius it sets, their inner corners are
    /// `table_gap_m · cos(π/n_zones)` apart for n_zones ≥ 3, and `table_gap_m` for 2 (more
    /// when `min_ring_radius_m` sets a larger radius; see [`crate::zones::scene`]).
    /// Allowed 0..=5.
    pub table_gap_m: f64,
    /// Smallest distance from the robot to a table centre, metres (default 1.0). Allowed 0..=50.
    pub min_ring_radius_m: f64,
    /// Half the edge of the cube objects, metres (default 0.025). Allowed 0.005..=0.2, and a
    /// cube with its gap must fit on a table top: 2·(√2·`object_half_size_m` +
    /// `object_gap_m`) < min(`table_width_m`, `table_depth_m`).
    pub object_half_size_m: f64,
    /// Smallest clearance between objects at placement, and between an object and the edge
    /// of its table top, metres (default 0.01). Allowed 0..=1, and the fit above.
    pub object_gap_m: f64,
    /// Height above the table top the objects are dropped from, metres (default 0.005).
    /// Allowed 0.001..=0.5: a cube dropped from 0 touches the table, which the placement
    /// query counts as a collision.
    pub drop_height_m: f64,
    /// Friction coefficient of tables and objects (default 0.8). Allowed 0..=10.
    pub friction: f64,
    /// An object is at rest when its linear speed is below this, m/s (default 0.001). Allowed (0, 1].
    pub settle_speed_mps: f64,
    /// Settling ends after this many consecutive steps with every object at rest (default 5).
    /// Allowed 1..=1000.
    pub settle_quiet_steps: usize,
    /// Settling ends after at most this many physics steps (1/60 s each) (default 300); objects
    /// not at rest by then are an error ([`ZonesError::NotAtRest`]). Allowed 1..=100000.
    pub settle_step_limit: usize,
    /// Rejection-sampling tries per object (default 1000). Allowed 1..=1000000.
    pub placement_tries: usize,
    /// Horizontal distance from a table's near edge to its sensor position, metres (default 0.3).
    /// Allowed 0..=5.
    pub sensor_standoff_m: f64,
    /// Height of the sensor above the table top, metres (default 0.5). Allowed (0, 5].
    pub sensor_height_m: f64,
    /// Candidate poses per table along the ring direction (default 3). Allowed 1..=16.
    pub poses_tangential: usize,
    /// Candidate poses per table towards the robot (default 2). Allowed 1..=16.
    pub poses_radial: usize,
    /// Half-angle of the visibility cone, degrees (default 20). Allowed (0, 80].
    pub view_half_angle_deg: f64,
    /// Range of the visibility cone, metres (default 1.5). Allowed (0, 20].
    pub view_range_m: f64,
    /// Half-angle of the reachability cone, degrees (default 12). Allowed (0, 80].
    pub reach_half_angle_deg: f64,
    /// Range of the reachability cone, metres (default 1.0). Allowed (0, 20].
    pub reach_range_m: f64,
    /// Standard deviation of a detection's position noise per axis, metres (default 0.01).
    /// Allowed (0, 1].
    pub position_sigma_m: f64,
    /// Probability that the real sensor misses a visible object (default 0.0). Allowed [0, 1).
    pub sensor_miss_rate: f64,
    /// The agent's model of a miss: weight factor for particles the cone saw empty (default 0.05).
    /// Allowed (0, 1): never 0, so particles are never wiped out.
    pub false_negative_rate: f64,
    /// Pixels per side of the depth image a detection returns (default 24). Allowed 2..=256.
    pub depth_pixels: usize,
    /// Slack when comparing a particle's distance with the depth image, metres (default 0.01).
    /// Allowed 0..=1.
    pub depth_tolerance_m: f64,
    /// Particles per object (default 200). Allowed 10..=100000.
    pub particles_per_object: usize,
    /// Resample when the effective sample size drops below this fraction of the particle
    /// count (default 0.5). Allowed (0, 1].
    pub resample_ess_fraction: f64,
    /// Standard deviation of the jitter added to resampled particles, metres (default 0.003).
    /// Allowed 0..=0.5.
    pub jitter_sigma_m: f64,
    /// Depletion: below this ESS fraction (before resampling) an update re-seeds (default 0.1).
    /// Allowed 0..=1.
    pub reseed_ess_fraction: f64,
    /// Fraction of particles re-seeded after negative evidence depleted the filter (default 0.2).
    /// Allowed 0..=1.
    pub reseed_fraction: f64,
    /// Candidate positions drawn per re-seeded particle (default 16). Allowed 1..=1000.
    pub reseed_tries: usize,
    /// Exploration: fraction of particles re-seeded (by the same rule) whenever negative
    /// evidence triggers a resample without depleting the filter (default 0.02). Without it
    /// a region that no particle happens to cover is never looked at. Allowed 0..=1.
    pub inject_fraction: f64,
    /// An object is localized when this much mass lies within `localize_radius_m` of its
    /// mode (default 0.8). Allowed (0, 1].
    pub localize_mass: f64,
    /// Radius for `localize_mass`, metres (default 0.04). Allowed (0, 1].
    pub localize_radius_m: f64,
    /// Cell size of the histogram that finds a particle cloud's mode, metres (default 0.05).
    /// Allowed (0, 1].
    pub mode_cell_m: f64,
    /// A detection farther than this from its predicted position violates the
    /// determinization, metres (default 0.1). Allowed (0, 10].
    pub violation_distance_m: f64,
}

impl Default for ZonesConfig {
    fn default() -> Self {
        Self {
            n_zones: 5,
            n_objects: 5,
            table_width_m: 0.6,
            table_depth_m: 0.4,
            table_height_m: 0.75,
            table_thickness_m: 0.04,
            table_gap_m: 0.3,
            min_ring_radius_m: 1.0,
            object_half_size_m: 0.025,
            object_gap_m: 0.01,
            drop_height_m: 0.005,
            friction: 0.8,
            settle_speed_mps: 0.001,
            settle_quiet_steps: 5,
            settle_step_limit: 300,
            placement_tries: 1000,
            sensor_standoff_m: 0.3,
            sensor_height_m: 0.5,
            poses_tangential: 3,
            poses_radial: 2,
            view_half_angle_deg: 20.0,
            view_range_m: 1.5,
            reach_half_angle_deg: 12.0,
            reach_range_m: 1.0,
            position_sigma_m: 0.01,
            sensor_miss_rate: 0.0,
            false_negative_rate: 0.05,
            depth_pixels: 24,
            depth_tolerance_m: 0.01,
            particles_per_object: 200,
            resample_ess_fraction: 0.5,
            jitter_sigma_m: 0.003,
            reseed_ess_fraction: 0.1,
            reseed_fraction: 0.2,
            reseed_tries: 16,
            inject_fraction: 0.02,
            localize_mass: 0.8,
            localize_radius_m: 0.04,
            mode_cell_m: 0.05,
            violation_distance_m: 0.1,
        }
    }
}

#[derive(Clone, Copy)]
enum Bound {
    Open(f64),
    Closed(f64),
}

fn check_f(field: &'static str, x: f64, lo: Bound, hi: Bound) -> Result<(), ZonesError> {
    let ok_lo = match lo {
        Bound::Open(l) => x > l,
        Bound::Closed(l) => x >= l,
    };
    let ok_hi = match hi {
        Bound::Open(h) => x < h,
        Bound::Closed(h) => x <= h,
    };
    if x.is_finite() && ok_lo && ok_hi {
        return Ok(());
    }
    let (lb, l) = match lo {
        Bound::Open(l) => ("(", l),
        Bound::Closed(l) => ("[", l),
    };
    let (hb, h) = match hi {
        Bound::Open(h) => (")", h),
        Bound::Closed(h) => ("]", h),
    };
    Err(ZonesError::Config {
        field,
        found: infogive_core::score::compact(x),
        allowed: format!("{lb}{l}, {h}{hb}"),
    })
}

fn check_u(field: &'static str, x: usize, lo: usize, hi: usize) -> Result<(), ZonesError> {
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        Err(ZonesError::Config {
            field,
            found: x.to_string(),
            allowed: format!("{lo}..={hi}"),
        })
    }
}

impl ZonesConfig {
    /// Checks every field against its documented range, and that the cubes fit on a table.
    pub fn validate(&self) -> Result<(), ZonesError> {
        use Bound::{Closed as C, Open as O};
        check_u("n_zones", self.n_zones, 2, 32)?;
        check_u("n_objects", self.n_objects, 1, 64)?;
        check_f("table_width_m", self.table_width_m, C(0.1), C(5.0))?;
        check_f("table_depth_m", self.table_depth_m, C(0.1), C(5.0))?;
        check_f("table_height_m", self.table_height_m, O(0.0), C(3.0))?;
        check_f(
            "table_thickness_m",
            self.table_thickness_m,
            C(0.005),
            C(0.5),
        )?;
        check_f("table_gap_m", self.table_gap_m, C(0.0), C(5.0))?;
        check_f("min_ring_radius_m", self.min_ring_radius_m, C(0.0), C(50.0))?;
        check_f(
            "object_half_size_m",
            self.object_half_size_m,
            C(0.005),
            C(0.2),
        )?;
        check_f("object_gap_m", self.object_gap_m, C(0.0), C(1.0))?;
        check_f("drop_height_m", self.drop_height_m, C(0.001), C(0.5))?;
        check_f("friction", self.friction, C(0.0), C(10.0))?;
        check_f("settle_speed_mps", self.settle_speed_mps, O(0.0), C(1.0))?;
        check_u("settle_quiet_steps", self.settle_quiet_steps, 1, 1000)?;
        check_u("settle_step_limit", self.settle_step_limit, 1, 100_000)?;
        check_u("placement_tries", self.placement_tries, 1, 1_000_000)?;
        check_f("sensor_standoff_m", self.sensor_standoff_m, C(0.0), C(5.0))?;
        check_f("sensor_height_m", self.sensor_height_m, O(0.0), C(5.0))?;
        check_u("poses_tangential", self.poses_tangential, 1, 16)?;
        check_u("poses_radial", self.poses_radial, 1, 16)?;
        check_f(
            "view_half_angle_deg",
            self.view_half_angle_deg,
            O(0.0),
            C(80.0),
        )?;
        check_f("view_range_m", self.view_range_m, O(0.0), C(20.0))?;
        check_f(
            "reach_half_angle_deg",
            self.reach_half_angle_deg,
            O(0.0),
            C(80.0),
        )?;
        check_f("reach_range_m", self.reach_range_m, O(0.0), C(20.0))?;
        check_f("position_sigma_m", self.position_sigma_m, O(0.0), C(1.0))?;
        check_f("sensor_miss_rate", self.sensor_miss_rate, C(0.0), O(1.0))?;
        check_f(
            "false_negative_rate",
            self.false_negative_rate,
            O(0.0),
            O(1.0),
        )?;
        check_u("depth_pixels", self.depth_pixels, 2, 256)?;
        check_f("depth_tolerance_m", self.depth_tolerance_m, C(0.0), C(1.0))?;
        // The start is stratified by table (`belief.rs`): every table needs a particle.
        check_u(
            "particles_per_object",
            self.particles_per_object,
            self.n_zones.max(10),
            100_000,
        )?;
        check_f(
            "resample_ess_fraction",
            self.resample_ess_fraction,
            O(0.0),
            C(1.0),
        )?;
        check_f("jitter_sigma_m", self.jitter_sigma_m, C(0.0), C(0.5))?;
        check_f(
            "reseed_ess_fraction",
            self.reseed_ess_fraction,
            C(0.0),
            C(1.0),
        )?;
        check_f("reseed_fraction", self.reseed_fraction, C(0.0), C(1.0))?;
        check_u("reseed_tries", self.reseed_tries, 1, 1000)?;
        check_f("inject_fraction", self.inject_fraction, C(0.0), C(1.0))?;
        check_f("localize_mass", self.localize_mass, O(0.0), C(1.0))?;
        check_f("localize_radius_m", self.localize_radius_m, O(0.0), C(1.0))?;
        check_f("mode_cell_m", self.mode_cell_m, O(0.0), C(1.0))?;
        check_f(
            "violation_distance_m",
            self.violation_distance_m,
            O(0.0),
            C(10.0),
        )?;
        // Placement draws centres from the table top inset by `placement_inset_m` on every
        // side; that region must not be empty.
        let footprint = 2.0 * self.placement_inset_m();
        let smallest = self.table_width_m.min(self.table_depth_m);
        if footprint >= smallest {
            return Err(ZonesError::CubeDoesNotFit {
                half_size_m: self.object_half_size_m,
                gap_m: self.object_gap_m,
                footprint_m: footprint,
                smallest_m: smallest,
            });
        }
        Ok(())
    }

    /// How far inside each edge of a table top random placement keeps an object's centre,
    /// metres: half the cube's diagonal (a cube of any yaw fits) plus `object_gap_m`.
    pub fn placement_inset_m(&self) -> f64 {
        self.object_half_size_m * std::f64::consts::SQRT_2 + self.object_gap_m
    }
}

/// What would fit, for [`ZonesError::CubeDoesNotFit`]'s message: the largest gap with this
/// half size, or, when the cube alone does not fit, the largest half size. Bounds are rounded
/// down, so that a value below the printed one is accepted.
fn fit_hint(half_size_m: f64, smallest_m: f64) -> String {
    let round_down = |x: f64| (x * 1e4).floor() / 1e4;
    let largest_gap_m = smallest_m / 2.0 - half_size_m * std::f64::consts::SQRT_2;
    if largest_gap_m > 0.0 {
        format!(
            "with this half size, object_gap_m < {}",
            round_down(largest_gap_m)
        )
    } else {
        format!(
            "the cube alone does not fit: object_half_size_m < {} even with object_gap_m = 0",
            round_down(smallest_m / (2.0 * std::f64::consts::SQRT_2))
        )
    }
}
