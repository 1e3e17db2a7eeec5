//! The ground scene: a rapier3d world with a ground collider and the humanoid's collision shapes
//! as kinematic bodies placed per frame from FK, queried with parry3d contacts.
//!
//! Per frame it reports, per foot (its sole box and heel ball), the penetration depth of the foot
//! into the ground, its clearance above it and a contact state; the whole body's lowest point; the
//! penetration depth between the two feet (the geometric version of the paper's foot-foot
//! clipping); and limb-limb self-intersection (hands / forearms through the torso or head, leg
//! through leg), which the paper's joint-based rewards cannot see. The same frames are scored with the
//! joint-based signals ([`joint_signals`]) and the two are cross-validated ([`Agreement`]).
//!
//! Math types: the robot side is nalgebra (f64); rapier / parry 0.36 / 0.31 use glamx (f32):
//! conversion happens in [`to_pose`] only.

pub mod joint_signals;

use anyhow::Result;
use nalgebra::Isometry3;
use ndarray::ArrayView3;
use rapier3d::parry::query;
use rapier3d::prelude::*;
use serde::Serialize;

use crate::robot::{retarget, Humanoid, JointMap, Robot, Shape as RShape, Trajectory};
use joint_signals::{JointFrame, CLIP_DISTANCE_M, CONTACT_HEIGHT_M, FLOAT_HEIGHT_M};

/// Ground penetration deeper than this counts (HumanML3D floors motions on their lowest joint,
/// so FK round-off alone gives micrometres).
pub const PENETRATION_TOLERANCE_M: f32 = 0.001;
/// Limb-limb overlap deeper than this is a self-intersection (touching, e.g. a hand resting on
/// the belly, overlaps the simplified capsules by up to a centimetre or two).
pub const SELF_INTERSECTION_DEPTH_M: f32 = 0.02;

/// Half the side of the ground slab, metres (it follows the pelvis, so this is the reach).
pub const GROUND_HALF_SIZE_M: f32 = 3.0;

/// Ground parameters.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct GroundParams {
    /// Height of the ground plane (REP 103 z), metres.
    pub height_m: f32,
    /// Friction coefficient of the ground collider.
    pub friction: f32,
}

impl Default for GroundParams {
    fn default() -> Self {
        GroundParams {
            height_m: 0.0,
            friction: 0.8,
        }
    }
}

/// One foot in one frame.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct FootState {
    /// Depth of the foot (sole box and heel ball) below the ground (0 if above), metres.
    pub penetration_m: f32,
    /// Distance of the foot above the ground (0 if touching / below), metres.
    pub clearance_m: f32,
    /// Geometric contact: the sole within `CONTACT_HEIGHT_M` of the ground.
    pub contact: bool,
}

/// A self-intersection between two links.
#[derive(Debug, Clone, Serialize)]
pub struct SelfIntersection {
    /// First link.
    pub a: String,
    /// Second link.
    pub b: String,
    /// Penetration depth, metres.
    pub depth_m: f32,
}

/// Geometric and joint-based results of one frame.
#[derive(Debug, Clone, Serialize)]
pub struct FramePhysics {
    /// Frame index.
    pub frame: usize,
    /// Left and right foot.
    pub feet: [FootState; 2],
    /// Signed height of the body's lowest point above the ground, metres.
    pub lowest_m: f32,
    /// Penetration depth between the two feet (0 if apart), metres.
    pub foot_foot_penetration_m: f32,
    /// Self-intersections deeper than [`SELF_INTERSECTION_DEPTH_M`].
    pub self_intersections: Vec<SelfIntersection>,
    /// The joint-based signals of the same frame.
    pub joints: JointFrame,
}

/// A frame where the geometric and joint-based checks disagree.
#[derive(Debug, Clone, Serialize)]
pub struct Disagreement {
    /// Frame index.
    pub frame: usize,
    /// `contact_left`, `contact_right`, `penetration`, `float` or `clipping`.
    pub kind: String,
    /// The geometric verdict.
    pub geometric: bool,
    /// The joint-based verdict.
    pub joint_based: bool,
}

