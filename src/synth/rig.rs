//! The kinematic rig: a [`Pose`] (pelvis placement, spine angles, foot and wrist targets) turned
//! into the 22 t2m joint positions by forward kinematics along the t2m tree plus two-bone IK for
//! legs and arms. Every bone is placed as `parent + length * unit_direction`, so bone lengths are
//! exactly `T2M.bone_lengths_m` in every frame.
//!
//! Frames: y up, a body faces +Z at yaw 0 and its left is +X (the t2m raw offsets put the left
//! hip at +x). Positive yaw turns the body to its left (counter-clockwise seen from above).
use crate::motion::skeleton::T2M;
use nalgebra::{Rotation3, Vector3};

/// 3-vector of f64 (metres).
pub type V3 = Vector3<f64>;

/// Joint indices of the t2m skeleton used by the rig.
pub mod j {
    /// The pelvis (root).
    pub const PELVIS: usize = 0;
    /// Hips (left, right).
    pub const HIP: [usize; 2] = [1, 2];
    /// Knees (left, right).
    pub const KNEE: [usize; 2] = [4, 5];
    /// Ankles (left, right).
    pub const ANKLE: [usize; 2] = [7, 8];
    /// Toes (feet; left, right).
    pub const TOE: [usize; 2] = [10, 11];
    /// Spine joints, bottom up.
    pub const SPINE: [usize; 3] = [3, 6, 9];
    /// Neck.
    pub const NECK: usize = 12;
    /// Head.
    pub const HEAD: usize = 15;
    /// Collars (left, right).
    pub const COLLAR: [usize; 2] = [13, 14];
    /// Shoulders (left, right).
    pub const SHOULDER: [usize; 2] = [16, 17];
    /// Elbows (left, right).
    pub const ELBOW: [usize; 2] = [18, 19];
    /// Wrists (left, right).
    pub const WRIST: [usize; 2] = [20, 21];
}

pub use crate::motion::side::{LEFT, RIGHT};

/// +1 for the left side (+x), -1 for the right.
pub fn side_sign(side: usize) -> f64 {
    if side == LEFT {
        1.0
    } else {
        -1.0
    }
}

/// Bone length of joint `i` (from its parent), metres.
pub fn bone(i: usize) -> f64 {
    T2M.bone_lengths_m[i] as f64
}

/// Ankle height of a flat foot standing on the ground (toe joint at y = 0). Real HumanML3D
/// standing frames have the ankle ~5.5 cm and the toe joint ~1 cm above the floor.
pub const ANKLE_FLAT_M: f64 = 0.055;

/// Foot pitch (angle of ankle -> toe below horizontal) that puts a planted toe at y = 0 with the
/// ankle at [`ANKLE_FLAT_M`].
pub fn flat_pitch(side: usize) -> f64 {
    (ANKLE_FLAT_M / bone(j::TOE[side])).asin()
}

/// Longest hip -> ankle distance the legs are driven to (a touch short of straight so the knee
/// direction stays defined).
pub fn leg_reach(side: usize) -> f64 {
    0.985 * (bone(j::KNEE[side]) + bone(j::ANKLE[side]))
}

/// Rotation about +y (yaw).
pub fn ry(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), a)
}
/// Rotation about +x (positive pitches an upward vector forward, to +z).
pub fn rx(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), a)
}
/// Rotation about +z.
pub fn rz(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), a)
}

/// Forward unit vector of a heading.
pub fn fwd(yaw: f64) -> V3 {
    V3::new(yaw.sin(), 0.0, yaw.cos())
}
/// Left unit vector of a heading.
pub fn left(yaw: f64) -> V3 {
    V3::new(yaw.cos(), 0.0, -yaw.sin())
}

