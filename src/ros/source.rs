//! The seams between the ROS plumbing and the motion stack: where motions come from
//! ([`MotionSource`]), how they become robot joint angles ([`Retargeter`]) and how they are judged
//! ([`MotionChecker`]). The node only talks to these traits.
//!
//! Retargeting is `crate::robot::retarget` on the humanoid URDF ([`UrdfRetargeter`]); the check
//! is the rapier ground scene (`crate::physics::GroundScene`) plus the four joint metrics of
//! `crate::eval::physical` ([`RapierChecker`]). Motions come from the MDM checkpoint
//! (`crate::ros::mdm::MdmSource`) or, when no model is configured, from the clearly labelled
//! [`StandInGenerator`] (a procedural walk, no model), which says so in its `name()`: the node
//! puts that in logs, diagnostics and every result.
use crate::eval::physical::{physical_metrics, CONTACT_HEIGHT_M};
use crate::motion::skeleton::{Skeleton, T2M};
use crate::physics::{GroundParams, GroundScene};
use crate::robot::{retarget, Humanoid};
use anyhow::{bail, Context, Result};
use nalgebra::{Rotation3, Vector3};
use ndarray::Array3;
use std::path::Path;
use std::sync::Arc;

/// Frames per second of every motion the node publishes (HumanML3D's rate).
pub const FPS: f32 = crate::motion::skeleton::T2M_FPS;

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

/// A motion on the robot: `crate::robot::retarget`'s trajectory (REP 103 root pose, URDF joint
/// values and FK link positions per frame).
pub type RobotMotion = crate::robot::Trajectory;

/// The physics verdict on one candidate (see `reindiffuse_msgs/PhysicsReport`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckReport {
    /// `eval::physical` on the generated joints: skating ratio, and the float, penetrate and
    /// clip sums over frames (metres), as the paper (Table 1) defines them.
    pub skate_ratio: f32,
    pub float_m: f32,
    pub penetrate_m: f32,
    pub clip_m: f32,
    /// Frames checked (the gate compares the sums per frame).
    pub frames: u32,
    pub rapier_checked: bool,
    pub rapier_penetrating_frames: u32,
    pub rapier_max_penetration_m: f32,
    pub rapier_self_collision_frames: u32,
    /// Higher is better; picks the best candidate.
    pub reward: f32,
}

impl CheckReport {
    /// The `reindiffuse_msgs/PhysicsReport` of this verdict: the one conversion between the two.
    pub fn to_msg(&self, passed: bool, checker: String) -> super::msgs::PhysicsReport {
        super::msgs::PhysicsReport {
            skate_ratio: self.skate_ratio,
            float_m: self.float_m,
            penetrate_m: self.penetrate_m,
            clip_m: self.clip_m,
            rapier_checked: self.rapier_checked,
            rapier_penetrating_frames: self.rapier_penetrating_frames,
            rapier_max_penetration_m: self.rapier_max_penetration_m,
            rapier_self_collision_frames: self.rapier_self_collision_frames,
            passed,
            reward: self.reward,
            checker,
        }
    }
}

/// Thresholds of the physics gate, from the node parameters `gate.*`. The float, penetrate and
/// clip thresholds are per frame (the metric's sum over frames / frames), so one gate fits every
/// duration.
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
        let n = r.frames.max(1) as f32;
        r.skate_ratio <= self.max_skate_ratio
            && r.float_m / n <= self.max_float_m
            && r.penetrate_m / n <= self.max_penetrate_m
            && r.clip_m / n <= self.max_clip_m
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
    /// `count` candidates for one goal. A source that can sample them side by side (one batch:
    /// about the cost of one on a GPU or a many-core CPU) overrides this; the default generates
    /// attempts `0..count` one after another.
    fn generate_batch(&mut self, goal: &Goal, count: u32) -> Vec<Result<Candidate>> {
        (0..count)
            .map(|attempt| self.generate(goal, attempt))
            .collect()
    }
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
    fn check(&mut self, candidate: &Candidate, robot: &RobotMotion) -> Result<CheckReport>;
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

