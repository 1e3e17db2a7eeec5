//! The humanoid's design: which URDF joints realise each skeleton joint, their limits, and the
//! collision / visual geometry, all derived from [`crate::motion::skeleton::T2M`] so that the
//! URDF cannot drift from the skeleton (see [`super::urdf_gen::generate_urdf`]).
//!
//! Frames follow ROS REP 103 (x forward, y left, z up). HumanML3D data is y-up and faces +Z, so a
//! HumanML3D vector `(x, y, z)` is the REP 103 vector `(z, x, y)` ([`hml_to_ros`]).

use crate::motion::skeleton::Skeleton;

/// HumanML3D (y up, facing +Z) to REP 103 (z up, facing +x): `x = z_hml, y = x_hml, z = y_hml`.
/// A cyclic permutation of the axes, i.e. a proper rotation.
pub fn hml_to_ros(v: [f32; 3]) -> [f32; 3] {
    [v[2], v[0], v[1]]
}

/// Inverse of [`hml_to_ros`].
pub fn ros_to_hml(v: [f32; 3]) -> [f32; 3] {
    [v[1], v[2], v[0]]
}

/// How the motion of one skeleton joint (the bone from its parent to it, and its own rotation)
/// is realised in the URDF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mount {
    /// Rigid in the parent link (the primary child of a multi-child joint, and the leaves).
    Fixed,
    /// Three prismatic joints (x, y, z of the parent link) that move the joint centre. Used for
    /// the secondary children of the pelvis (hips) and of spine3 (collars): HumanML3D's hip and
    /// collar bones are not rigid in the pelvis / chest (their angle varies per subject and, in
    /// generated motions, per frame, by up to 20 degrees), so a rigid link would miss the 3 cm
    /// bound. A robot locks these at the values of its own body.
    Offset,
}

/// The three revolute joints of a ball joint, outermost first (left-side values; the right side
/// is the mirror image, [`Ball::mirrored`]). The last axis is the bone's own (twist); the middle
/// one is perpendicular to the other two, so every rotation has a decomposition, and the ball is
/// in gimbal lock where the bone lies along the first axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Unit axis per revolute joint, in the parent link's frame at rest (joint origins have
    /// identity rotation).
    pub axes: [[f64; 3]; 3],
    /// URDF joint name suffix per revolute joint (`<joint>_<name>`).
    pub names: [&'static str; 3],
    /// `[lower, upper]` in degrees per revolute joint.
    pub limits_deg: [[f64; 2]; 3],
}

impl Ball {
    /// The right-side ball: the mirror image in the sagittal plane (y -> -y). Mirroring turns an
    /// axis `a` into `-(a_x, -a_y, a_z)` (axes are pseudo-vectors) with the same limits; an axis
    /// that comes out as a negative principal axis is written positive with negated limits, so
    /// principal balls mirror as "roll and yaw negated, pitch kept".
    pub fn mirrored(&self) -> Ball {
        let mut out = *self;
        for m in 0..3 {
            let [x, y, z] = self.axes[m];
            let a = [-x, y, -z];
            let negative_principal =
                a.iter().filter(|v| v.abs() < 1e-12).count() == 2 && a.iter().sum::<f64>() < 0.0;
            if negative_principal {
                out.axes[m] = a.map(|v| if v == 0.0 { 0.0 } else { -v });
                let [lo, hi] = self.limits_deg[m];
                out.limits_deg[m] = [-hi, -lo];
            } else {
                out.axes[m] = a;
            }
        }
        out
    }
}

/// Names of the rotation about each axis.
pub const AXIS_NAMES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Limits of the prismatic joints of an [`Mount::Offset`], metres either side of the rest offset.
pub const OFFSET_RANGE_M: f64 = 0.15;

/// The design of one skeleton joint.
#[derive(Debug, Clone, Copy)]
pub struct JointDesign {
    /// How the joint centre sits in the parent link.
    pub mount: Mount,
    /// The ball rotating this joint's link (`None`: no rotation, the link is a fixed frame).
    pub ball: Option<Ball>,
    /// Link mass, kg (a 70 kg adult, after de Leva 1996's segment fractions).
    pub mass_kg: f64,
}

