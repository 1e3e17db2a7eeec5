//! The seams between the ROS plumbing and the motion stack: where motions come from
//! ([`MotionSource`]), how they become robot joint angles ([`Retargeter`]) and how they are judged
//! ([`MotionChecker`]). The node only talks to these traits.
//!
//! Until the MDM sampler (`crate::model`/`crate::diffusion`/`crate::text`), `crate::robot::retarget`
//! and `crate::physics::GroundScene::check` land, the node runs on clearly labelled stand-ins:
//! [`StandInGenerator`] (a deterministic procedural walk on the t2m skeleton, no model),
//! [`StandInRetargeter`] (limb angles read off the 22 joint positions, matched to URDF joints by
//! name) and [`StandInChecker`] (the four metrics from joint heights and speeds, no rapier scene).
//! Each says so in its `name()`, which the node puts in logs, diagnostics and every result.
use crate::motion::skeleton::{Skeleton, T2M};
use anyhow::{bail, Context, Result};
use nalgebra::{Rotation3, Vector3};
use ndarray::Array3;
use std::path::Path;

/// Frames per second of every motion the node publishes (HumanML3D's rate).
pub const FPS: f32 = 20.0;

/// One validated goal, with the node's defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub goal_id: String,
    pub text: String,
    pub duration_s: f32,
    pub seed: u64,
    pub num_candidates: u32,
    pub guidance: f32,
}

/// A generated motion: joint positions on a dataset skeleton.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// `[T, J, 3]` metres, y up, the HumanML3D convention (x left, z forward).
    pub joints_m: Array3<f32>,
    pub skeleton: &'static Skeleton,
    pub fps: f32,
}

/// A motion on the robot: one row of joint positions per frame plus the root pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotMotion {
    /// URDF joint names, the column order of `positions`.
    pub joint_names: Vec<String>,
    /// `[T][N]` radians (metres for prismatic joints).
    pub positions: Vec<Vec<f64>>,
    /// Root pose per frame in the world frame, ROS convention (x forward, y left, z up):
    /// translation (m) and quaternion `[x, y, z, w]`.
    pub root_translation_m: Vec<[f64; 3]>,
    pub root_rotation_xyzw: Vec<[f64; 4]>,
}

/// The physics verdict on one candidate (see `reindiffuse_msgs/PhysicsReport`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckReport {
    pub skate_ratio: f32,
    pub float_m: f32,
    pub penetrate_m: f32,
    pub clip_m: f32,
    pub rapier_checked: bool,
    pub rapier_penetrating_frames: u32,
    pub rapier_max_penetration_m: f32,
    pub rapier_self_collision_frames: u32,
    /// Higher is better; picks the best candidate.
    pub reward: f32,
}

/// Thresholds of the physics gate, from the node parameters `gate.*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    pub max_skate_ratio: f32,
    pub max_float_m: f32,
    pub max_penetrate_m: f32,
    pub max_clip_m: f32,
    pub max_rapier_penetration_m: f32,
}

impl Gate {
    /// Whether a report passes every threshold.
    pub fn passes(&self, r: &CheckReport) -> bool {
        r.skate_ratio <= self.max_skate_ratio
            && r.float_m <= self.max_float_m
            && r.penetrate_m <= self.max_penetrate_m
            && r.clip_m <= self.max_clip_m
            && (!r.rapier_checked || r.rapier_max_penetration_m <= self.max_rapier_penetration_m)
    }
}

/// Produces candidate motions for a goal. `attempt` counts regenerations (0 first) so a source
/// can vary its seed. Runs on the node's worker thread, never on the DDS executor.
pub trait MotionSource: Send {
    /// For logs, diagnostics and `MotionResult.generator`.
    fn name(&self) -> String;
    /// Where it runs (`"cpu"`, `"cuda:0"`, `"none"` for procedural stand-ins).
    fn device(&self) -> String;
    fn generate(&mut self, goal: &Goal, attempt: u32) -> Result<Candidate>;
}

/// Maps a skeleton motion to the robot's joints.
pub trait Retargeter: Send {
    fn name(&self) -> String;
    /// The URDF's movable joints, in output column order.
    fn joint_names(&self) -> &[String];
    fn retarget(&self, candidate: &Candidate) -> Result<RobotMotion>;
}

