//! Actions, observations and rewards of the zones domain (§6.2).

use crate::zones::poses::SensorPose;
use crate::zones::scene::{Cone, V3};
use std::fmt;
use std::sync::Arc;

/// Reward of `Move`.
pub const MOVE_REWARD: f64 = -1.0;
/// Reward of `Detect`.
pub const DETECT_REWARD: f64 = -5.0;
/// Reward of a successful `Recover`.
pub const RECOVER_SUCCESS_REWARD: f64 = -20.0;
/// Reward of a failed `Recover`.
pub const RECOVER_FAILURE_REWARD: f64 = -100.0;

/// An environment action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ZonesAction {
    /// Move the sensor/gripper to candidate pose `p` (an index into the scene's poses).
    Move(usize),
    /// Observe every unoccluded object inside the visibility cone.
    Detect,
    /// Remove the closest object inside the reachability cone.
    Recover,
}

impl fmt::Display for ZonesAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ZonesAction::Move(p) => write!(f, "Move({p})"),
            ZonesAction::Detect => f.write_str("Detect"),
            ZonesAction::Recover => f.write_str("Recover"),
        }
    }
}

/// One detected object. Object identities are known to the agent (each object is
/// recognizable), so a detection names its object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// The object (0-based).
    pub object: usize,
    /// Its measured centre, metres: the true centre plus Gaussian noise
    /// (σ = `position_sigma_m` per axis).
    pub position_m: V3,
}

/// The depth image of one `Detect`: per pixel, the distance along the pixel's ray to the
/// first surface (table or object), or the view range when the ray hits nothing in range.
///
/// Pixel (row `i`, column `j`) of a `side × side` image looks along
/// [`Cone::direction`] at image point u = (j + ½)·2/side − 1, v = (i + ½)·2/side − 1; the
/// cone itself is the inscribed disc u² + v² ≤ 1. This is the negative evidence: what the
/// cone saw, and up to where it saw it empty.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Pixels per side.
    pub side: usize,
    /// Row-major distances, metres.
    pub depths_m: Vec<f32>,
}

impl DepthImage {
    /// The pixel of image point (u, v) in [−1, 1]², clamped at the border.
    #[inline]
    pub fn pixel(&self, u: f64, v: f64) -> usize {
        let s = self.side as f64;
        let last = self.side.max(1) as isize - 1;
        let j = (((u + 1.0) * 0.5 * s) as isize).clamp(0, last) as usize;
        let i = (((v + 1.0) * 0.5 * s) as isize).clamp(0, last) as usize;
        i * self.side + j
    }

    /// The depth at image point (u, v), metres; infinite (nothing in the way) where an
    /// image whose pixels do not fill `side × side` has none.
    #[inline]
    pub fn depth_at(&self, u: f64, v: f64) -> f64 {
        self.depths_m
            .get(self.pixel(u, v))
            .map_or(f64::INFINITY, |&d| f64::from(d))
    }

    /// The image point (u, v) at the centre of pixel `(i, j)`.
    pub fn pixel_center(side: usize, i: usize, j: usize) -> (f64, f64) {
        let s = side as f64;
        (
            (j as f64 + 0.5) * 2.0 / s - 1.0,
            (i as f64 + 0.5) * 2.0 / s - 1.0,
        )
    }

    /// The world point of every pixel's hit (or range end) from `pose` with `cone`, metres.
    pub fn points(&self, pose: &SensorPose, cone: &Cone) -> Vec<V3> {
        let mut out = Vec::with_capacity(self.depths_m.len());
        for i in 0..self.side {
            for j in 0..self.side {
                let (u, v) = Self::pixel_center(self.side, i, j);
                let d = cone.direction(pose, u, v);
                let t = f64::from(self.depths_m[i * self.side + j]);
                out.push([
                    pose.position_m[0] + d[0] * t,
                    pose.position_m[1] + d[1] * t,
                    pose.position_m[2] + d[2] * t,
                ]);
            }
        }
        out
    }
}

/// What `Detect` returned.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectObservation {
    /// The objects seen, in object order.
    pub seen: Vec<Detection>,
    /// The depth image; `None` in a predicted observation (the maximum-likelihood
    /// determinization: the cone holds the predicted objects and nothing else). Without an
    /// image the filter ignores occlusion: every particle inside the cone of an object not
    /// seen is down-weighted, whatever stands in front of it.
    pub depth: Option<Arc<DepthImage>>,
}

/// The object a successful `Recover` removed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveredObject {
    /// The object (0-based).
    pub object: usize,
    /// Where it was grasped (its true centre), metres.
    pub position_m: V3,
}

/// An observation.
#[derive(Debug, Clone, PartialEq)]
pub enum ZonesObservation {
    /// After `Move`: the pose reached (motion is deterministic).
    Moved {
        /// The pose index.
        pose: usize,
    },
    /// After `Detect`.
    Detect(DetectObservation),
    /// After `Recover`: the object removed, or `None` for a failure.
    Recover {
        /// The object removed, if any.
        recovered: Option<RecoveredObject>,
    },
}