/// A ball of principal axes in the order `axes` (0 = x roll, 1 = y pitch, 2 = z yaw) with the
/// limits of the joint about x, y and z (degrees, indexed by axis, not order).
const fn ball(axes: [usize; 3], x: [f64; 2], y: [f64; 2], z: [f64; 2]) -> Option<Ball> {
    const E: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let lim = [x, y, z];
    Some(Ball {
        axes: [E[axes[0]], E[axes[1]], E[axes[2]]],
        names: [
            AXIS_NAMES[axes[0]],
            AXIS_NAMES[axes[1]],
            AXIS_NAMES[axes[2]],
        ],
        limits_deg: [lim[axes[0]], lim[axes[1]], lim[axes[2]]],
    })
}

// Axis orders: the bone axis turns last (twist), so the first two are the anatomical swings.
// Limb and spine bones lie along z: pitch, roll, yaw (as humanoid robots do). Lateral bones
// (collars) along y: roll, yaw, pitch. The foot along x: pitch, yaw, roll. The shoulders have
// an oblique first axis instead ([`SHOULDER_BALL`]).
const ZB: [usize; 3] = [1, 0, 2];
const YB: [usize; 3] = [0, 2, 1];
const XB: [usize; 3] = [1, 2, 0];

/// `1 / sqrt(3)` and `1 / sqrt(2)`.
const INV_SQRT3: f64 = 0.577_350_269_189_625_8;
const INV_SQRT2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The left shoulder: a chain with an oblique first axis, so that its gimbal lock (the upper arm
/// along the first axis) lies where arms do not go. A pitch-roll-yaw shoulder locks with the arm
/// held out sideways (and a roll-pitch-yaw one with the arm forward), common poses where pitch
/// and yaw then spin by up to pi within a few frames. Here the lock axis is
/// `(1, -1, -1) / sqrt(3)`: the arm reaching forward, across and down to the other hip (through
/// the body) or its opposite, back, out and up; 54.7 degrees from hanging, forward and sideways
/// alike. On HumanML3D 012314, the MDM outputs and the synthetic corpus the upper arm never comes
/// within 18.7 degrees of it (docs/robot.md, "Continuity").
/// - `oblique` turns about that axis (the arm sweeps a cone through hanging, forward and across),
///   0 hanging, 120 degrees forward, 60 sideways, 180 overhead, -60 back;
/// - `swing` about `(1, 1, 0) / sqrt(2)` (horizontal, forward-out) tilts the arm away from the
///   lock axis (positive: out and back), 0 hanging, 70.5 degrees sideways / overhead / back;
/// - `yaw` about the bone (humeral rotation).
///
/// Limits cover every direction an arm reaches (the lock's neighbourhood of 5 degrees and, for
/// `oblique`, the wedge between overhead and behind the head across, 230..260 degrees, excluded),
/// and keep the decomposition on one branch.
pub const SHOULDER_BALL: Ball = Ball {
    axes: [
        [INV_SQRT3, -INV_SQRT3, -INV_SQRT3],
        [INV_SQRT2, INV_SQRT2, 0.0],
        [0.0, 0.0, 1.0],
    ],
    names: ["oblique", "swing", "yaw"],
    limits_deg: [[-100.0, 230.0], [-50.0, 120.0], [-150.0, 150.0]],
};

/// Rest direction of the bone from joint `c`'s parent to `c` (HumanML3D axes): t2m's raw offset,
/// except the collar -> shoulder bones, which t2m's raw offsets point down (`[0, -1, 0]`) but
/// which are lateral in the human (and SMPL) rest pose; lengths are unchanged.
pub fn rest_direction_hml(skel: &Skeleton, c: usize) -> [f32; 3] {
    match (skel.name, c) {
        ("t2m", 16) => [1.0, 0.0, 0.0],
        ("t2m", 17) => [-1.0, 0.0, 0.0],
        _ => skel.raw_offsets[c],
    }
}

/// Design per t2m joint, in skeleton order (left-side balls; the right side uses
/// [`Ball::mirrored`]).
/// Pitch sign conventions (REP 103, right hand rule about +y): positive pitch moves a downward
/// bone backwards (hip extension, knee flexion, shoulder extension), an upward bone forwards
/// (spine flexion), and the toe down (plantar flexion).
pub fn t2m_design(joint: usize) -> JointDesign {
    use Mount::*;
    let (mount, ball, mass_kg) = match joint {
        // pelvis: the floating base.
        0 => (Fixed, None, 11.0),
        // hips: flexion 150, extension 50, abduction 90 / adduction 45, rotation 70.
        1 | 2 => (
            Offset,
            ball(ZB, [-45.0, 90.0], [-150.0, 50.0], [-70.0, 70.0]),
            10.0,
        ),
        // spine1..3 (lumbar to thoracic): flexion 70, extension 40, side bend 40, twist 45,
        // about the natural curvature of HumanML3D's (SMPL's) spine, which the straight t2m
        // rest pose lacks: spine1 +40, spine2 +15, spine3 -35 degrees pitch (measured on 012314).
        3 => (
            Fixed,
            ball(ZB, [-40.0, 40.0], [-20.0, 110.0], [-45.0, 45.0]),
            8.0,
        ),
        6 => (
            Fixed,
            ball(ZB, [-40.0, 40.0], [-25.0, 85.0], [-45.0, 45.0]),
            6.0,
        ),
        9 => (
            Fixed,
            ball(ZB, [-40.0, 40.0], [-75.0, 35.0], [-45.0, 45.0]),
            8.0,
        ),
        // knees: flexion 160, hyperextension 15; the small roll / yaw of a real knee.
        4 | 5 => (
            Fixed,
            ball(ZB, [-30.0, 30.0], [-15.0, 160.0], [-50.0, 50.0]),
            3.0,
        ),
        // ankles: plantar flexion 70, dorsiflexion 50, inversion / eversion 60 (subtalar included),
        // abduction 45.
        7 | 8 => (
            Fixed,
            ball(XB, [-60.0, 60.0], [-50.0, 70.0], [-45.0, 45.0]),
            1.0,
        ),
        // toes, head, wrists: leaves of the skeleton (no rotation observable): fixed frames.
        10 | 11 => (Fixed, None, 0.0),
        15 => (Fixed, None, 4.0),
        20 | 21 => (Fixed, None, 0.4),
        // neck: flexion 60, extension 100 (about the natural forward lean of the t2m neck), side bend
        // 50, rotation 80.
        12 => (
            Fixed,
            ball(ZB, [-50.0, 50.0], [-100.0, 60.0], [-80.0, 80.0]),
            1.0,
        ),
        // collars (sterno-clavicular; the collar -> shoulder bone is lateral, see
        // [`rest_direction_hml`]): elevation / depression, protraction / retraction, twist: 60.
        13 | 14 => (
            Offset,
            ball(YB, [-60.0, 60.0], [-60.0, 60.0], [-60.0, 60.0]),
            0.8,
        ),
        // shoulders: the oblique chain of SHOULDER_BALL.
        16 | 17 => (Fixed, Some(SHOULDER_BALL), 1.9),
        // elbows: flexion 160 (negative pitch: the forearm swings forward), carrying angle,
        // pronation / supination 100.
        18 | 19 => (
            Fixed,
            ball(ZB, [-45.0, 45.0], [-160.0, 15.0], [-100.0, 100.0]),
            1.1,
        ),
        _ => panic!("t2m has 22 joints, got index {joint}"),
    };
    JointDesign {
        mount,
        ball,
        mass_kg,
    }
}

/// Is this t2m joint on the right side (mirrored limits)?
pub fn is_right(name: &str) -> bool {
    name.starts_with("right_")
}

/// The child of `joint` whose bone sets the joint's link axis (the primary child): spine1 for the
/// pelvis, the neck for spine3, the only child otherwise.
pub fn primary_child(skel: &Skeleton, joint: usize) -> Option<usize> {
    let children: Vec<usize> = (0..skel.num_joints())
        .filter(|&c| skel.parents[c] == Some(joint))
        .collect();
    match children.len() {
        0 => None,
        1 => Some(children[0]),
        // The child continuing the spine (its raw offset points up).
        _ => children
            .iter()
            .copied()
            .find(|&c| skel.raw_offsets[c][1] > 0.5)
            .or(Some(children[0])),
    }
}

/// A collision / visual primitive in a link's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    /// A capsule between two points (metres), with a radius. Written to the URDF as a cylinder
    /// named `<link>_capsule` plus two end spheres (standard URDF has no capsule).
    Capsule {
        /// One end, metres.
        a: [f64; 3],
        /// The other end, metres.
        b: [f64; 3],
        /// Radius, metres.
        radius_m: f64,
    },
    /// A box with its centre, full size and a pitch about the link's y axis (radians).
    Box {
        /// Centre, metres.
        center: [f64; 3],
        /// Full size, metres.
        size: [f64; 3],
        /// Pitch about the link's y axis, radians.
        pitch_rad: f64,
    },
    /// A sphere.
    Sphere {
        /// Centre, metres.
        center: [f64; 3],
        /// Radius, metres.
        radius_m: f64,
    },
}