/// Judges physical plausibility.
pub trait MotionChecker: Send {
    fn name(&self) -> String;
    fn check(&self, candidate: &Candidate, robot: &RobotMotion) -> Result<CheckReport>;
}

// ------------------------------------------------------------------------------------------------
// Stand-in generator

/// NOT the model: a deterministic procedural gait on the t2m skeleton, so the node runs end to end
/// before the MDM sampler is wired in. Text picks a gait by keyword (`run`, `walk`, `backward`,
/// `stand`/`idle`/`wave`); the seed varies stride and phase slightly. The stance foot is pinned to
/// the ground (the root moves by the stance foot's displacement), so it does not skate.
#[derive(Debug, Clone, Default)]
pub struct StandInGenerator {
    /// Sleep per candidate, mimicking a model's latency (parameter `stand_in.delay_s`).
    pub delay: std::time::Duration,
}

/// The label the node shows for [`StandInGenerator`].
pub const STAND_IN_GENERATOR: &str = "stand-in generator, no model loaded";

#[derive(Debug, Clone, Copy)]
struct Gait {
    /// Stride frequency, Hz (one left + one right step per cycle).
    freq_hz: f32,
    hip_amp_rad: f32,
    knee_amp_rad: f32,
    arm_amp_rad: f32,
    /// +1 forward, -1 backward, 0 in place.
    direction: f32,
}

fn gait_for(text: &str) -> Gait {
    let t = text.to_lowercase();
    let has = |w: &str| t.split(|c: char| !c.is_alphanumeric()).any(|x| x.starts_with(w));
    if has("stand") || has("idle") || has("wave") || has("still") {
        Gait { freq_hz: 0.5, hip_amp_rad: 0.0, knee_amp_rad: 0.0, arm_amp_rad: 0.15, direction: 0.0 }
    } else if has("run") || has("jog") || has("sprint") {
        Gait { freq_hz: 1.4, hip_amp_rad: 0.6, knee_amp_rad: 1.4, arm_amp_rad: 0.7, direction: 1.0 }
    } else {
        let direction = if has("backward") || has("back") { -1.0 } else { 1.0 };
        Gait { freq_hz: 0.9, hip_amp_rad: 0.4, knee_amp_rad: 1.0, arm_amp_rad: 0.35, direction }
    }
}

/// A small deterministic hash (FNV-1a) so the stand-in's variation depends on text and seed only.
fn fnv(text: &str, seed: u64) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325 ^ seed.wrapping_mul(0x9E3779B97F4A7C15);
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Forward kinematics on a skeleton: `local[j]` rotates the bones below joint j.
fn forward_kinematics(skel: &Skeleton, local: &[Rotation3<f32>]) -> Vec<Vector3<f32>> {
    let offsets = skel.offsets_m();
    let n = skel.num_joints();
    let mut pos = vec![Vector3::zeros(); n];
    let mut glob = vec![Rotation3::identity(); n];
    for j in 0..n {
        match skel.parents[j] {
            None => glob[j] = local[j],
            Some(p) => {
                let o = offsets[j];
                pos[j] = pos[p] + glob[p] * Vector3::new(o[0], o[1], o[2]);
                glob[j] = glob[p] * local[j];
            }
        }
    }
    pos
}

impl MotionSource for StandInGenerator {
    fn name(&self) -> String {
        STAND_IN_GENERATOR.to_string()
    }
    fn device(&self) -> String {
        "none (procedural)".to_string()
    }

