//! Joint maps: which robot link follows which HumanML3D t2m joint, with IK weights. One YAML file
//! per robot (e.g. `urdf/g1.yaml`) makes any humanoid URDF a retargeting target without code:
//!
//! ```yaml
//! urdf: example-robot-data:robots/g1_description/urdf/g1_29dof_rev_1_0.urdf  # or relative path
//! root_link: pelvis                 # the floating base (the URDF's root link)
//! bodies:                           # t2m joint -> robot link and IK weights
//!   pelvis:     {link: pelvis, position: 1.0, orientation: 1.0}
//!   left_knee:  {link: left_knee_link, position: 1.0}
//!   left_ankle: {link: left_ankle_roll_link, position: 1.0, orientation: 0.5}
//! feet: {left: left_ankle_roll_link, right: right_ankle_roll_link}
//! ```
//!
//! `feet` may name frames without collision geometry, such as the sole frames of ROS humanoids
//! (TALOS's `left_sole_link`, fixed under `leg_left_6_link`: `urdf/talos_soles.yaml`): the foot's
//! geometry is then that of the link the frame is rigidly fixed to ([`foot_geometry_link`]), and
//! the frame stays the sole ([`JointMap::soles`]). The geometry's link must be a mapped body.
//!
//! Optional keys and their defaults:
//! - per body: `position` 1.0, `orientation` 0.0 (off), `offset_m` `[0, 0, 0]` (the point of the
//!   link, in its frame, that follows the joint), `scale`: the length ratio of the segment from
//!   the nearest mapped ancestor (default: the robot's segment at its zero pose over the human
//!   segment's median length in the motion, so every target is at the robot's own limb lengths,
//!   along the human's limbs),
//!   `segment`: `limb` (that) or `rigid` (the robot's rest offset from the parent, turned with
//!   the parent's human frame; default for hips under the pelvis and shoulders under the chest);
//! - `scale`: human -> robot ratio of the pelvis's horizontal travel; default: the robot's thigh
//!   and shank (mapped `left_hip` -> `left_knee` -> `left_ankle` links at the zero pose) over
//!   HumanML3D's, so strides shrink with the legs and planted feet stay planted;
//! - `height_scale`: ratio of the pelvis height; default: the robot's standing pelvis height
//!   over HumanML3D's, so the scaled legs reach the ground;
//! - `locked_joints`: `{urdf_joint: value}` held fixed (e.g. wrists a controller does not drive);
//! - `posture`: weight pulling every joint towards the previous frame's value (default 1e-4);
//! - `rest_posture`: weight pulling every joint towards the zero pose (default 3e-3): position
//!   targets leave e.g. a shoulder's twist free, and without this pull it drifts into flipped
//!   solutions (pitch -pi with roll and yaw compensating) that later frames cannot leave;
//! - `stance: {position: 100, horizontal: 10, orientation: 10}`: weights of a planted foot's
//!   6-D task on its link (`position`: the height that puts the sole on the ground,
//!   `horizontal`: the position held over the stance, `orientation`: sole flat, yaw from the
//!   human heel-toe line; see `ik`); `{position: 0, orientation: 0}` turns flat stance feet off;
//! - `soft_limits: {fraction: 0.9, weight: 1.0}`: a quadratic cost on the part of a joint
//!   beyond the middle `fraction` of its range (BeyondMimic's soft joint limits use 0.9), on top
//!   of the hard limits, so that joints leave their stops when the targets allow.
//!
//! Unknown keys, t2m joints or links are errors that name them.

