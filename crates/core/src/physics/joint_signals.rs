//! Per-frame joint-based signals (the quantities behind the paper's float / penetrate / clip
//! metrics, `crate::eval::physical`), for cross-validating the geometric checks frame by frame.
//!
//! The thresholds are `crate::eval::physical`'s (not restated here).
use serde::Serialize;

use crate::eval::physical;
use crate::motion::skeleton::Skeleton;

/// Foot joint height below which a foot is in contact, metres ([`physical::CONTACT_HEIGHT_M`]).
pub const CONTACT_HEIGHT_M: f32 = physical::CONTACT_HEIGHT_M as f32;
/// Lowest-joint height above which a frame floats, metres ([`physical::FLOAT_HEIGHT_M`]).
pub const FLOAT_HEIGHT_M: f32 = physical::FLOAT_HEIGHT_M as f32;
/// Toe-toe distance below which the feet clip, metres ([`physical::CLIP_DISTANCE_M`]).
pub const CLIP_DISTANCE_M: f32 = physical::CLIP_DISTANCE_M as f32;

/// Joint-based signals of one frame.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct JointFrame {
    /// Lowest joint height above the ground, metres (`h_i`).
    pub lowest_m: f32,
    /// Foot joint (t2m `left_foot` / `right_foot`, joints 10 / 11) below `CONTACT_HEIGHT_M`.
    pub contact: [bool; 2],
    /// `|j10 - j11|`, metres.
    pub foot_foot_distance_m: f32,
}

impl JointFrame {
    /// From joint positions in REP 103 (z up), skeleton order, and the ground height.
    pub fn from_links(links: &[[f64; 3]], skel: &Skeleton, ground_m: f32) -> Self {
        Self::from_points(links, skel.toes(), ground_m)
    }

    /// From any tracked points (REP 103), `feet` = the indices of the two foot points.
    pub fn from_points(links: &[[f64; 3]], feet: [usize; 2], ground_m: f32) -> Self {
        let h = |j: usize| links[j][2] as f32 - ground_m;
        let lowest_m = (0..links.len()).map(h).fold(f32::INFINITY, f32::min);
        let [l, r] = feet;
        let d = (0..3)
            .map(|k| (links[l][k] - links[r][k]).powi(2))
            .sum::<f64>()
            .sqrt() as f32;
        JointFrame {
            lowest_m,
            contact: [h(l) < CONTACT_HEIGHT_M, h(r) < CONTACT_HEIGHT_M],
            foot_foot_distance_m: d,
        }
    }
}