/// Height of the ankle joint above the sole in a flat-foot stance, metres. HumanML3D puts the
/// lowest joint of a motion on the floor (`process_file` subtracts the minimum height), and in
/// stance its ankles are ~5 cm above its toes (measured on HumanML3D's 012314: 0.049 m), so the
/// sole passes through the toe joint and below the ankle by this much.
pub const ANKLE_ABOVE_SOLE_M: f64 = 0.05;

/// Lateral width of the sole box, metres.
const FOOT_WIDTH_M: f64 = 0.10;
/// Top of the sole box above the ankle joint, metres.
const FOOT_TOP_ABOVE_ANKLE_M: f64 = 0.02;
/// Length of the sole box behind the ankle, metres: none, the box starts directly below the
/// ankle. A rigid heel corner behind the ankle dips below the ankle's height when the toes are up
/// at heel strike (the former 4 cm overhang went 8.4 mm into the floor on HumanML3D's clean
/// 012314, whose joints never do); the heel ball ([`HEEL_RADIUS_M`]) is the heel instead.
const SOLE_BEHIND_ANKLE_M: f64 = 0.0;
/// Length of the sole box ahead of the toe joint, metres: none, real toes bend at push-off and a
/// rigid toe tip would dig in.
const SOLE_AHEAD_OF_TOE_M: f64 = 0.0;
/// Radius of the heel ball, metres. The heel is a sphere centred on the ankle joint, so its
/// lowest point is this far below the ankle whatever the foot's pitch or roll: equal to
/// [`ANKLE_ABOVE_SOLE_M`], it is tangent to the sole under the ankle in stance and follows the
/// ankle's height at heel strike, as the joint-based metrics (lowest joint = lowest point)
/// assume; it reaches as far behind the ankle as a real heel (~5 cm).
const HEEL_RADIUS_M: f64 = ANKLE_ABOVE_SOLE_M;