use anyhow::{bail, Context, Result};
use nalgebra::Point3;
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use super::assets::{self, EXAMPLE_ROBOT_DATA_PREFIX};
use super::model::Robot;
use crate::motion::skeleton::{Skeleton, T2M};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    urdf: String,
    root_link: String,
    bodies: BTreeMap<String, BodyFile>,
    feet: FeetFile,
    #[serde(default)]
    scale: Option<f64>,
    #[serde(default)]
    height_scale: Option<f64>,
    #[serde(default)]
    locked_joints: BTreeMap<String, f64>,
    #[serde(default)]
    posture: Option<f64>,
    #[serde(default)]
    rest_posture: Option<f64>,
    #[serde(default)]
    stance: Option<StanceFile>,
    #[serde(default)]
    soft_limits: Option<SoftLimitsFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StanceFile {
    #[serde(default = "default_stance_position")]
    position: f64,
    #[serde(default = "default_stance_orientation")]
    orientation: f64,
    #[serde(default = "default_stance_horizontal")]
    horizontal: f64,
    #[serde(default = "default_stance_yaw")]
    yaw: f64,
}

fn default_stance_yaw() -> f64 {
    DEFAULT_STANCE_YAW_WEIGHT
}

fn default_stance_horizontal() -> f64 {
    DEFAULT_STANCE_HORIZONTAL_WEIGHT
}

fn default_stance_position() -> f64 {
    DEFAULT_STANCE_POSITION_WEIGHT
}