/// Stand-in foot pitch, toes down: lifts the ankle ~5 cm above the toe joint, as in HumanML3D.
const TOE_DOWN_RAD: f32 = 0.45;
/// Stand-in arm abduction: keeps the forearms clear of the pelvis.
const ARM_ABDUCTION_RAD: f32 = 0.3;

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
    let has = |w: &str| {
        t.split(|c: char| !c.is_alphanumeric())
            .any(|x| x.starts_with(w))
    };
    if has("stand") || has("idle") || has("wave") || has("still") {
        Gait {
            freq_hz: 0.5,
            hip_amp_rad: 0.0,
            knee_amp_rad: 0.0,
            arm_amp_rad: 0.15,
            direction: 0.0,
        }
    } else if has("run") || has("jog") || has("sprint") {
        Gait {
            freq_hz: 1.4,
            hip_amp_rad: 0.6,
            knee_amp_rad: 1.4,
            arm_amp_rad: 0.7,
            direction: 1.0,
        }
    } else {
        let direction = if has("backward") || has("back") {
            -1.0
        } else {
            1.0
        };
        Gait {
            freq_hz: 0.9,
            hip_amp_rad: 0.4,
            knee_amp_rad: 1.0,
            arm_amp_rad: 0.35,
            direction,
        }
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
        let (lh, rh, lk, rk) = (
            idx("left_hip"),
            idx("right_hip"),
            idx("left_knee"),
            idx("right_knee"),
        );
        let (la, ra) = (idx("left_ankle"), idx("right_ankle"));
        let (ls, rs, le, re) = (
            idx("left_shoulder"),
            idx("right_shoulder"),
            idx("left_elbow"),
            idx("right_elbow"),
        );
        let feet = skel.feet();

        let mut local_frames = Vec::with_capacity(frames);
        let mut left_stance = Vec::with_capacity(frames);
        for f in 0..frames {
            let t = f as f32 / FPS;
            let ph = 2.0 * std::f32::consts::PI * g.freq_hz * t + phase0;
            let mut local = vec![Rotation3::identity(); skel.num_joints()];
            // Hip pitch about +x: negative swings the leg forward (+z). Legs in anti-phase.
            let dir = if g.direction == 0.0 { 1.0 } else { g.direction };
            let (hip_l, hip_r) = (
                -dir * g.hip_amp_rad * ph.sin(),
                dir * g.hip_amp_rad * ph.sin(),
            );
            // Knees flex (shank backwards, +x rotation) during each leg's swing half.
            // A full bump (cube root) so the swing foot leaves the contact band early.
            let (knee_l, knee_r) = (
                g.knee_amp_rad * ph.cos().max(0.0).cbrt(),
                g.knee_amp_rad * (-ph.cos()).max(0.0).cbrt(),
            );
            let rx = |a: f32| Rotation3::from_axis_angle(&Vector3::x_axis(), a);
            local[lh] = rx(hip_l);
            local[rh] = rx(hip_r);
            local[lk] = rx(knee_l);
            local[rk] = rx(knee_r);
            // Ankles keep the feet at a constant pitch (toes down, heel up, as HumanML3D feet sit:
            // the robot's sole then rests on the ground), so the toes clear the ground in swing.
            local[la] = rx(TOE_DOWN_RAD - (hip_l + knee_l));
            local[ra] = rx(TOE_DOWN_RAD - (hip_r + knee_r));
            // Arms swing opposite to the legs, held slightly away from the hips; elbows slightly
            // bent. Arms hang down (-y).
            let rz = |a: f32| Rotation3::from_axis_angle(&Vector3::z_axis(), a);
            local[ls] = rz(ARM_ABDUCTION_RAD) * rx(dir * g.arm_amp_rad * ph.sin());
            local[rs] = rz(-ARM_ABDUCTION_RAD) * rx(-dir * g.arm_amp_rad * ph.sin());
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
            bail!(
                "stand-in generator produced non-finite joints for {:?}",
                goal.text
            );
        }
        Ok(Candidate {
            joints_m: joints,
            skeleton: skel,
            fps: FPS,
        })
    }
}