/// Rest directions of the bones in the parent body frame (left, up, forward), measured on
/// standing frames of HumanML3D (the t2m raw offsets are IK references, not a human rest pose).
fn rest_dir(i: usize) -> V3 {
    let d = match i {
        1 => [0.56, -0.82, -0.08],
        2 => [-0.56, -0.82, -0.08],
        3 => [0.0, 0.95, -0.30],
        6 => [0.0, 0.84, 0.53],
        9 => [0.0, 0.50, 0.86],
        12 => [0.0, 0.94, 0.31],
        13 => [0.50, 0.85, 0.18],
        14 => [-0.50, 0.85, 0.18],
        15 => [0.0, 0.80, 0.60],
        16 => [0.95, -0.15, 0.20],
        17 => [-0.95, -0.15, 0.20],
        _ => [0.0, -1.0, 0.0],
    };
    V3::new(d[0], d[1], d[2]).normalize()
}

/// One foot: the toe joint's world position and the direction of the ankle -> toe bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPose {
    /// Toe joint (t2m `*_foot`) position, metres.
    pub toe: V3,
    /// Yaw of the foot (its forward direction).
    pub yaw: f64,
    /// Angle of the ankle -> toe bone below horizontal; [`flat_pitch`] for a flat foot, more
    /// with the heel raised.
    pub pitch: f64,
}

impl FootPose {
    /// Unit ankle -> toe direction.
    pub fn dir(&self) -> V3 {
        ry(self.yaw) * V3::new(0.0, -self.pitch.sin(), self.pitch.cos())
    }
    /// Ankle position implied by the toe and direction.
    pub fn ankle(&self, side: usize) -> V3 {
        self.toe - bone(j::TOE[side]) * self.dir()
    }
    /// Blend two foot poses.
    pub fn lerp(&self, o: &FootPose, w: f64) -> FootPose {
        FootPose {
            toe: self.toe.lerp(&o.toe, w),
            yaw: lerp_angle(self.yaw, o.yaw, w),
            pitch: lerp(self.pitch, o.pitch, w),
        }
    }
}

/// One arm, in the chest frame: the wrist relative to the shoulder and the direction the elbow
/// points (the IK pole).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    /// Wrist target relative to the shoulder, chest frame (left, up, forward), metres.
    pub wrist: V3,
    /// Elbow pole, chest frame.
    pub pole: V3,
}

impl ArmPose {
    /// An arm from joint angles: shoulder flexion (forward raise, rad; negative swings back),
    /// abduction (sideways raise, rad) and elbow flexion (rad, forearm bends forward/up).
    pub fn from_angles(side: usize, flex: f64, abd: f64, elbow: f64) -> ArmPose {
        let s = side_sign(side);
        let down = V3::new(0.0, -1.0, 0.0);
        let upper = rx(-flex) * (rz(s * abd) * down);
        let fore = rx(-(flex + elbow)) * (rz(s * abd) * down);
        let elbow_p = bone(j::ELBOW[side]) * upper;
        let wrist = elbow_p + bone(j::WRIST[side]) * fore;
        // Bias the pole back and out so a straight arm still has a defined bending plane.
        ArmPose {
            wrist,
            pole: elbow_p + V3::new(s * 0.03, 0.0, -0.03),
        }
    }
    /// Hanging relaxed, elbows a little bent.
    pub fn rest(side: usize) -> ArmPose {
        ArmPose::from_angles(side, 0.0, 0.12, 0.25)
    }
    /// Blend two arm poses.
    pub fn lerp(&self, o: &ArmPose, w: f64) -> ArmPose {
        ArmPose {
            wrist: self.wrist.lerp(&o.wrist, w),
            pole: self.pole.lerp(&o.pole, w),
        }
    }
}

/// Everything that sets one frame of the skeleton.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Pelvis joint, world, metres.
    pub pelvis: V3,
    /// Body heading (rad).
    pub yaw: f64,
    /// Pelvis forward tilt (rad).
    pub pitch: f64,
    /// Pelvis roll, positive drops the right hip (rad).
    pub roll: f64,
    /// Total forward bend of the spine, spread over its three joints (rad; negative leans back).
    pub spine_bend: f64,
    /// Total sideways bend of the spine, positive to the left (rad).
    pub spine_side: f64,
    /// Total twist of the chest relative to the pelvis, positive to the left (rad).
    pub spine_twist: f64,
    /// Head nod relative to the chest (rad, positive looks down).
    pub head_pitch: f64,
    /// Head turn relative to the chest (rad, positive to the left).
    pub head_yaw: f64,
    /// Feet, left then right.
    pub feet: [FootPose; 2],
    /// Arms, left then right.
    pub arms: [ArmPose; 2],
    /// How far the knees point outward (added to the knee pole, body-lateral units).
    pub knee_out: f64,
}