fn default_stance_orientation() -> f64 {
    DEFAULT_STANCE_ORIENTATION_WEIGHT
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SoftLimitsFile {
    #[serde(default = "default_soft_fraction")]
    fraction: f64,
    #[serde(default = "default_soft_weight")]
    weight: f64,
}

fn default_soft_fraction() -> f64 {
    DEFAULT_SOFT_LIMIT_FRACTION
}

fn default_soft_weight() -> f64 {
    DEFAULT_SOFT_LIMIT_WEIGHT
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyFile {
    link: String,
    #[serde(default = "one")]
    position: f64,
    #[serde(default)]
    orientation: f64,
    #[serde(default)]
    offset_m: [f64; 3],
    #[serde(default)]
    scale: Option<f64>,
    #[serde(default)]
    segment: Option<Segment>,
}

/// How a body's target follows the human segment from its mapped parent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Segment {
    /// Along the human segment's direction, at the robot's segment length (limbs).
    Limb,
    /// Fixed in the parent's human frame at the robot's own rest offset: for points the human
    /// carries rigidly (hips in the pelvis, shoulders in the chest), whose rest directions differ
    /// between a robot and HumanML3D.
    Rigid,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FeetFile {
    left: String,
    right: String,
}

/// Default weight of the posture term (see the module docs).
pub const DEFAULT_POSTURE_WEIGHT: f64 = 1e-4;
/// Default weight of the rest-posture term (see the module docs).
pub const DEFAULT_REST_WEIGHT: f64 = 3e-3;
/// Default weight of a planted foot's position task (metres; the bodies' weights are ~1).
pub const DEFAULT_STANCE_POSITION_WEIGHT: f64 = 100.0;
/// Default weight of a planted foot's horizontal position (held over the stance): below the
/// vertical one, so that a stance the human's feet leave out of the robot's reach lets a foot
/// slide a little rather than pull the pelvis off its target.
pub const DEFAULT_STANCE_HORIZONTAL_WEIGHT: f64 = 10.0;
/// Default weight of a planted foot's orientation task (radians).
pub const DEFAULT_STANCE_ORIENTATION_WEIGHT: f64 = 10.0;
/// Default weight of a planted foot's yaw (its turn about the vertical) relative to its tilt:
/// held like the tilt. The sole must lie flat, but the human heel-toe line the yaw comes from
/// is an estimate; a map whose ankle cannot follow a knee beside the foot's line lowers it
/// (`urdf/g1.yaml`: 0.03).
pub const DEFAULT_STANCE_YAW_WEIGHT: f64 = 1.0;
/// Default fraction of a joint's range outside which the soft limit cost starts.
pub const DEFAULT_SOFT_LIMIT_FRACTION: f64 = 0.9;
/// Default weight of the soft limit cost (radians beyond the soft range, squared).
pub const DEFAULT_SOFT_LIMIT_WEIGHT: f64 = 100.0;

/// t2m joints whose orientation can be read off joint positions (see `ik::human_frame`).
pub const ORIENTABLE_JOINTS: [&str; 10] = [
    "pelvis",
    "spine1",
    "spine2",
    "spine3",
    "neck",
    "head",
    "left_ankle",
    "right_ankle",
    "left_foot",
    "right_foot",
];

/// One mapped body.
#[derive(Debug, Clone)]
pub struct MappedBody {
    /// t2m joint index.
    pub joint: usize,
    /// Robot link index.
    pub link: usize,
    /// Weight of the position residual (metres).
    pub position_weight: f64,
    /// Weight of the orientation residual (radians); 0 = position only.
    pub orientation_weight: f64,
    /// Point of the link (its frame, metres) that follows the joint.
    pub offset_m: Vector3<f64>,
    /// The nearest mapped t2m ancestor (index into [`JointMap::bodies`]); `None` for the pelvis.
    pub parent: Option<usize>,
    /// Human -> robot length ratio of the segment from `parent` to this body ([`Segment::Limb`]).
    pub scale: f64,
    /// Whether `scale` is measured on each motion (the map gave none): the robot's length over
    /// the human segment's median length in that motion.
    pub scale_from_data: bool,
    /// How the target follows the segment from `parent`.
    pub segment: Segment,
    /// Robot rest offset from `parent`'s point, world axes, metres ([`Segment::Rigid`]).
    pub rest_offset_m: Vector3<f64>,
}

/// A robot with its joint map, resolved and checked against the URDF.
#[derive(Debug, Clone)]
pub struct JointMap {
    /// The robot (URDF loaded, meshes as convex hulls).
    pub robot: Robot,
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// The mapped bodies, in t2m joint order.
    pub bodies: Vec<MappedBody>,
    /// Foot links `[left, right]` carrying the feet's collision geometry (ground contact, sole
    /// height): the map's `feet` frames, or for a frame without geometry (a sole frame) the first
    /// link up its fixed joints that has some ([`foot_geometry_link`]). Poses of these links place
    /// that geometry.
    pub feet: [usize; 2],
    /// The map's `feet` frames `[left, right]` as named (e.g. TALOS's `left_sole_link`): the
    /// soles' origin and orientation. Equal to [`Self::feet`] when the named link has geometry.
    pub soles: [usize; 2],
    /// Human -> robot ratio of the pelvis's horizontal travel.
    pub scale: f64,
    /// Human -> robot ratio of the pelvis height.
    pub height_scale: f64,
    /// Configuration indices held fixed, with their values.
    pub locked: Vec<(usize, f64)>,
    /// Weight of the posture (temporal smoothness) term.
    pub posture_weight: f64,
    /// Weight of the pull towards the rest configuration.
    pub rest_weight: f64,
    /// Weight of a planted foot's position task (0: no flat stance feet).
    pub stance_position_weight: f64,
    /// Weight of a planted foot's orientation task.
    pub stance_orientation_weight: f64,
    /// Weight of a planted foot's horizontal position (the vertical one is
    /// `stance_position_weight`).
    pub stance_horizontal_weight: f64,
    /// Weight of a planted foot's yaw relative to its tilt ([`DEFAULT_STANCE_YAW_WEIGHT`]).
    pub stance_yaw_weight: f64,
    /// The middle fraction of each joint's range inside which the soft limit cost is 0.
    pub soft_limit_fraction: f64,
    /// Weight of the soft limit cost.
    pub soft_limit_weight: f64,
    /// The skeleton whose joints are mapped.
    pub skeleton: &'static Skeleton,
}

impl JointMap {
    /// Loads a map file, its URDF (relative to the file or from example-robot-data) and meshes.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading joint map {}", path.display()))?;
        Self::from_yaml(&text, path.parent().unwrap_or(Path::new(".")))
            .with_context(|| format!("joint map {}", path.display()))
    }

    /// Parses a map; a relative `urdf:` is taken from `dir`.
    pub fn from_yaml(text: &str, dir: &Path) -> Result<Self> {
        let f: MapFile = serde_yaml_ng::from_str(text).context("parsing the YAML")?;
        let mut packages = HashMap::new();
        let urdf_path = match f.urdf.strip_prefix(EXAMPLE_ROBOT_DATA_PREFIX) {
            Some(rel) => {
                let share = assets::example_robot_data()?;
                packages.insert("example-robot-data".to_string(), share.clone());
                share.join(rel)
            }
            None => dir.join(&f.urdf),
        };
        let robot = Robot::load(&urdf_path, packages)?;
        let skeleton = &T2M;
        let link = |name: &str| robot.link_index(name);
        check_names(&f, &robot, skeleton)?;
        let (soles, feet) = feet_links(&f, &robot)?;
        let locked = locked_joints(&f, &robot)?;
        check_bodies(&f)?;
        let resolved: Vec<(usize, usize, &BodyFile)> = f
            .bodies
            .iter()
            .map(|(name, b)| {
                (
                    skeleton.joint_index(name).unwrap(),
                    link(&b.link).unwrap(),
                    b,
                )
            })
            .collect();
        let mut map = JointMap {
            urdf_path,
            bodies: vec![],
            feet,
            soles,
            scale: 1.0,
            height_scale: 1.0,
            locked,
            posture_weight: f.posture.unwrap_or(DEFAULT_POSTURE_WEIGHT),
            rest_weight: f.rest_posture.unwrap_or(DEFAULT_REST_WEIGHT),
            stance_position_weight: f
                .stance
                .as_ref()
                .map_or(DEFAULT_STANCE_POSITION_WEIGHT, |s| s.position),
            stance_orientation_weight: f
                .stance
                .as_ref()
                .map_or(DEFAULT_STANCE_ORIENTATION_WEIGHT, |s| s.orientation),
            stance_horizontal_weight: f
                .stance
                .as_ref()
                .map_or(DEFAULT_STANCE_HORIZONTAL_WEIGHT, |s| s.horizontal),
            stance_yaw_weight: f
                .stance
                .as_ref()
                .map_or(DEFAULT_STANCE_YAW_WEIGHT, |s| s.yaw),
            soft_limit_fraction: f
                .soft_limits
                .as_ref()
                .map_or(DEFAULT_SOFT_LIMIT_FRACTION, |s| s.fraction),
            soft_limit_weight: f
                .soft_limits
                .as_ref()
                .map_or(DEFAULT_SOFT_LIMIT_WEIGHT, |s| s.weight),
            skeleton,
            robot,
        };
        let positive = |key: &str, v: f64| -> Result<f64> {
            if v > 0.0 && v.is_finite() {
                Ok(v)
            } else {
                bail!("{key} must be positive, got {v}")
            }
        };
        map.check_weights()?;
        map.height_scale = match f.height_scale {
            Some(s) => positive("height_scale", s)?,
            None => map.standing_height_ratio(),
        };
        map.scale = match f.scale {
            Some(s) => positive("scale", s)?,
            None => map.leg_length_ratio(&f.bodies).unwrap_or(map.height_scale),
        };
        let mut bodies: Vec<MappedBody> = resolved
            .into_iter()
            .map(|(joint, link, b)| MappedBody {
                joint,
                link,
                position_weight: b.position,
                orientation_weight: b.orientation,
                offset_m: Vector3::from(b.offset_m),
                parent: None,
                scale: b.scale.unwrap_or(f64::NAN),
                scale_from_data: b.scale.is_none(),
                segment: b.segment.unwrap_or(Segment::Limb),
                rest_offset_m: Vector3::zeros(),
            })
            .collect();
        bodies.sort_by_key(|b| b.joint);
        map.link_segments(&mut bodies, &f)?;
        map.bodies = bodies;
        Ok(map)
    }

    /// The stance, soft-limit and posture weights are finite and >= 0, the soft-limit fraction
    /// in (0, 1].
    fn check_weights(&self) -> Result<()> {
        let weights = [
            ("stance.position", self.stance_position_weight),
            ("stance.orientation", self.stance_orientation_weight),
            ("stance.horizontal", self.stance_horizontal_weight),
            ("stance.yaw", self.stance_yaw_weight),
            ("soft_limits.weight", self.soft_limit_weight),
            ("posture", self.posture_weight),
            ("rest_posture", self.rest_weight),
        ];
        for (key, w) in weights {
            if !(w >= 0.0 && w.is_finite()) {
                bail!("{key} must be a finite weight >= 0, got {w}");
            }
        }
        let frac = self.soft_limit_fraction;
        if !(frac > 0.0 && frac <= 1.0) {
            bail!("soft_limits.fraction must be in (0, 1], got {frac}");
        }
        Ok(())
    }

    /// Hangs each body from its nearest mapped ancestor: its rest offset from it on the robot, its
    /// scale (robot over human segment length) unless the map sets one, and whether the segment
    /// is rigid.
    fn link_segments(&self, bodies: &mut [MappedBody], f: &MapFile) -> Result<()> {
        // Segments: each body hangs from its nearest mapped ancestor (t2m joints are in tree
        // order, so that ancestor is sorted before it).
        let rest = self.rest_poses();
        let skeleton = self.skeleton;
        let human = human_rest_positions(skeleton);
        for i in 0..bodies.len() {
            let mut a = skeleton.parents[bodies[i].joint];
            while let Some(j) = a {
                if let Some(k) = bodies.iter().position(|b| b.joint == j) {
                    bodies[i].parent = Some(k);
                    break;
                }
                a = skeleton.parents[j];
            }
            let Some(k) = bodies[i].parent else { continue };
            let point = |b: &MappedBody| rest[b.link] * nalgebra::Point3::from(b.offset_m);
            let robot = point(&bodies[i]) - point(&bodies[k]);
            bodies[i].rest_offset_m = robot;
            if bodies[i].scale.is_nan() {
                let h = (human[bodies[i].joint] - human[bodies[k].joint]).norm();
                bodies[i].scale = robot.norm() / h;
            }
            let name = skeleton.joint_names[bodies[i].joint];
            let parent = skeleton.joint_names[bodies[k].joint];
            let explicit = f.bodies[name].segment.is_some();
            if !explicit && rigid_by_default(name, parent) {
                bodies[i].segment = Segment::Rigid;
            }
            if bodies[i].segment == Segment::Rigid && !ORIENTABLE_JOINTS.contains(&parent) {
                bodies[i].segment = Segment::Limb;
                if explicit {
                    bail!(
                        "bodies.{name}: a rigid segment needs a parent with a frame \
                         ({ORIENTABLE_JOINTS:?}), its mapped parent is {parent}"
                    );
                }
            }
        }
        Ok(())
    }

    /// The zero configuration with the locked joints at their values.
    pub fn rest_configuration(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.robot.num_dofs()];
        for &(d, v) in &self.locked {
            q[d] = v;
        }
        // Zero may lie outside a joint's range (e.g. a knee that cannot straighten fully).
        for (d, &li) in self.robot.dof_links.iter().enumerate() {
            let [lo, hi] = self.robot.links[li].limits;
            q[d] = q[d].clamp(lo, hi);
        }
        q
    }

    /// World poses of all links in the rest configuration, root at the origin.
    pub fn rest_poses(&self) -> Vec<Isometry3<f64>> {
        let mut poses = vec![];
        self.robot.forward_kinematics(
            &Isometry3::identity(),
            &self.rest_configuration(),
            &mut poses,
        );
        poses
    }

    /// The segment scales, `(t2m joint, scale)` per body with a mapped ancestor.
    pub fn segment_scales(&self) -> Vec<(&'static str, f64)> {
        self.bodies
            .iter()
            .filter(|b| b.parent.is_some())
            .map(|b| (self.skeleton.joint_names[b.joint], b.scale))
            .collect()
    }

    /// Thigh + shank of the robot over HumanML3D's (from the mapped left leg), if mapped.
    fn leg_length_ratio(&self, bodies: &BTreeMap<String, BodyFile>) -> Option<f64> {
        let links = ["left_hip", "left_knee", "left_ankle"]
            .map(|n| bodies.get(n).and_then(|b| self.robot.link_index(&b.link)));
        let [Some(h), Some(k), Some(a)] = links else {
            return None;
        };
        let poses = self.rest_poses();
        let p = |l: usize| poses[l].translation.vector;
        let robot = (p(h) - p(k)).norm() + (p(k) - p(a)).norm();
        let sk = self.skeleton;
        let human: f32 = ["left_knee", "left_ankle"]
            .iter()
            .map(|n| sk.bone_lengths_m[sk.joint_index(n).unwrap()])
            .sum();
        Some(robot / human as f64)
    }

    /// Standing pelvis height of the robot (pelvis link above the feet's soles, zero pose) over
    /// HumanML3D's (pelvis above the lowest joint, rest pose): the pelvis target then moves the
    /// robot as high and as far as its legs carry it.
    fn standing_height_ratio(&self) -> f64 {
        let poses = self.rest_poses();
        let sole = self
            .feet
            .iter()
            .map(|&l| super::ik::lowest_point_z(&self.robot, l, &poses[l]))
            .fold(f64::INFINITY, f64::min);
        let robot = poses[0].translation.z - sole;
        let human = human_rest_positions(self.skeleton);
        let low = human.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        robot / (human[0].z - low)
    }
}