/// Cross-validation of the geometric checks against the joint-based metrics.
#[derive(Debug, Clone, Serialize)]
pub struct Agreement {
    /// Fraction of foot-frames where geometric and joint contact agree.
    pub contact: f32,
    /// Fraction of frames agreeing on ground penetration.
    pub penetration: f32,
    /// Fraction of frames agreeing on floating.
    pub float: f32,
    /// Fraction of frames agreeing on foot-foot clipping.
    pub clipping: f32,
    /// Mean of the four.
    pub overall: f32,
    /// Pearson correlation of the body's lowest point (geometric) with the lowest joint, over
    /// frames (`None` if either is constant).
    pub depth_correlation: Option<f32>,
    /// The disagreeing frames.
    pub disagreements: Vec<Disagreement>,
}

/// The rapier contact check of one motion (ground and foot-foot contacts per frame); the node's
/// verdict on a candidate is `pipeline::CheckReport`, its message `reindiffuse_msgs/PhysicsReport`.
#[derive(Debug, Clone, Serialize)]
pub struct ContactReport {
    /// Number of frames.
    pub frames: usize,
    /// Ground parameters used.
    pub ground: GroundParams,
    /// Deepest ground penetration of any body shape, metres.
    pub ground_penetration_max_m: f32,
    /// Frames with any shape deeper than [`PENETRATION_TOLERANCE_M`] into the ground.
    pub ground_penetration_frames: usize,
    /// Frames whose lowest point is higher than `FLOAT_HEIGHT_M` above the ground.
    pub float_frames: usize,
    /// Deepest foot-foot penetration, metres.
    pub foot_foot_penetration_max_m: f32,
    /// Frames with the feet intersecting.
    pub foot_foot_frames: usize,
    /// Frames with at least one self-intersection.
    pub self_intersection_frames: usize,
    /// Deepest self-intersection, metres.
    pub self_intersection_max_m: f32,
    /// Cross-validation against the joint-based metrics.
    pub agreement: Agreement,
    /// Per-frame results.
    pub per_frame: Vec<FramePhysics>,
}

/// A collider of the humanoid, with the link it rides on.
struct Part {
    link: usize,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    local: Isometry3<f64>,
    /// Bounding sphere in the shape frame (centre, radius): culls queries that cannot hit.
    bound: (Vector, f32),
}

/// The rapier world: ground + the humanoid's kinematic bodies.
pub struct GroundScene {
    params: GroundParams,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    ground: ColliderHandle,
    built_for: Option<(String, usize)>,
    parts: Vec<Part>,
    /// Part indices of the left and right foot (every shape of the ankle links: sole box and
    /// heel ball).
    feet: [Vec<usize>; 2],
    /// Self-intersection pairs (part indices).
    pairs: Vec<(usize, usize)>,
}

/// nalgebra (f64) -> glamx pose (f32), the one conversion between the two math worlds.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

fn shared_shape(s: &RShape) -> SharedShape {
    match s {
        RShape::Capsule {
            half_height_m,
            radius_m,
        } => SharedShape::capsule_z(*half_height_m as f32, *radius_m as f32),
        RShape::Cuboid { half_extents_m: h } => {
            SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32)
        }
        RShape::Ball { radius_m } => SharedShape::ball(*radius_m as f32),
        RShape::Cylinder {
            half_height_m,
            radius_m,
        } => {
            // parry's cylinder is along y: the URDF's along z.
            SharedShape::capsule_z(*half_height_m as f32, *radius_m as f32)
        }
        RShape::ConvexHull { points_m } => {
            let pts: Vec<Vector> = points_m
                .iter()
                .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                .collect();
            SharedShape::convex_hull(&pts).expect("hull points of a mesh (checked at load)")
        }
    }
}