impl Pose {
    /// A neutral standing pose on the given feet (pelvis centred over them at standing height).
    pub fn standing(feet: [FootPose; 2], yaw: f64) -> Pose {
        let mut p = Pose {
            pelvis: V3::zeros(),
            yaw,
            pitch: 0.0,
            roll: 0.0,
            spine_bend: 0.0,
            spine_side: 0.0,
            spine_twist: 0.0,
            head_pitch: 0.0,
            head_yaw: 0.0,
            feet,
            arms: [ArmPose::rest(LEFT), ArmPose::rest(RIGHT)],
            knee_out: 0.15,
        };
        let mid = 0.5 * (feet[0].ankle(0) + feet[1].ankle(1));
        p.pelvis = V3::new(mid.x, 0.0, mid.z) - 0.02 * fwd(yaw);
        p.pelvis.y = p.max_pelvis_y(0.955);
        p
    }

    /// Blend two poses (angles and targets interpolated; `w` = 0 gives `self`).
    pub fn lerp(&self, o: &Pose, w: f64) -> Pose {
        Pose {
            pelvis: self.pelvis.lerp(&o.pelvis, w),
            yaw: lerp_angle(self.yaw, o.yaw, w),
            pitch: lerp(self.pitch, o.pitch, w),
            roll: lerp(self.roll, o.roll, w),
            spine_bend: lerp(self.spine_bend, o.spine_bend, w),
            spine_side: lerp(self.spine_side, o.spine_side, w),
            spine_twist: lerp(self.spine_twist, o.spine_twist, w),
            head_pitch: lerp(self.head_pitch, o.head_pitch, w),
            head_yaw: lerp(self.head_yaw, o.head_yaw, w),
            feet: [
                self.feet[0].lerp(&o.feet[0], w),
                self.feet[1].lerp(&o.feet[1], w),
            ],
            arms: [
                self.arms[0].lerp(&o.arms[0], w),
                self.arms[1].lerp(&o.arms[1], w),
            ],
            knee_out: lerp(self.knee_out, o.knee_out, w),
        }
    }

    /// Pelvis orientation.
    pub fn pelvis_rot(&self) -> Rotation3<f64> {
        ry(self.yaw) * rx(self.pitch) * rz(-self.roll)
    }

    /// Hip joint position of `side`.
    pub fn hip(&self, side: usize) -> V3 {
        self.pelvis + self.pelvis_rot() * (bone(j::HIP[side]) * rest_dir(j::HIP[side]))
    }

    /// Highest pelvis y at which both ankles are within `frac` of the full leg length (keeping
    /// the pelvis x/z and orientation). `f64::INFINITY` never happens: feet out of horizontal
    /// reach give the height where the leg is horizontal-limited (ankle height).
    pub fn max_pelvis_y(&self, frac: f64) -> f64 {
        let mut best = f64::INFINITY;
        for side in [LEFT, RIGHT] {
            best = best.min(self.max_pelvis_y_for(side, frac));
        }
        best
    }

    /// Like [`Pose::max_pelvis_y`] for one leg.
    pub fn max_pelvis_y_for(&self, side: usize, frac: f64) -> f64 {
        let reach = frac * (bone(j::KNEE[side]) + bone(j::ANKLE[side]));
        let rel = self.pelvis_rot() * (bone(j::HIP[side]) * rest_dir(j::HIP[side]));
        let a = self.feet[side].ankle(side);
        let hx = self.pelvis.x + rel.x - a.x;
        let hz = self.pelvis.z + rel.z - a.z;
        let dh2 = hx * hx + hz * hz;
        let v = (reach * reach - dh2).max(0.0).sqrt();
        a.y + v - rel.y
    }

    /// Spine segment rotations (relative), one per spine joint.
    fn spine_step(&self) -> Rotation3<f64> {
        rx(self.spine_bend / 3.0) * rz(-self.spine_side / 3.0) * ry(self.spine_twist / 3.0)
    }