/// The link whose collision geometry is the foot of frame `frame`: `frame` itself when it has
/// geometry, else the first link with geometry up its chain of fixed joints (a sole frame, such as
/// TALOS's `left_sole_link` fixed 10.7 cm under `leg_left_6_link`, carries none: its foot is its
/// parent's geometry, rigidly attached, so that link's pose places it). An error names the frame
/// and the chain when no link rigidly attached above it has geometry.
pub fn foot_geometry_link(robot: &Robot, frame: usize) -> Result<usize> {
    let mut l = frame;
    let mut chain = vec![robot.links[l].name.as_str()];
    while robot.links[l].collisions.is_empty() {
        let link = &robot.links[l];
        match (link.kind, link.parent) {
            (super::model::JointKind::Fixed, Some(p)) => {
                l = p;
                chain.push(robot.links[l].name.as_str());
            }
            _ => {
                let end = match link.parent {
                    None => "the root".to_string(),
                    Some(_) => format!("movable joint {}", link.joint_name),
                };
                bail!(
                    "foot frame {} has no collision geometry, and no link rigidly fixed above it \
                     has any (searched {}, up to {end})",
                    robot.links[frame].name,
                    chain.join(" -> ")
                );
            }
        }
    }
    Ok(l)
}

/// Every link the map names is the URDF's, every body a t2m joint, `root_link` the URDF's root,
/// and `pelvis` mapped (it places the floating base).
fn check_names(f: &MapFile, robot: &Robot, skeleton: &Skeleton) -> Result<()> {
    let link = |name: &str| robot.link_index(name);
    let unknown_links: Vec<&str> = f
        .bodies
        .values()
        .map(|b| b.link.as_str())
        .chain([
            f.feet.left.as_str(),
            f.feet.right.as_str(),
            f.root_link.as_str(),
        ])
        .filter(|n| link(n).is_none())
        .collect();
    if !unknown_links.is_empty() {
        bail!("{}: no links named {unknown_links:?}", robot.name);
    }
    let unknown_joints: Vec<&str> = f
        .bodies
        .keys()
        .map(String::as_str)
        .filter(|n| skeleton.joint_index(n).is_none())
        .collect();
    if !unknown_joints.is_empty() {
        bail!(
            "bodies: {unknown_joints:?} are not t2m joints (those are {:?})",
            skeleton.joint_names
        );
    }
    if link(&f.root_link) != Some(0) {
        bail!(
            "root_link {} is not the URDF's root link {}",
            f.root_link,
            robot.links[0].name
        );
    }
    if !f.bodies.contains_key("pelvis") {
        bail!("bodies must map `pelvis` (it places the floating base)");
    }
    Ok(())
}

