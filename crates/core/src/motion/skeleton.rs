//! Skeletons of the two standard text-to-motion datasets, as values of one type so that nothing
//! downstream hard-codes 22 joints or 263 features.
//!
//! Mirrors HumanML3D's `paramUtil.py` (`t2m_raw_offsets`, `t2m_kinematic_chain`, `kit_*`) and the
//! constants of `motion_representation.ipynb` (`fid_l`, `fid_r`, `face_joint_indx`, `l_idx1/2`).

/// A kinematic tree with the constants the HumanML3D pipeline needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skeleton {
    /// Short dataset name: `"t2m"` (HumanML3D) or `"kit"` (KIT-ML).
    pub name: &'static str,
    /// One name per joint, in dataset order.
    pub joint_names: &'static [&'static str],
    /// Parent of each joint; `None` for the root (joint 0).
    pub parents: &'static [Option<usize>],
    /// Unit direction of each bone in the rest pose (`*_raw_offsets`).
    pub raw_offsets: &'static [[f32; 3]],
    /// Length of the bone from each joint's parent to the joint, metres (root: 0). For t2m these
    /// are the lengths of HumanML3D's target skeleton (every processed motion has exactly them).
    pub bone_lengths_m: &'static [f32],
    /// Chains from the root outward, as in `paramUtil.py`.
    pub kinematic_chain: &'static [&'static [usize]],
    /// Left foot joints (ankle, toe): `fid_l`.
    pub left_foot: [usize; 2],
    /// Right foot joints (ankle, toe): `fid_r`.
    pub right_foot: [usize; 2],
    /// `face_joint_indx`: right hip, left hip, right shoulder, left shoulder (sets the heading).
    pub face_joints: [usize; 4],
    /// `l_idx1, l_idx2`: the leg joints whose bone sets the uniform-skeleton scale.
    pub scale_joints: [usize; 2],
    /// Frames per second of the dataset.
    pub fps: f32,
}

impl Skeleton {
    /// Number of joints (22 for t2m, 21 for KIT).
    pub fn num_joints(&self) -> usize {
        self.joint_names.len()
    }

    /// Size of the HumanML3D feature vector: `4 + 3(J-1) + 6(J-1) + 3J + 4` (263 / 251).
    pub fn feature_dim(&self) -> usize {
        let j = self.num_joints();
        4 + 3 * (j - 1) + 6 * (j - 1) + 3 * j + 4
    }

    /// Rest-pose offset of each joint from its parent, metres: `raw_offsets * bone_lengths_m`.
    pub fn offsets_m(&self) -> Vec<[f32; 3]> {
        self.raw_offsets
            .iter()
            .zip(self.bone_lengths_m)
            .map(|(d, &l)| [d[0] * l, d[1] * l, d[2] * l])
            .collect()
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| *n == name)
    }

    /// The four foot joints, left then right: (ankle, toe) each.
    pub fn feet(&self) -> [usize; 4] {
        [
            self.left_foot[0],
            self.left_foot[1],
            self.right_foot[0],
            self.right_foot[1],
        ]
    }

    /// The two toe joints, left then right: the feet of GMD's metrics (skating, clipping).
    pub fn toes(&self) -> [usize; 2] {
        [self.left_foot[1], self.right_foot[1]]
    }

    /// The skeleton whose feature size is `dim` (263 -> t2m, 251 -> KIT).
    pub fn for_feature_dim(dim: usize) -> Option<&'static Skeleton> {
        [&T2M, &KIT].into_iter().find(|s| s.feature_dim() == dim)
    }

    /// The skeleton with `n` joints (22 -> t2m, 21 -> KIT).
    pub fn for_num_joints(n: usize) -> Option<&'static Skeleton> {
        [&T2M, &KIT].into_iter().find(|s| s.num_joints() == n)
    }
}

/// HumanML3D's 22-joint skeleton (the first 22 SMPL joints), 20 fps, 263-d features.
pub const T2M: Skeleton = Skeleton {
    name: "t2m",
    joint_names: &[
        "pelvis",
        "left_hip",
        "right_hip",
        "spine1",
        "left_knee",
        "right_knee",
        "spine2",
        "left_ankle",
        "right_ankle",
        "spine3",
        "left_foot",
        "right_foot",
        "neck",
        "left_collar",
        "right_collar",
        "head",
        "left_shoulder",
        "right_shoulder",
        "left_elbow",
        "right_elbow",
        "left_wrist",
        "right_wrist",
    ],
    parents: &[
        None,
        Some(0),
        Some(0),
        Some(0),
        Some(1),
        Some(2),
        Some(3),
        Some(4),
        Some(5),
        Some(6),
        Some(7),
        Some(8),
        Some(9),
        Some(9),
        Some(9),
        Some(12),
        Some(13),
        Some(14),
        Some(16),
        Some(17),
        Some(18),
        Some(19),
    ],
    raw_offsets: &[
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
    ],
    // Measured on HumanML3D's processed data (constant to 1e-7 m in every motion).
    bone_lengths_m: &[
        0.0, 0.103074, 0.109883, 0.131568, 0.393623, 0.390188, 0.143190, 0.432433, 0.425643,
        0.057365, 0.143382, 0.149419, 0.219360, 0.137487, 0.143383, 0.103039, 0.131614, 0.122984,
        0.256840, 0.263092, 0.266012, 0.269876,
    ],
    kinematic_chain: &[
        &[0, 2, 5, 8, 11],
        &[0, 1, 4, 7, 10],
        &[0, 3, 6, 9, 12, 15],
        &[9, 14, 17, 19, 21],
        &[9, 13, 16, 18, 20],
    ],
    left_foot: [7, 10],
    right_foot: [8, 11],
    face_joints: [2, 1, 17, 16],
    scale_joints: [5, 8],
    fps: T2M_FPS,
};

