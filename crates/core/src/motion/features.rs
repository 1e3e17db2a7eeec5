//! The HumanML3D feature vector as named slices (`motion_process.py`, `extract_features`):
//! `[root_rot_vel 1 | root_lin_vel 2 | root_y 1 | ric 3(J-1) | rot6d 6(J-1) | local_vel 3J |
//! foot_contact 4]`, 263 values for t2m, 251 for KIT.
use super::skeleton::Skeleton;
use std::ops::Range;

/// Where each part of the feature vector lives, for one skeleton.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FeatureLayout {
    /// Root angular velocity about y, radians of the half-angle per frame (`arcsin` of the
    /// relative root quaternion's y component).
    pub root_rot_vel: Range<usize>,
    /// Root linear velocity on the xz plane, in the root's heading frame, metres per frame.
    pub root_lin_vel: Range<usize>,
    /// Root height, metres.
    pub root_y: Range<usize>,
    /// Joints 1..J relative to the root's xz, heading removed ("rotation-invariant coordinates").
    pub ric: Range<usize>,
    /// Local joint rotations of joints 1..J, continuous 6-D (first two matrix columns).
    pub rot6d: Range<usize>,
    /// Velocities of all J joints in the heading frame, metres per frame.
    pub local_vel: Range<usize>,
    /// Foot contacts: left ankle, left toe, right ankle, right toe (0 or 1).
    pub foot_contact: Range<usize>,
    /// Total size.
    pub dim: usize,
}

impl FeatureLayout {
    /// The layout for `skel` (`dim == skel.feature_dim()`).
    pub fn of(skel: &Skeleton) -> Self {
        let j = skel.num_joints();
        let mut at = 0;
        let mut take = |n: usize| {
            at += n;
            at - n..at
        };
        let layout = FeatureLayout {
            root_rot_vel: take(1),
            root_lin_vel: take(2),
            root_y: take(1),
            ric: take(3 * (j - 1)),
            rot6d: take(6 * (j - 1)),
            local_vel: take(3 * j),
            foot_contact: take(4),
            dim: 0,
        };
        FeatureLayout { dim: at, ..layout }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::{KIT, T2M};

    #[test]
    fn t2m_layout_matches_humanml3d() {
        let l = FeatureLayout::of(&T2M);
        assert_eq!(l.root_rot_vel, 0..1);
        assert_eq!(l.root_lin_vel, 1..3);
        assert_eq!(l.root_y, 3..4);
        assert_eq!(l.ric, 4..67);
        assert_eq!(l.rot6d, 67..193);
        assert_eq!(l.local_vel, 193..259);
        assert_eq!(l.foot_contact, 259..263);
        assert_eq!(l.dim, T2M.feature_dim());
        let k = FeatureLayout::of(&KIT);
        assert_eq!((k.foot_contact.end, k.dim), (251, KIT.feature_dim()));
    }
}