impl GroundScene {
    /// A world holding only the ground (a slab, top face at `height_m`).
    pub fn new(params: GroundParams) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let fixed = bodies.insert(RigidBodyBuilder::fixed().build());
        let ground = colliders.insert_with_parent(
            // A slab 1 m thick, its top face at height_m, re-centred under the pelvis each frame
            // (a small slab keeps parry's GJK/EPA depths accurate to ~0.1 mm in f32).
            ColliderBuilder::cuboid(GROUND_HALF_SIZE_M, GROUND_HALF_SIZE_M, 0.5)
                .position(Pose::from_translation(Vector::new(
                    0.0,
                    0.0,
                    params.height_m - 0.5,
                )))
                .friction(params.friction)
                .build(),
            fixed,
            &mut bodies,
        );
        GroundScene {
            params,
            bodies,
            colliders,
            ground,
            built_for: None,
            parts: vec![],
            feet: [vec![], vec![]],
            pairs: vec![],
        }
    }

    /// The ground parameters.
    pub fn params(&self) -> GroundParams {
        self.params
    }

    /// Colliders for every collision shape of `robot` (once per robot).
    fn place_parts(&mut self, robot: &Robot) -> bool {
        let key = (robot.name.clone(), robot.links.len());
        if self.built_for.as_ref() == Some(&key) {
            return false;
        }
        if self.built_for.is_some() {
            *self = GroundScene::new(self.params); // another robot: start from the bare ground
        }
        for (li, l) in robot.links.iter().enumerate() {
            for c in &l.collisions {
                let shape = shared_shape(&c.shape);
                let bs = shape.compute_local_bounding_sphere();
                let body = self
                    .bodies
                    .insert(RigidBodyBuilder::kinematic_position_based().build());
                let collider = self.colliders.insert_with_parent(
                    ColliderBuilder::new(shape).build(),
                    body,
                    &mut self.bodies,
                );
                self.parts.push(Part {
                    link: li,
                    body,
                    collider,
                    local: c.origin,
                    bound: (bs.center(), bs.radius()),
                });
            }
        }
        self.built_for = Some(key);
        true
    }

    /// Part indices of link `li`'s shapes.
    fn parts_of_link(&self, robot: &Robot, li: usize) -> Result<Vec<usize>> {
        let parts: Vec<usize> = (0..self.parts.len())
            .filter(|&pi| self.parts[pi].link == li)
            .collect();
        anyhow::ensure!(
            !parts.is_empty(),
            "link {} has no collision shape",
            robot.links[li].name
        );
        Ok(parts)
    }

    fn build(&mut self, h: &Humanoid) -> Result<()> {
        if !self.place_parts(&h.robot) {
            return Ok(());
        }
        let parts_of = |name: &str| -> Result<Vec<usize>> {
            let li = h
                .link_index(name)
                .ok_or_else(|| anyhow::anyhow!("URDF has no link {name}"))?;
            self.parts_of_link(&h.robot, li)
        };
        let feet = [parts_of("left_ankle")?, parts_of("right_ankle")?];
        // Self-intersection pairs: forearms / hands against the torso and head; each leg's
        // thigh and shank against the other leg's (the feet have their own clipping check).
        let arms = ["left_elbow", "left_wrist", "right_elbow", "right_wrist"];
        let torso = ["pelvis", "spine1", "spine2", "spine3", "head"];
        let legs = [
            ["left_hip", "left_knee", "left_ankle"],
            ["right_hip", "right_knee", "right_ankle"],
        ];
        let mut pairs = vec![];
        let mut link_pairs = |a: &str, b: &str| -> Result<()> {
            for pa in parts_of(a)? {
                for pb in parts_of(b)? {
                    pairs.push((pa, pb));
                }
            }
            Ok(())
        };
        for a in arms {
            for t in torso {
                link_pairs(a, t)?;
            }
        }
        for (i, l) in legs[0].iter().enumerate() {
            for (k, r) in legs[1].iter().enumerate() {
                if !(i == 2 && k == 2) {
                    link_pairs(l, r)?;
                }
            }
        }
        self.feet = feet;
        self.pairs = pairs;
        Ok(())
    }

    /// A mapped robot: its feet from the map; self-intersection between every pair of links
    /// that are not adjacent (fixed joints merge links into one body; a body touches its parent
    /// body) and do not already overlap in the rest configuration (the allowed-collision rule of
    /// MoveIt's setup assistant), the two feet left to the foot-foot check.
    fn build_mapped(&mut self, map: &JointMap) -> Result<()> {
        let robot = &map.robot;
        if !self.place_parts(robot) {
            return Ok(());
        }
        self.feet = [
            self.parts_of_link(robot, map.feet[0])?,
            self.parts_of_link(robot, map.feet[1])?,
        ];
        // Body of each link: the nearest ancestor (or itself) reached through a movable joint.
        let body_of: Vec<usize> = {
            let mut b = vec![0; robot.links.len()];
            for (i, l) in robot.links.iter().enumerate() {
                b[i] = match (l.parent, l.dof) {
                    (Some(p), None) => b[p],
                    _ => i,
                };
            }
            b
        };
        let parent_body = |b: usize| robot.links[b].parent.map(|p| body_of[p]);
        let adjacent = |a: usize, b: usize| {
            let (ba, bb) = (body_of[a], body_of[b]);
            ba == bb || parent_body(ba) == Some(bb) || parent_body(bb) == Some(ba)
        };
        let rest = map.rest_poses();
        self.place(&rest);
        let mut pairs = vec![];
        let n = self.parts.len();
        for pa in 0..n {
            for pb in pa + 1..n {
                let (la, lb) = (self.parts[pa].link, self.parts[pb].link);
                let feet = map.feet.contains(&la) && map.feet.contains(&lb) && la != lb;
                if adjacent(la, lb) || feet || self.depth(pa, pb) > 0.0 {
                    continue;
                }
                pairs.push((pa, pb));
            }
        }
        self.pairs = pairs;
        Ok(())
    }

    /// Places every part at its link's pose.
    fn place(&mut self, poses: &[Isometry3<f64>]) {
        for p in &self.parts {
            let pose = to_pose(&(poses[p.link] * p.local));
            self.bodies[p.body].set_position(pose, false);
        }
        self.bodies
            .propagate_modified_body_positions_to_colliders(&mut self.colliders);
    }

    /// Penetration depth of two placed parts (0 when apart).
    fn depth(&self, a: usize, b: usize) -> f32 {
        let (ca, cb) = (
            &self.colliders[self.parts[a].collider],
            &self.colliders[self.parts[b].collider],
        );
        query::contact(ca.position(), ca.shape(), cb.position(), cb.shape(), 0.0)
            .ok()
            .flatten()
            .map(|ct| (-ct.dist).max(0.0))
            .unwrap_or(0.0)
    }

    /// Retargets `joints` `[T, 22, 3]` (HumanML3D, y up) and checks the result.
    pub fn check_joints(
        &mut self,
        h: &Humanoid,
        joints: ArrayView3<f32>,
        fps: f64,
    ) -> Result<ContactReport> {
        let traj = retarget(h, joints, fps)?;
        self.check(h, &traj)
    }

    /// Checks a trajectory: FK per frame, colliders placed, all queries.
    pub fn check(&mut self, h: &Humanoid, traj: &Trajectory) -> Result<ContactReport> {
        self.build(h)?;
        let ground_m = self.params.height_m;
        self.check_built(&h.robot, traj, |poses, _| {
            JointFrame::from_links(&h.skeleton_positions(poses), h.skeleton, ground_m)
        })
    }

    /// Checks a trajectory of a mapped robot (from [`JointMap::retarget`] or
    /// `robot::Target::retarget`) on its own collision geometry (STL hulls for real robots).
    /// The joint-based signals use the mapped links (`traj.links`): feet = the map's feet.
    pub fn check_mapped(&mut self, map: &JointMap, traj: &Trajectory) -> Result<ContactReport> {
        self.build_mapped(map)?;
        let ground_m = self.params.height_m;
        let feet = map.feet.map(|l| {
            map.bodies
                .iter()
                .position(|b| b.link == l)
                .expect("JointMap::load checks that each foot link is a mapped body")
        });
        self.check_built(&map.robot, traj, |_, f| {
            JointFrame::from_points(&f.links, feet, ground_m)
        })
    }

    /// The per-frame queries on the placed robot; `joints` gives each frame's joint signals.
    // Over 120 lines: the per-frame loop places every collider and runs all queries on them
    // while they are placed; its parts share the scene's borrowed state.
    fn check_built(
        &mut self,
        robot: &Robot,
        traj: &Trajectory,
        joints: impl Fn(&[Isometry3<f64>], &crate::robot::TrajFrame) -> JointFrame,
    ) -> Result<ContactReport> {
        let h = robot;
        let ground_shape = self.colliders[self.ground].shared_shape().clone();
        let mut poses = Vec::new();
        let mut per_frame = Vec::with_capacity(traj.frames.len());
        for (fi, f) in traj.frames.iter().enumerate() {
            h.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
            self.place(&poses);
            let root = f.root.position;
            let ground_pose = Pose::from_translation(Vector::new(
                root[0] as f32,
                root[1] as f32,
                self.params.height_m - 0.5,
            ));
            self.colliders[self.ground].set_position(ground_pose);
            // World bounding spheres, for culling.
            let spheres: Vec<(Vector, f32)> = self
                .parts
                .iter()
                .map(|p| {
                    (
                        self.colliders[p.collider]
                            .position()
                            .transform_point(p.bound.0),
                        p.bound.1,
                    )
                })
                .collect();
            // Signed distance to the ground (negative: penetration): the feet always; the other
            // parts in order of their bounding sphere's lowest point, stopping when that is above
            // the lowest distance found (exact, and most parts are never queried).
            let ground_d = |pi: usize| -> f32 {
                let c = &self.colliders[self.parts[pi].collider];
                query::contact(
                    c.position(),
                    c.shape(),
                    &ground_pose,
                    ground_shape.as_ref(),
                    100.0,
                )
                .ok()
                .flatten()
                .map(|ct| ct.dist)
                .unwrap_or(100.0)
            };
            let foot_d = self.feet.each_ref().map(|parts| {
                parts
                    .iter()
                    .map(|&pi| ground_d(pi))
                    .fold(f32::INFINITY, f32::min)
            });
            let mut lowest = foot_d[0].min(foot_d[1]);
            let mut order: Vec<(f32, usize)> = spheres
                .iter()
                .enumerate()
                .filter(|(pi, _)| !self.feet.iter().any(|f| f.contains(pi)))
                .map(|(pi, (c, r))| (c.z - r - self.params.height_m, pi))
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (lb, pi) in order {
                if lb >= lowest {
                    break;
                }
                lowest = lowest.min(ground_d(pi));
            }
            let feet = foot_d.map(|d| FootState {
                penetration_m: (-d).max(0.0),
                clearance_m: d.max(0.0),
                contact: d < CONTACT_HEIGHT_M,
            });
            let depth = |a: usize, b: usize| -> f32 {
                let (sa, sb) = (spheres[a], spheres[b]);
                if (sa.0 - sb.0).length() > sa.1 + sb.1 {
                    return 0.0; // bounding spheres apart
                }
                self.depth(a, b)
            };
            let foot_foot = self.feet[0]
                .iter()
                .flat_map(|&a| self.feet[1].iter().map(move |&b| (a, b)))
                .map(|(a, b)| depth(a, b))
                .fold(0f32, f32::max);
            let mut selfx = vec![];
            for &(a, b) in &self.pairs {
                let d = depth(a, b);
                if d > SELF_INTERSECTION_DEPTH_M {
                    let (la, lb) = (
                        &h.links[self.parts[a].link].name,
                        &h.links[self.parts[b].link].name,
                    );
                    // One entry per link pair (a foot is two shapes): the deepest.
                    match selfx
                        .iter_mut()
                        .find(|s: &&mut SelfIntersection| &s.a == la && &s.b == lb)
                    {
                        Some(s) => s.depth_m = s.depth_m.max(d),
                        None => selfx.push(SelfIntersection {
                            a: la.clone(),
                            b: lb.clone(),
                            depth_m: d,
                        }),
                    }
                }
            }
            let joints = joints(&poses, f);
            per_frame.push(FramePhysics {
                frame: fi,
                feet,
                lowest_m: lowest,
                foot_foot_penetration_m: foot_foot,
                self_intersections: selfx,
                joints,
            });
        }
        Ok(summarize(self.params, per_frame))
    }
}