    fn generate(&mut self, goal: &Goal, attempt: u32) -> Result<Candidate> {
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        let skel = &T2M;
        let frames = ((goal.duration_s * FPS).round() as usize).max(1);
        let h = fnv(&goal.text, goal.seed.wrapping_add(attempt as u64));
        let jitter = |k: u32| ((h >> (k * 8)) & 0xff) as f32 / 255.0 - 0.5; // [-0.5, 0.5]
        let mut g = gait_for(&goal.text);
        g.freq_hz *= 1.0 + 0.1 * jitter(0);
        g.hip_amp_rad *= 1.0 + 0.1 * jitter(1);
        let phase0 = std::f32::consts::PI * jitter(2);
        let idx = |name: &str| skel.joint_index(name).expect("t2m joint");
        let (lh, rh, lk, rk) = (idx("left_hip"), idx("right_hip"), idx("left_knee"), idx("right_knee"));
        let (la, ra) = (idx("left_ankle"), idx("right_ankle"));
        let (ls, rs, le, re) =
            (idx("left_shoulder"), idx("right_shoulder"), idx("left_elbow"), idx("right_elbow"));
        let feet = skel.feet();

        let mut local_frames = Vec::with_capacity(frames);
        let mut left_stance = Vec::with_capacity(frames);
        for f in 0..frames {
            let t = f as f32 / FPS;
            let ph = 2.0 * std::f32::consts::PI * g.freq_hz * t + phase0;
            let mut local = vec![Rotation3::identity(); skel.num_joints()];
            // Hip pitch about +x: negative swings the leg forward (+z). Legs in anti-phase.
            let dir = if g.direction == 0.0 { 1.0 } else { g.direction };
            let (hip_l, hip_r) = (-dir * g.hip_amp_rad * ph.sin(), dir * g.hip_amp_rad * ph.sin());
            // Knees flex (shank backwards, +x rotation) during each leg's swing half.
            // A full bump (cube root) so the swing foot leaves the contact band early.
            let (knee_l, knee_r) = (g.knee_amp_rad * ph.cos().max(0.0).cbrt(), g.knee_amp_rad * (-ph.cos()).max(0.0).cbrt());
            let rx = |a: f32| Rotation3::from_axis_angle(&Vector3::x_axis(), a);
            local[lh] = rx(hip_l);
            local[rh] = rx(hip_r);
            local[lk] = rx(knee_l);
            local[rk] = rx(knee_r);
            // Ankles keep the feet level, so the toes clear the ground in swing.
            local[la] = rx(-(hip_l + knee_l));
            local[ra] = rx(-(hip_r + knee_r));
            // Arms swing opposite to the legs; elbows slightly bent. Arms hang down (-y).
            local[ls] = Rotation3::from_axis_angle(&Vector3::x_axis(), dir * g.arm_amp_rad * ph.sin());
            local[rs] = Rotation3::from_axis_angle(&Vector3::x_axis(), -dir * g.arm_amp_rad * ph.sin());
            local[le] = Rotation3::from_axis_angle(&Vector3::x_axis(), -0.3);
            local[re] = Rotation3::from_axis_angle(&Vector3::x_axis(), -0.3);
            local_frames.push(forward_kinematics(skel, &local));
            // Left leg is in stance while the right one swings (right knee flexing).
            left_stance.push(ph.cos() <= 0.0);
        }

        // Place on the ground: the lowest foot joint at y = 0; the root advances by the stance
        // foot's backward motion so the stance foot stays put (no skating by construction).
        let mut joints = Array3::<f32>::zeros((frames, skel.num_joints(), 3));
        let mut root_z = 0.0f32;
        for f in 0..frames {
            let p = &local_frames[f];
            let min_y = feet.iter().map(|&j| p[j].y).fold(f32::INFINITY, f32::min);
            if f > 0 {
                let prev = &local_frames[f - 1];
                let stance = if left_stance[f] { feet[0] } else { feet[2] };
                root_z += prev[stance].z - p[stance].z;
            }
            for j in 0..skel.num_joints() {
                joints[[f, j, 0]] = p[j].x;
                joints[[f, j, 1]] = p[j].y - min_y;
                joints[[f, j, 2]] = p[j].z + root_z;
            }
        }
        if joints.iter().any(|v| !v.is_finite()) {
            bail!("stand-in generator produced non-finite joints for {:?}", goal.text);
        }
        Ok(Candidate { joints_m: joints, skeleton: skel, fps: FPS })
    }
}

// ------------------------------------------------------------------------------------------------
// Stand-in retargeting

/// One movable URDF joint: name, type and limits.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    /// Revolute/prismatic joints have limits; continuous ones do not.
    pub limited: bool,
}

/// The parts of a URDF the node needs: its text (for `/robot_description`), root link and
/// movable joints.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub urdf_xml: String,
    pub robot_name: String,
    pub root_link: String,
    pub joints: Vec<UrdfJoint>,
}

impl RobotModel {
    /// Reads and parses a URDF file; errors name the file.
    pub fn load(path: &Path) -> Result<RobotModel> {
        let xml = std::fs::read_to_string(path).with_context(|| {
            format!(
                "cannot read the robot URDF {} (set the parameter urdf_path to an existing URDF)",
                path.display()
            )
        })?;
        Self::from_xml(&xml).with_context(|| format!("bad URDF {}", path.display()))
    }