// ------------------------------------------------------------------------------------------------
// The robot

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
                Some(UrdfJoint {
                    name: j.name.clone(),
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                    limited,
                })
            })
            .collect();
        if joints.is_empty() {
            bail!("URDF has no movable (revolute, continuous or prismatic) joints");
        }
        Ok(RobotModel {
            urdf_xml: xml.to_string(),
            robot_name: robot.name,
            root_link,
            joints,
        })
    }
}

/// `crate::robot::retarget` onto the humanoid URDF (`urdf/humanoid.urdf`, the t2m skeleton's
/// robot): analytic joint-by-joint fit, limits respected, FK-checked.
pub struct UrdfRetargeter {
    humanoid: Arc<Humanoid>,
}

impl UrdfRetargeter {
    /// For `humanoid` (shared with the [`RapierChecker`]).
    pub fn new(humanoid: Arc<Humanoid>) -> Self {
        UrdfRetargeter { humanoid }
    }
}

impl Retargeter for UrdfRetargeter {
    fn name(&self) -> String {
        format!(
            "robot::retarget onto {} ({} joints)",
            self.humanoid.name,
            self.humanoid.num_dofs()
        )
    }
    fn joint_names(&self) -> &[String] {
        &self.humanoid.joint_names
    }
    fn retarget(&self, c: &Candidate) -> Result<RobotMotion> {
        if c.skeleton.name != self.humanoid.skeleton.name {
            bail!(
                "candidate is on the {} skeleton, the robot on {}",
                c.skeleton.name,
                self.humanoid.skeleton.name
            );
        }
        retarget(&self.humanoid, c.joints_m.view(), c.fps as f64)
    }
}

/// The physics check: the rapier ground scene (`crate::physics::GroundScene::check`: ground
/// penetration of every robot link, limb self-intersection) on the retargeted robot, plus the
/// paper's four joint metrics (`crate::eval::physical::physical_metrics`) on the generated
/// skeleton motion.
///
/// Reward (higher is better, 0 for a clean motion): `-(skate_ratio + (float + penetrate + clip)
/// / (frames * CONTACT_HEIGHT_M) + (rapier penetrating frames + self-intersection frames) /
/// frames)`: each joint metric per frame in units of the paper's 5 cm threshold, the rapier
/// findings as the fraction of frames with a violation.
pub struct RapierChecker {
    humanoid: Arc<Humanoid>,
    scene: GroundScene,
}

impl RapierChecker {
    /// A flat ground at height 0 (`GroundParams::default()`).
    pub fn new(humanoid: Arc<Humanoid>) -> Self {
        RapierChecker {
            humanoid,
            scene: GroundScene::new(GroundParams::default()),
        }
    }
}

impl MotionChecker for RapierChecker {
    fn name(&self) -> String {
        "rapier ground scene + eval::physical joint metrics".to_string()
    }

    fn check(&mut self, c: &Candidate, robot: &RobotMotion) -> Result<CheckReport> {
        let m = physical_metrics(c.joints_m.view(), c.skeleton);
        let rapier = self.scene.check(&self.humanoid, robot)?;
        let frames = rapier.frames.max(1);
        let n = frames as f64;
        let reward = -(m.skate_ratio
            + (m.float_m + m.penetrate_m + m.clip_m) / (n * CONTACT_HEIGHT_M)
            + (rapier.ground_penetration_frames + rapier.self_intersection_frames) as f64 / n);
        Ok(CheckReport {
            skate_ratio: m.skate_ratio as f32,
            float_m: m.float_m as f32,
            penetrate_m: m.penetrate_m as f32,
            clip_m: m.clip_m as f32,
            frames: frames as u32,
            rapier_checked: true,
            rapier_penetrating_frames: rapier.ground_penetration_frames as u32,
            rapier_max_penetration_m: rapier.ground_penetration_max_m,
            rapier_self_collision_frames: rapier.self_intersection_frames as u32,
            reward: reward as f32,
        })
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
        Goal {
            goal_id: "g".into(),
            text: text.into(),
            duration_s: d,
            seed: 1,
            num_candidates: 1,
            guidance: 2.5,
        }
    }