fn pearson(a: &[f32], b: &[f32]) -> Option<f32> {
    let n = a.len() as f64;
    if n < 2.0 {
        return None;
    }
    let ma = a.iter().map(|&x| x as f64).sum::<f64>() / n;
    let mb = b.iter().map(|&x| x as f64).sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (dx, dy) = (x as f64 - ma, y as f64 - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa < 1e-12 || sbb < 1e-12 {
        return None;
    }
    Some((sab / (saa * sbb).sqrt()) as f32)
}

fn summarize(ground: GroundParams, per_frame: Vec<FramePhysics>) -> ContactReport {
    let n = per_frame.len();
    let mut dis = vec![];
    let (mut ac, mut ap, mut af, mut al) = (0usize, 0usize, 0usize, 0usize);
    for f in &per_frame {
        let mut cmp = |kind: &str, g: bool, j: bool, count: &mut usize| {
            if g == j {
                *count += 1;
            } else {
                dis.push(Disagreement {
                    frame: f.frame,
                    kind: kind.into(),
                    geometric: g,
                    joint_based: j,
                });
            }
        };
        cmp(
            "contact_left",
            f.feet[0].contact,
            f.joints.contact[0],
            &mut ac,
        );
        cmp(
            "contact_right",
            f.feet[1].contact,
            f.joints.contact[1],
            &mut ac,
        );
        cmp(
            "penetration",
            f.lowest_m < -PENETRATION_TOLERANCE_M,
            f.joints.lowest_m < 0.0,
            &mut ap,
        );
        cmp(
            "float",
            f.lowest_m > FLOAT_HEIGHT_M,
            f.joints.lowest_m > FLOAT_HEIGHT_M,
            &mut af,
        );
        cmp(
            "clipping",
            f.foot_foot_penetration_m > 0.0,
            f.joints.foot_foot_distance_m < CLIP_DISTANCE_M,
            &mut al,
        );
    }
    let nf = n.max(1) as f32;
    let contact = ac as f32 / (2.0 * nf);
    let (penetration, float, clipping) = (ap as f32 / nf, af as f32 / nf, al as f32 / nf);
    let geo: Vec<f32> = per_frame.iter().map(|f| f.lowest_m).collect();
    let jnt: Vec<f32> = per_frame.iter().map(|f| f.joints.lowest_m).collect();
    let agreement = Agreement {
        contact,
        penetration,
        float,
        clipping,
        overall: (contact + penetration + float + clipping) / 4.0,
        depth_correlation: pearson(&geo, &jnt),
        disagreements: dis,
    };
    let maxf = |it: &mut dyn Iterator<Item = f32>| it.fold(0f32, f32::max);
    ContactReport {
        frames: n,
        ground,
        ground_penetration_max_m: maxf(&mut per_frame.iter().map(|f| (-f.lowest_m).max(0.0))),
        ground_penetration_frames: per_frame
            .iter()
            .filter(|f| f.lowest_m < -PENETRATION_TOLERANCE_M)
            .count(),
        float_frames: per_frame
            .iter()
            .filter(|f| f.lowest_m > FLOAT_HEIGHT_M)
            .count(),
        foot_foot_penetration_max_m: maxf(&mut per_frame.iter().map(|f| f.foot_foot_penetration_m)),
        foot_foot_frames: per_frame
            .iter()
            .filter(|f| f.foot_foot_penetration_m > 0.0)
            .count(),
        self_intersection_frames: per_frame
            .iter()
            .filter(|f| !f.self_intersections.is_empty())
            .count(),
        self_intersection_max_m: maxf(
            &mut per_frame
                .iter()
                .flat_map(|f| f.self_intersections.iter().map(|s| s.depth_m)),
        ),
        agreement,
        per_frame,
    }
}