    /// World orientation of the chest (spine3) and the shoulder positions.
    pub fn chest(&self) -> (Rotation3<f64>, [V3; 2]) {
        let p = self.solve();
        let rc = self.chest_rot();
        (rc, [p[j::SHOULDER[0]], p[j::SHOULDER[1]]])
    }

    fn chest_rot(&self) -> Rotation3<f64> {
        let s = self.spine_step();
        self.pelvis_rot() * s * s * s
    }

    /// Arm pose whose wrist lands on a world point (pole given in the chest frame).
    pub fn arm_to_world(&self, side: usize, target: V3, pole: V3) -> ArmPose {
        let (rc, sh) = self.chest();
        ArmPose {
            wrist: rc.inverse() * (target - sh[side]),
            pole,
        }
    }

    /// The 22 joint positions (forward kinematics + two-bone IK).
    pub fn solve(&self) -> [V3; 22] {
        let mut p = [V3::zeros(); 22];
        let rp = self.pelvis_rot();
        let step = self.spine_step();
        p[j::PELVIS] = self.pelvis;
        for side in [LEFT, RIGHT] {
            p[j::HIP[side]] = self.hip(side);
        }
        // Spine: the bone into each spine joint turns with the segment below it.
        let mut r = rp;
        let mut prev = j::PELVIS;
        for &sj in &j::SPINE {
            p[sj] = p[prev] + r * (bone(sj) * rest_dir(sj));
            r *= step;
            prev = sj;
        }
        let rc = r;
        p[j::NECK] = p[9] + rc * (bone(j::NECK) * rest_dir(j::NECK));
        let rh = rc * ry(self.head_yaw) * rx(self.head_pitch);
        p[j::HEAD] = p[j::NECK] + rh * (bone(j::HEAD) * rest_dir(j::HEAD));
        for side in [LEFT, RIGHT] {
            let c = j::COLLAR[side];
            p[c] = p[9] + rc * (bone(c) * rest_dir(c));
            let sh = j::SHOULDER[side];
            p[sh] = p[c] + rc * (bone(sh) * rest_dir(sh));
            let arm = &self.arms[side];
            let (e, w) = two_bone_ik(
                p[sh],
                p[sh] + rc * arm.wrist,
                bone(j::ELBOW[side]),
                bone(j::WRIST[side]),
                rc * arm.pole,
                rc * V3::new(side_sign(side) * 0.3, 0.0, -1.0),
            );
            p[j::ELBOW[side]] = e;
            p[j::WRIST[side]] = w;
        }
        for side in [LEFT, RIGHT] {
            let f = &self.feet[side];
            let dir = f.dir();
            let target = f.toe - bone(j::TOE[side]) * dir;
            // Knees point along the foot, a little outward.
            let out = side_sign(side) * self.knee_out;
            let pole = fwd(f.yaw) + fwd(self.yaw) + out * left(self.yaw);
            let (k, a) = two_bone_ik(
                p[j::HIP[side]],
                target,
                bone(j::KNEE[side]),
                bone(j::ANKLE[side]),
                pole,
                fwd(self.yaw),
            );
            p[j::KNEE[side]] = k;
            p[j::ANKLE[side]] = a;
            p[j::TOE[side]] = a + bone(j::TOE[side]) * dir;
        }
        p
    }
}

/// Two-bone IK: the middle joint and end of a chain `root -(a)- mid -(b)- end` reaching for
/// `target`, bending toward `pole` (`fallback` when the pole is parallel to the chain). The
/// end is on the target when it is within reach, else as close as the chain allows; both bone
/// lengths are exact either way.
pub fn two_bone_ik(root: V3, target: V3, a: f64, b: f64, pole: V3, fallback: V3) -> (V3, V3) {
    let mut d = target - root;
    let mut len = d.norm();
    if len < 1e-9 {
        d = V3::new(0.0, -1.0, 0.0);
        len = 1e-9;
    }
    let dir = d / len;
    let len = len.clamp((a - b).abs() + 1e-6, a + b - 1e-6);
    let mut perp = pole - dir * pole.dot(&dir);
    if perp.norm() < 1e-6 {
        perp = fallback - dir * fallback.dot(&dir);
        if perp.norm() < 1e-6 {
            perp = dir.cross(&V3::new(1.0, 0.0, 0.0));
        }
    }
    let perp = perp.normalize();
    let cos_a = ((a * a + len * len - b * b) / (2.0 * a * len)).clamp(-1.0, 1.0);
    let sin_a = (1.0 - cos_a * cos_a).sqrt();
    let mid = root + a * (cos_a * dir + sin_a * perp);
    let end = root + len * dir;
    // Re-place the end from the middle joint so |end - mid| == b to the last bit.
    let end = mid + b * (end - mid).normalize();
    (mid, end)
}