    /// Parses URDF text.
    pub fn from_xml(xml: &str) -> Result<RobotModel> {
        let robot = urdf_rs::read_from_string(xml).map_err(|e| anyhow::anyhow!("{e}"))?;
        let children: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let root_link = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .find(|l| !children.contains(l))
            .context("URDF has no root link")?
            .to_string();
        let joints: Vec<UrdfJoint> = robot
            .joints
            .iter()
            .filter_map(|j| {
                let limited = match j.joint_type {
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => true,
                    urdf_rs::JointType::Continuous => false,
                    _ => return None,
                };
                Some(UrdfJoint { name: j.name.clone(), lower: j.limit.lower, upper: j.limit.upper, limited })
            })
            .collect();
        if joints.is_empty() {
            bail!("URDF has no movable (revolute, continuous or prismatic) joints");
        }
        Ok(RobotModel { urdf_xml: xml.to_string(), robot_name: robot.name, root_link, joints })
    }
}

/// NOT `robot::retarget`: reads a few limb angles off the 22 joint positions (hip/shoulder pitch
/// and roll, knee/elbow flexion, ankle pitch, torso pitch) and assigns them to URDF joints whose
/// names mention the side and the part (`left_knee`, `r_hip_pitch`, ...). Unmatched joints stay
/// at 0; values are clamped to the URDF limits.
pub struct StandInRetargeter {
    joint_names: Vec<String>,
    joints: Vec<UrdfJoint>,
    /// Per URDF joint: which stand-in angle feeds it.
    sources: Vec<Option<Angle>>,
}

/// The stand-in angles the retargeter can compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Angle {
    HipPitch(Side),
    HipRoll(Side),
    Knee(Side),
    AnklePitch(Side),
    ShoulderPitch(Side),
    ShoulderRoll(Side),
    Elbow(Side),
    TorsoPitch,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

fn classify(name: &str) -> Option<Angle> {
    let n = name.to_lowercase();
    let tokens: Vec<&str> = n.split(|c: char| !c.is_alphanumeric()).filter(|t| !t.is_empty()).collect();
    let has = |w: &str| tokens.iter().any(|t| t.contains(w));
    let side = if tokens.iter().any(|t| *t == "l" || t.starts_with("left")) {
        Some(Side::Left)
    } else if tokens.iter().any(|t| *t == "r" || t.starts_with("right")) {
        Some(Side::Right)
    } else {
        None
    };
    let roll = has("roll") || has("abduct");
    let yaw = has("yaw");
    if yaw {
        return None;
    }
    match side {
        Some(s) if has("hip") => Some(if roll { Angle::HipRoll(s) } else { Angle::HipPitch(s) }),
        Some(s) if has("knee") => Some(Angle::Knee(s)),
        Some(s) if has("ankle") && !roll => Some(Angle::AnklePitch(s)),
        Some(s) if has("shoulder") => {
            Some(if roll { Angle::ShoulderRoll(s) } else { Angle::ShoulderPitch(s) })
        }
        Some(s) if has("elbow") => Some(Angle::Elbow(s)),
        None if (has("torso") || has("waist") || has("spine") || has("chest")) && !roll => {
            Some(Angle::TorsoPitch)
        }
        _ => None,
    }
}

impl StandInRetargeter {
    /// For the movable joints of `robot`.
    pub fn new(robot: &RobotModel) -> StandInRetargeter {
        StandInRetargeter {
            joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
            joints: robot.joints.clone(),
            sources: robot.joints.iter().map(|j| classify(&j.name)).collect(),
        }
    }
}

/// The label the node shows for [`StandInRetargeter`].
pub const STAND_IN_RETARGETER: &str = "stand-in retargeting (limb angles by joint name)";

type V3 = Vector3<f64>;

fn signed_angle(from: &V3, to: &V3, axis: &V3) -> f64 {
    let c = from.cross(to).dot(axis);
    c.atan2(from.dot(to))
}