    /// The committed humanoid (`urdf/humanoid.urdf`).
    pub(crate) fn humanoid() -> Arc<Humanoid> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(crate::robot::URDF_PATH);
        Arc::new(Humanoid::load(path).expect("urdf/humanoid.urdf"))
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
    }

    #[test]
    fn real_retarget_and_rapier_check_of_the_stand_in_walk() {
        let h = humanoid();
        let rt = UrdfRetargeter::new(h.clone());
        let mut ck = RapierChecker::new(h.clone());
        let a = StandInGenerator::default()
            .generate(&goal("a person walks forward", 4.0), 0)
            .unwrap();
        let m = rt.retarget(&a).unwrap();
        assert_eq!(m.frames.len(), 80);
        assert_eq!(m.joint_names, h.joint_names);
        assert_eq!(rt.joint_names(), h.joint_names.as_slice());
        assert!(m
            .frames
            .iter()
            .all(|f| f.positions.iter().all(|v| v.is_finite())));
        let r = ck.check(&a, &m).unwrap();
        // The same metrics as eval::physical, not a copy.
        let pm = physical_metrics(a.joints_m.view(), &T2M);
        assert_eq!(
            (r.skate_ratio, r.float_m),
            (pm.skate_ratio as f32, pm.float_m as f32)
        );
        assert!(r.penetrate_m < 1e-6 && r.float_m < 1e-6, "{r:?}");
        assert!(r.skate_ratio < 0.2, "{r:?}");
        // The robot's soles rest on the ground and the arms clear the body.
        assert!(
            r.rapier_max_penetration_m < 0.01 && r.rapier_self_collision_frames == 0,
            "{r:?}"
        );

        // Lifted 30 cm: every frame floats; sunk 50 cm: rapier sees the robot in the ground.
        let mut up = a.clone();
        up.joints_m
            .index_axis_mut(ndarray::Axis(2), 1)
            .mapv_inplace(|v| v + 0.3);
        let ru = ck.check(&up, &rt.retarget(&up).unwrap()).unwrap();
        assert!((ru.float_m / 80.0 - 0.3).abs() < 0.01, "{ru:?}");
        assert!(ru.reward < r.reward - 4.0, "{ru:?} vs {r:?}");
        let mut down = a.clone();
        down.joints_m
            .index_axis_mut(ndarray::Axis(2), 1)
            .mapv_inplace(|v| v - 0.5);
        let rd = ck.check(&down, &rt.retarget(&down).unwrap()).unwrap();
        assert!(rd.penetrate_m / 80.0 > 0.45, "{rd:?}");
        assert_eq!(rd.rapier_penetrating_frames, 80, "{rd:?}");
        assert!(rd.rapier_max_penetration_m > 0.4, "{rd:?}");
        let gate = Gate {
            max_skate_ratio: 0.2,
            max_float_m: 0.05,
            max_penetrate_m: 0.05,
            max_clip_m: 0.02,
            max_rapier_penetration_m: 0.05,
        };
        assert!(!gate.passes(&ru) && !gate.passes(&rd));
    }

    #[test]
    fn urdf_model_lists_movable_joints() {
        let robot = RobotModel::from_xml(TINY_URDF).unwrap();
        assert_eq!(robot.root_link, "base");
        assert_eq!(robot.joints.len(), 3);
        assert!(!robot.joints[2].limited);
    }
}