/// The feet's sole links (`feet.left` / `feet.right`, frames or links) and the links holding
/// their collision geometry, which a mapped body must follow.
fn feet_links(f: &MapFile, robot: &Robot) -> Result<([usize; 2], [usize; 2])> {
    let link = |name: &str| robot.link_index(name);
    let soles = [link(&f.feet.left).unwrap(), link(&f.feet.right).unwrap()];
    let mut feet = [0; 2];
    for (side, (&sole, name)) in soles.iter().zip(["left", "right"]).enumerate() {
        feet[side] = foot_geometry_link(robot, sole).with_context(|| format!("feet.{name}"))?;
        let geometry = &robot.links[feet[side]].name;
        if !f.bodies.values().any(|b| &b.link == geometry) {
            bail!(
                "feet.{name}: the foot's collision geometry is on {geometry}, which no body \
                     maps (map the ankle to it: the ground check follows that body)"
            );
        }
    }
    Ok((soles, feet))
}

/// The locked joints' indices among the URDF's movable joints, with their values.
fn locked_joints(f: &MapFile, robot: &Robot) -> Result<Vec<(usize, f64)>> {
    let mut locked = vec![];
    for (j, &v) in &f.locked_joints {
        match robot.joint_names.iter().position(|n| n == j) {
            Some(d) => locked.push((d, v)),
            None => bail!("locked_joints: {} has no movable joint {j}", robot.name),
        }
    }
    Ok(locked)
}