impl Retargeter for StandInRetargeter {
    fn name(&self) -> String {
        STAND_IN_RETARGETER.to_string()
    }
    fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    fn retarget(&self, c: &Candidate) -> Result<RobotMotion> {
        let skel = c.skeleton;
        let (frames, nj, _) = c.joints_m.dim();
        if nj != skel.num_joints() {
            bail!("candidate has {nj} joints, skeleton {} has {}", skel.name, skel.num_joints());
        }
        let j = |name: &str| skel.joint_index(name).with_context(|| format!("skeleton {} has no {name}", skel.name));
        let names = ["left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
            "left_foot", "right_foot", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
            "left_wrist", "right_wrist", "pelvis", "neck"];
        let mut ix = std::collections::HashMap::new();
        for n in names {
            ix.insert(n, j(n)?);
        }
        let [rh, lh, _, _] = skel.face_joints;
        let mut positions = Vec::with_capacity(frames);
        let mut root_t = Vec::with_capacity(frames);
        let mut root_q = Vec::with_capacity(frames);
        for f in 0..frames {
            // Joint position in ROS axes: (x fwd, y left, z up) = (z_h, x_h, y_h).
            let p = |k: usize| V3::new(c.joints_m[[f, k, 2]] as f64, c.joints_m[[f, k, 0]] as f64, c.joints_m[[f, k, 1]] as f64);
            let up = V3::z();
            let across = p(lh) - p(rh); // points left
            let left = V3::new(across.x, across.y, 0.0).try_normalize(1e-9).unwrap_or(V3::y());
            let fwd = left.cross(&up);
            let yaw = fwd.y.atan2(fwd.x);
            let down = -up;
            let angle = |a: Angle| -> f64 {
                let s = |side: Side, l: &'static str, r: &'static str| if side == Side::Left { ix[l] } else { ix[r] };
                match a {
                    Angle::HipPitch(sd) => {
                        let th = p(s(sd, "left_knee", "right_knee")) - p(s(sd, "left_hip", "right_hip"));
                        // Forward swing is a negative pitch (ROS: +y axis rotates x toward -z).
                        -signed_angle(&down, &(th - left * th.dot(&left)), &left)
                    }
                    Angle::HipRoll(sd) => {
                        let th = p(s(sd, "left_knee", "right_knee")) - p(s(sd, "left_hip", "right_hip"));
                        signed_angle(&down, &(th - fwd * th.dot(&fwd)), &fwd)
                    }
                    Angle::Knee(sd) => {
                        let th = p(s(sd, "left_knee", "right_knee")) - p(s(sd, "left_hip", "right_hip"));
                        let sh = p(s(sd, "left_ankle", "right_ankle")) - p(s(sd, "left_knee", "right_knee"));
                        th.angle(&sh)
                    }
                    Angle::AnklePitch(sd) => {
                        let sh = p(s(sd, "left_ankle", "right_ankle")) - p(s(sd, "left_knee", "right_knee"));
                        let ft = p(s(sd, "left_foot", "right_foot")) - p(s(sd, "left_ankle", "right_ankle"));
                        sh.angle(&ft) - std::f64::consts::FRAC_PI_2
                    }
                    Angle::ShoulderPitch(sd) => {
                        let ua = p(s(sd, "left_elbow", "right_elbow")) - p(s(sd, "left_shoulder", "right_shoulder"));
                        -signed_angle(&down, &(ua - left * ua.dot(&left)), &left)
                    }
                    Angle::ShoulderRoll(sd) => {
                        let ua = p(s(sd, "left_elbow", "right_elbow")) - p(s(sd, "left_shoulder", "right_shoulder"));
                        signed_angle(&down, &(ua - fwd * ua.dot(&fwd)), &fwd)
                    }
                    Angle::Elbow(sd) => {
                        let ua = p(s(sd, "left_elbow", "right_elbow")) - p(s(sd, "left_shoulder", "right_shoulder"));
                        let fa = p(s(sd, "left_wrist", "right_wrist")) - p(s(sd, "left_elbow", "right_elbow"));
                        ua.angle(&fa)
                    }
                    Angle::TorsoPitch => {
                        let sp = p(ix["neck"]) - p(ix["pelvis"]);
                        -signed_angle(&up, &(sp - left * sp.dot(&left)), &left)
                    }
                }
            };
            let row: Vec<f64> = self
                .joints
                .iter()
                .zip(&self.sources)
                .map(|(uj, src)| {
                    let v = src.map(angle).unwrap_or(0.0);
                    let v = if v.is_finite() { v } else { 0.0 };
                    if uj.limited && uj.upper > uj.lower { v.clamp(uj.lower, uj.upper) } else { v }
                })
                .collect();
            positions.push(row);
            let pel = p(ix["pelvis"]);
            root_t.push([pel.x, pel.y, pel.z]);
            root_q.push([0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()]);
        }
        Ok(RobotMotion {
            joint_names: self.joint_names.clone(),
            positions,
            root_translation_m: root_t,
            root_rotation_xyzw: root_q,
        })
    }
}