/// Linear interpolation.
pub fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + (b - a) * w
}

/// Interpolate angles along the shorter arc.
pub fn lerp_angle(a: f64, b: f64, w: f64) -> f64 {
    let mut d = (b - a) % std::f64::consts::TAU;
    if d > std::f64::consts::PI {
        d -= std::f64::consts::TAU;
    } else if d < -std::f64::consts::PI {
        d += std::f64::consts::TAU;
    }
    a + d * w
}

/// Cubic ease 3u^2 - 2u^3 on [0, 1] (clamped).
pub fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// Neutral foothold of one foot for a body at `root` (pelvis x/z) facing `yaw`, `width_m` the
/// ankle's lateral distance from the centre line and `toe_out` the foot's outward yaw.
pub fn neutral_foot(side: usize, root: V3, yaw: f64, width_m: f64, toe_out: f64) -> FootPose {
    let s = side_sign(side);
    let fyaw = yaw + s * toe_out;
    let pitch = flat_pitch(side);
    let ankle = V3::new(root.x, 0.0, root.z) + s * width_m * left(yaw) + 0.02 * fwd(yaw);
    let f = FootPose {
        toe: V3::zeros(),
        yaw: fyaw,
        pitch,
    };
    let toe = ankle + bone(j::TOE[side]) * f.dir();
    FootPose {
        toe: V3::new(toe.x, 0.0, toe.z),
        ..f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet() -> [FootPose; 2] {
        [
            neutral_foot(LEFT, V3::zeros(), 0.0, 0.1, 0.15),
            neutral_foot(RIGHT, V3::zeros(), 0.0, 0.1, 0.15),
        ]
    }

    #[test]
    fn bones_have_t2m_lengths_in_any_pose() {
        let mut pose = Pose::standing(feet(), 0.3);
        pose.spine_bend = 0.7;
        pose.spine_twist = -0.4;
        pose.pelvis.y -= 0.3;
        pose.arms[0] = ArmPose::from_angles(LEFT, 2.0, 0.4, 1.2);
        pose.arms[1].wrist = V3::new(0.0, -5.0, 0.0); // out of reach: clamped, still exact
        let p = pose.solve();
        for i in 1..22 {
            let par = T2M.parents[i].unwrap();
            let l = (p[i] - p[par]).norm();
            assert!((l - bone(i)).abs() < 1e-9, "bone {i}: {l} vs {}", bone(i));
        }
    }

    #[test]
    fn standing_feet_reach_their_targets_on_the_ground() {
        let pose = Pose::standing(feet(), 0.0);
        let p = pose.solve();
        for side in [LEFT, RIGHT] {
            assert!((p[j::TOE[side]] - pose.feet[side].toe).norm() < 1e-9);
            assert!(p[j::TOE[side]].y.abs() < 1e-9);
            assert!((p[j::ANKLE[side]].y - ANKLE_FLAT_M).abs() < 1e-9);
        }
        // Left is +x, the figure faces +z, the head is the highest joint at a human height.
        assert!(p[j::HIP[LEFT]].x > p[j::HIP[RIGHT]].x);
        assert!(p[j::TOE[LEFT]].z > p[j::ANKLE[LEFT]].z);
        // t2m "head" is the base of the skull: ~1.45 m on a standing HumanML3D subject.
        assert!((1.35..1.6).contains(&p[j::HEAD].y), "head {}", p[j::HEAD].y);
        assert!((0.85..0.98).contains(&p[0].y), "pelvis {}", p[0].y);
    }
}