/// Each body's weights are >= 0, and an orientation target is only on a joint with a frame.
fn check_bodies(f: &MapFile) -> Result<()> {
    for (name, b) in &f.bodies {
        if b.orientation > 0.0 && !ORIENTABLE_JOINTS.contains(&name.as_str()) {
            bail!(
                "bodies.{name}: an orientation target needs a joint whose frame the positions \
                     define, one of {ORIENTABLE_JOINTS:?}"
            );
        }
        if b.position < 0.0 || b.orientation < 0.0 {
            bail!("bodies.{name}: weights must be >= 0");
        }
    }
    Ok(())
}

/// Hips in the pelvis, shoulders in the chest: rigid unless the map says otherwise.
fn rigid_by_default(joint: &str, parent: &str) -> bool {
    matches!(
        (joint, parent),
        ("left_hip" | "right_hip", "pelvis")
            | (
                "left_shoulder" | "right_shoulder",
                "spine3" | "spine2" | "neck"
            )
    )
}

/// The skeleton's rest pose (offsets accumulated from the root), in REP 103 metres.
fn human_rest_positions(sk: &Skeleton) -> Vec<Point3<f64>> {
    let off = sk.offsets_m();
    let mut p: Vec<Point3<f64>> = Vec::with_capacity(off.len());
    for (j, off_j) in off.iter().enumerate() {
        let o = super::design::hml_to_ros(*off_j);
        let o = nalgebra::Vector3::new(o[0] as f64, o[1] as f64, o[2] as f64);
        p.push(match sk.parents[j] {
            Some(a) => p[a] + o,
            None => Point3::origin(),
        });
    }
    p
}