// ------------------------------------------------------------------------------------------------
// Stand-in checker

/// Foot-contact height, metres (the paper's / `eval::physical` threshold).
pub const CONTACT_HEIGHT_M: f32 = 0.05;
/// Foot speed above which a contact foot skates, m/s.
pub const SKATE_SPEED_M_S: f32 = 0.5;
/// Feet closer than this clip, metres.
pub const CLIP_DISTANCE_M: f32 = 0.05;

/// NOT `physics::GroundScene::check`: the four metrics from joint heights and foot speeds on the
/// skeleton (no rapier scene, so `rapier_checked` is false). Reward = -(skate + float/0.05 +
/// penetrate/0.05 + clip/0.05), i.e. each term in units of its paper threshold.
#[derive(Debug, Clone, Default)]
pub struct StandInChecker;

/// The label the node shows for [`StandInChecker`].
pub const STAND_IN_CHECKER: &str = "stand-in checker (joint heights and speeds, no rapier scene)";

impl MotionChecker for StandInChecker {
    fn name(&self) -> String {
        STAND_IN_CHECKER.to_string()
    }

    fn check(&self, c: &Candidate, _robot: &RobotMotion) -> Result<CheckReport> {
        let (frames, nj, _) = c.joints_m.dim();
        let feet = c.skeleton.feet();
        let y = |f: usize, j: usize| c.joints_m[[f, j, 1]];
        let (mut contact, mut skating) = (0usize, 0usize);
        let (mut float_sum, mut pen_sum, mut clip_sum) = (0f32, 0f32, 0f32);
        for f in 0..frames {
            let lowest_foot = feet.iter().map(|&j| y(f, j)).fold(f32::INFINITY, f32::min);
            if lowest_foot > CONTACT_HEIGHT_M {
                float_sum += lowest_foot - CONTACT_HEIGHT_M;
            }
            let lowest = (0..nj).map(|j| y(f, j)).fold(f32::INFINITY, f32::min);
            pen_sum += (-lowest).max(0.0);
            let d = (0..3)
                .map(|k| c.joints_m[[f, feet[0], k]] - c.joints_m[[f, feet[2], k]])
                .map(|v| v * v)
                .sum::<f32>()
                .sqrt();
            clip_sum += (CLIP_DISTANCE_M - d).max(0.0);
            if f + 1 < frames {
                for &j in &feet {
                    if y(f, j) < CONTACT_HEIGHT_M && y(f + 1, j) < CONTACT_HEIGHT_M {
                        contact += 1;
                        let dx = c.joints_m[[f + 1, j, 0]] - c.joints_m[[f, j, 0]];
                        let dz = c.joints_m[[f + 1, j, 2]] - c.joints_m[[f, j, 2]];
                        if (dx * dx + dz * dz).sqrt() * c.fps > SKATE_SPEED_M_S {
                            skating += 1;
                        }
                    }
                }
            }
        }
        let n = frames.max(1) as f32;
        let skate_ratio = if contact == 0 { 0.0 } else { skating as f32 / contact as f32 };
        let (float_m, penetrate_m, clip_m) = (float_sum / n, pen_sum / n, clip_sum / n);
        let reward = -(skate_ratio + (float_m + penetrate_m + clip_m) / CONTACT_HEIGHT_M);
        Ok(CheckReport { skate_ratio, float_m, penetrate_m, clip_m, reward, ..Default::default() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const TINY_URDF: &str = r#"<robot name="tiny">
      <link name="base"/><link name="lthigh"/><link name="lshin"/><link name="rthigh"/>
      <joint name="left_hip_pitch" type="revolute"><parent link="base"/><child link="lthigh"/>
        <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
      <joint name="left_knee" type="revolute"><parent link="lthigh"/><child link="lshin"/>
        <axis xyz="0 1 0"/><limit lower="0" upper="2.5" effort="1" velocity="1"/></joint>
      <joint name="right_hip_pitch" type="continuous"><parent link="base"/><child link="rthigh"/>
        <axis xyz="0 1 0"/></joint>
    </robot>"#;

    fn goal(text: &str, d: f32) -> Goal {
        Goal { goal_id: "g".into(), text: text.into(), duration_s: d, seed: 1, num_candidates: 1, guidance: 2.5 }
    }

    #[test]
    fn stand_in_walk_is_deterministic_grounded_and_moves_forward() {
        let mut g = StandInGenerator::default();
        let a = g.generate(&goal("a person walks forward", 4.0), 0).unwrap();
        let b = g.generate(&goal("a person walks forward", 4.0), 0).unwrap();
        assert_eq!(a.joints_m, b.joints_m);
        assert_eq!(a.joints_m.dim(), (80, 22, 3));
        let c = g.generate(&goal("a person walks forward", 4.0), 1).unwrap();
        assert_ne!(a.joints_m, c.joints_m, "attempt must change the motion");
        // Pelvis moves forward (+z) by a plausible walking distance.
        let dz = a.joints_m[[79, 0, 2]] - a.joints_m[[0, 0, 2]];
        assert!(dz > 1.0 && dz < 8.0, "walked {dz} m");
        let back = g.generate(&goal("walk backward", 4.0), 0).unwrap();
        assert!(back.joints_m[[79, 0, 2]] - back.joints_m[[0, 0, 2]] < -1.0);
        let r = StandInChecker.check(&a, &dummy_robot()).unwrap();
        assert!(r.penetrate_m < 1e-6 && r.float_m < 1e-6, "{r:?}");
        assert!(r.skate_ratio < 0.2, "{r:?}");
    }

    fn dummy_robot() -> RobotMotion {
        RobotMotion { joint_names: vec![], positions: vec![], root_translation_m: vec![], root_rotation_xyzw: vec![] }
    }

    #[test]
    fn checker_sees_floating_and_penetration() {
        let mut a = StandInGenerator::default().generate(&goal("walk", 2.0), 0).unwrap();
        a.joints_m.index_axis_mut(ndarray::Axis(2), 1).mapv_inplace(|v| v + 0.3);
        let r = StandInChecker.check(&a, &dummy_robot()).unwrap();
        assert!((r.float_m - 0.25).abs() < 1e-3, "{r:?}");
        a.joints_m.index_axis_mut(ndarray::Axis(2), 1).mapv_inplace(|v| v - 0.5);
        let r2 = StandInChecker.check(&a, &dummy_robot()).unwrap();
        assert!(r2.penetrate_m > 0.15 && r2.reward < r.reward.min(0.0) + 1.0);
    }

    #[test]
    fn retargets_by_name_within_limits() {
        let robot = RobotModel::from_xml(TINY_URDF).unwrap();
        assert_eq!(robot.root_link, "base");
        assert_eq!(robot.joints.len(), 3);
        let rt = StandInRetargeter::new(&robot);
        let c = StandInGenerator::default().generate(&goal("walk", 3.0), 0).unwrap();
        let m = rt.retarget(&c).unwrap();
        assert_eq!(m.positions.len(), 60);
        let knee: Vec<f64> = m.positions.iter().map(|r| r[1]).collect();
        assert!(knee.iter().all(|&k| (0.0..=2.5).contains(&k)));
        assert!(knee.iter().cloned().fold(0.0, f64::max) > 0.3, "knee never bends: {knee:?}");
        let hip: Vec<f64> = m.positions.iter().map(|r| r[0]).collect();
        let (lo, hi) = hip.iter().fold((9.0f64, -9.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo > 0.4, "hip swing {lo}..{hi}");
        assert!(m.positions.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn classify_names() {
        assert_eq!(classify("l_hip_pitch"), Some(Angle::HipPitch(Side::Left)));
        assert_eq!(classify("right_knee_joint"), Some(Angle::Knee(Side::Right)));
        assert_eq!(classify("LeftShoulderRoll"), Some(Angle::ShoulderRoll(Side::Left)));
        assert_eq!(classify("torso_joint"), Some(Angle::TorsoPitch));
        assert_eq!(classify("left_hip_yaw"), None);
    }
}