/// HumanML3D's (t2m) frame rate: the one rate of the corpus, the models and the node's output.
pub const T2M_FPS: f32 = 20.0;

/// KIT-ML's 21-joint skeleton (MMM), 12.5 fps, 251-d features. Its raw offsets put the right side
/// at +x. Bone lengths are those of a 1.7 m adult (KIT's own target skeleton is not shipped here);
/// reading KIT features never uses them.
pub const KIT: Skeleton = Skeleton {
    name: "kit",
    joint_names: &[
        "root",
        "torso_lower",
        "torso_upper",
        "neck",
        "head",
        "right_shoulder",
        "right_elbow",
        "right_wrist",
        "left_shoulder",
        "left_elbow",
        "left_wrist",
        "right_hip",
        "right_knee",
        "right_ankle",
        "right_heel",
        "right_toe",
        "left_hip",
        "left_knee",
        "left_ankle",
        "left_heel",
        "left_toe",
    ],
    parents: &[
        None,
        Some(0),
        Some(1),
        Some(2),
        Some(3),
        Some(3),
        Some(5),
        Some(6),
        Some(3),
        Some(8),
        Some(9),
        Some(0),
        Some(11),
        Some(12),
        Some(13),
        Some(14),
        Some(0),
        Some(16),
        Some(17),
        Some(18),
        Some(19),
    ],
    raw_offsets: &[
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ],
    bone_lengths_m: &[
        0.0, 0.10, 0.22, 0.20, 0.12, 0.18, 0.28, 0.26, 0.18, 0.28, 0.26, 0.10, 0.40, 0.42, 0.06,
        0.14, 0.10, 0.40, 0.42, 0.06, 0.14,
    ],
    kinematic_chain: &[
        &[0, 11, 12, 13, 14, 15],
        &[0, 16, 17, 18, 19, 20],
        &[0, 1, 2, 3, 4],
        &[3, 5, 6, 7],
        &[3, 8, 9, 10],
    ],
    left_foot: [19, 20],
    right_foot: [14, 15],
    face_joints: [11, 16, 5, 8],
    scale_joints: [17, 18],
    fps: 12.5,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_follow_the_joint_count() {
        assert_eq!(T2M.num_joints(), 22);
        assert_eq!(T2M.feature_dim(), 263);
        assert_eq!(KIT.num_joints(), 21);
        assert_eq!(KIT.feature_dim(), 251);
        assert_eq!(Skeleton::for_feature_dim(251).unwrap().name, "kit");
        assert_eq!(Skeleton::for_num_joints(22).unwrap().name, "t2m");
        assert!(Skeleton::for_feature_dim(100).is_none());
    }

    #[test]
    fn tables_are_consistent() {
        for s in [&T2M, &KIT] {
            let j = s.num_joints();
            assert_eq!(s.parents.len(), j);
            assert_eq!(s.raw_offsets.len(), j);
            assert_eq!(s.bone_lengths_m.len(), j);
            assert_eq!(s.parents[0], None);
            // Every chain link is a parent -> child edge, and every non-root joint is on a chain.
            let mut seen = vec![false; j];
            seen[0] = true;
            for chain in s.kinematic_chain {
                for w in chain.windows(2) {
                    assert_eq!(s.parents[w[1]], Some(w[0]), "{}: {:?}", s.name, w);
                    seen[w[1]] = true;
                }
            }
            assert!(seen.iter().all(|&x| x), "{}", s.name);
            for (i, p) in s.parents.iter().enumerate().skip(1) {
                assert!(p.unwrap() < i, "parents precede children");
            }
        }
    }

    #[test]
    fn t2m_standing_height_is_human() {
        // Pelvis to head plus the longer leg: a ~1.7 m adult.
        let up: f32 = [3, 6, 9, 12, 15]
            .iter()
            .map(|&i| T2M.bone_lengths_m[i])
            .sum();
        let leg: f32 = [1, 4, 7]
            .iter()
            .map(|&i| T2M.bone_lengths_m[i])
            .sum::<f32>()
            - 0.1;
        assert!((1.4..1.9).contains(&(up + leg)), "{}", up + leg);
        assert_eq!(T2M.joint_index("right_wrist"), Some(21));
        assert_eq!(T2M.feet(), [7, 10, 8, 11]);
    }
}