/// Geometry of the link of t2m joint `joint`, given the ROS-frame offset of its primary child
/// (`None` for leaves). Capsules are inset where links meet so that neighbours of the rest pose
/// do not overlap (thighs at the hips, arms at the chest).
pub fn t2m_geometry(
    skel: &Skeleton,
    joint: usize,
    child_offset: Option<[f64; 3]>,
) -> Vec<Primitive> {
    let along = |from: f64, to: f64, r: f64| -> Primitive {
        let o = child_offset.unwrap_or([0.0; 3]);
        Primitive::Capsule {
            a: [o[0] * from, o[1] * from, o[2] * from],
            b: [o[0] * to, o[1] * to, o[2] * to],
            radius_m: r,
        }
    };
    let name = skel.joint_names[joint];
    match joint {
        // Pelvis: a lateral capsule (hip girdle).
        0 => vec![Primitive::Capsule {
            a: [0.0, -0.06, -0.02],
            b: [0.0, 0.06, -0.02],
            radius_m: 0.10,
        }],
        1 | 2 => vec![along(0.2, 1.0, 0.06)],
        3 => vec![along(0.0, 1.0, 0.10)],
        6 => vec![along(0.0, 1.0, 0.10)],
        // Chest: a lateral capsule between the shoulder joints' medial sides.
        9 => vec![Primitive::Capsule {
            a: [0.0, -0.07, 0.08],
            b: [0.0, 0.07, 0.08],
            radius_m: 0.10,
        }],
        // Shanks stop short of the ankle so that the foot, not the shin, meets the floor.
        4 | 5 => vec![along(0.0, 0.85, 0.045)],
        7 | 8 => {
            // The foot: a sole box from under the ankle to the toe joint, lying level when the
            // ankle is ANKLE_ABOVE_SOLE_M above the toe joint (the link's x axis, ankle -> toe,
            // is then pitched down by alpha), and a heel ball around the ankle. The box comes
            // first: it is the link's inertia.
            let toe = child_offset.expect("ankle has a toe");
            let len = (toe[0] * toe[0] + toe[1] * toe[1] + toe[2] * toe[2]).sqrt();
            let alpha = (ANKLE_ABOVE_SOLE_M / len).asin();
            let toe_x = len * alpha.cos();
            let x0 = -SOLE_BEHIND_ANKLE_M;
            let x1 = toe_x + SOLE_AHEAD_OF_TOE_M;
            let z0 = -ANKLE_ABOVE_SOLE_M;
            let z1 = FOOT_TOP_ABOVE_ANKLE_M;
            let c_level = [(x0 + x1) / 2.0, 0.0, (z0 + z1) / 2.0];
            // Level frame -> link frame: rotate by -alpha about y (link = level * Ry(alpha)).
            let (s, c) = (-alpha).sin_cos();
            let center = [
                c * c_level[0] + s * c_level[2],
                0.0,
                -s * c_level[0] + c * c_level[2],
            ];
            vec![
                Primitive::Box {
                    center,
                    size: [x1 - x0, FOOT_WIDTH_M, z1 - z0],
                    pitch_rad: -alpha,
                },
                Primitive::Sphere {
                    center: [0.0; 3],
                    radius_m: HEEL_RADIUS_M,
                },
            ]
        }
        10 | 11 => vec![],
        12 => vec![along(0.1, 0.9, 0.05)],
        15 => vec![Primitive::Sphere {
            center: [0.02, 0.0, 0.06],
            radius_m: 0.10,
        }],
        13 | 14 => vec![along(0.2, 0.8, 0.04)],
        16 | 17 => vec![along(0.15, 1.0, 0.045)],
        18 | 19 => vec![along(0.0, 1.0, 0.04)],
        // Hands hang from the wrist along the forearm.
        20 | 21 => vec![Primitive::Capsule {
            a: [0.0, 0.0, -0.03],
            b: [0.0, 0.0, -0.12],
            radius_m: 0.035,
        }],
        _ => panic!("t2m has 22 joints, got {name}"),
    }
}

/// HumanML3D joints `[T, J, 3]` (y up) as REP 103 points per frame ([`hml_to_ros`]), metres.
pub fn ros_points(joints: ndarray::ArrayView3<f32>) -> Vec<Vec<nalgebra::Vector3<f64>>> {
    joints
        .outer_iter()
        .map(|f| {
            f.outer_iter()
                .map(|j| {
                    let r = hml_to_ros([j[0], j[1], j[2]]);
                    nalgebra::Vector3::new(r[0] as f64, r[1] as f64, r[2] as f64)
                })
                .collect()
        })
        .collect()
}
