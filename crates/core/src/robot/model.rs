//! A robot as loaded from a URDF (urdf-rs): its kinematic tree, limits and collision geometry,
//! with forward kinematics (nalgebra). Nothing here knows about skeletons: the t2m humanoid
//! ([`super::Humanoid`]) and joint-mapped robots ([`super::JointMap`]) build on it.

use anyhow::{bail, Context, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::mesh;

/// Kind of a URDF joint, as far as kinematics is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// No motion.
    Fixed,
    /// Rotation about the axis (revolute or continuous).
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// A collision shape in a link's frame (metres). URDF cylinders named `*_capsule` are capsules
/// along their z axis (their `*_capsule_cap*` end spheres are then skipped).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Capsule along z of the pose: half the segment length and the radius.
    Capsule {
        /// Half the segment length, metres.
        half_height_m: f64,
        /// Radius, metres.
        radius_m: f64,
    },
    /// Box with half extents.
    Cuboid {
        /// Half extents along x, y, z, metres.
        half_extents_m: [f64; 3],
    },
    /// Sphere.
    Ball {
        /// Radius, metres.
        radius_m: f64,
    },
    /// Plain cylinder along z.
    Cylinder {
        /// Half the length, metres.
        half_height_m: f64,
        /// Radius, metres.
        radius_m: f64,
    },
    /// Convex hull of a mesh: its vertices (metres, mesh scale applied). Robots' STL collision
    /// meshes become their hulls, as pybullet and MuJoCo use them.
    ConvexHull {
        /// The hull's vertices, metres (mesh scale applied).
        points_m: Vec<[f64; 3]>,
    },
}

impl Shape {
    /// Calls `f(point, radius)` for each point of the shape (its frame, metres) that can be its
    /// lowest one, with the radius of the rounding around it: hull vertices and box corners
    /// (radius 0), a sphere's centre, a capsule's or cylinder's two end centres (their radius).
    /// The lowest point along a unit direction `down` is the lowest `point + radius * down`. A
    /// visitor, not a list: the IK asks for a foot's lowest point on every step.
    pub fn for_each_rounded_point(&self, mut f: impl FnMut(Vector3<f64>, f64)) {
        match self {
            Shape::ConvexHull { points_m } => {
                for p in points_m {
                    f(Vector3::from(*p), 0.0);
                }
            }
            Shape::Ball { radius_m } => f(Vector3::zeros(), *radius_m),
            Shape::Capsule {
                half_height_m,
                radius_m,
            }
            | Shape::Cylinder {
                half_height_m,
                radius_m,
            } => {
                for s in [-1.0, 1.0] {
                    f(Vector3::new(0.0, 0.0, s * half_height_m), *radius_m);
                }
            }
            Shape::Cuboid { half_extents_m: h } => {
                for k in 0..8 {
                    let s = |b: usize| if k & (1 << b) == 0 { -1.0 } else { 1.0 };
                    f(Vector3::new(s(0) * h[0], s(1) * h[1], s(2) * h[2]), 0.0);
                }
            }
        }
    }
}

/// A collision shape placed in its link.
#[derive(Debug, Clone)]
pub struct Collision {
    /// Name of the URDF `<collision>` element.
    pub name: String,
    /// Pose in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
}

/// Mass properties of a link, from its URDF `<inertial>` (zero mass where the link has none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the link frame, metres (`<inertial><origin xyz>`).
    pub com_m: Vector3<f64>,
    /// Rotational inertia about the centre of mass in the link frame's axes, kg m^2: the URDF
    /// tensor (given in the `<inertial><origin rpy>` frame) turned into the link frame,
    /// `R I R^T`.
    pub inertia_kgm2: Matrix3<f64>,
}

impl Inertial {
    /// No mass (a frame-only link).
    pub fn zero() -> Self {
        Inertial {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_kgm2: Matrix3::zeros(),
        }
    }
}

/// One link, with the joint that connects it to its parent (links are in topological order).
#[derive(Debug, Clone)]
pub struct Link {
    /// Link name.
    pub name: String,
    /// Parent link index (`None` for the root).
    pub parent: Option<usize>,
    /// Name of the joint from the parent.
    pub joint_name: String,
    /// Kind of that joint.
    pub kind: JointKind,
    /// Joint origin in the parent frame.
    pub origin: Isometry3<f64>,
    /// Whether `origin` is the identity (saves a product in FK).
    pub origin_is_identity: bool,
    /// Joint axis (in the joint frame).
    pub axis: Unit<Vector3<f64>>,
    /// Limits `[lower, upper]` (rad or m); infinite for continuous joints.
    pub limits: [f64; 2],
    /// Velocity limit (rad/s or m/s) from the URDF `<limit velocity>`; infinite where absent or 0.
    pub velocity_limit: f64,
    /// Index into the movable joints (the configuration vector), if movable.
    pub dof: Option<usize>,
    /// Collision shapes.
    pub collisions: Vec<Collision>,
    /// Mass properties of the link.
    pub inertial: Inertial,
    /// Effort limit (N m for revolute, N for prismatic joints) from the URDF `<limit effort>`;
    /// infinite where absent, 0 or for fixed joints.
    pub effort_limit: f64,
}

/// A robot: a URDF tree with one root link (the floating base).
#[derive(Debug, Clone)]
pub struct Robot {
    /// Robot name from the URDF.
    pub name: String,
    /// Links in topological order; `links[0]` is the root.
    pub links: Vec<Link>,
    /// Names of the movable joints, in configuration-vector order (URDF order).
    pub joint_names: Vec<String>,
    /// Link index of each movable joint (its child link).
    pub dof_links: Vec<usize>,
}

/// Where a URDF's mesh file names point: `package://NAME/rest` through a package table,
/// `file://` and plain names relative to the URDF's folder.
#[derive(Debug, Clone, Default)]
pub struct MeshFiles {
    /// Folder of the URDF file (plain relative names), if it came from a file.
    pub base_dir: Option<PathBuf>,
    /// Package name -> its share folder, for `package://` names.
    pub packages: HashMap<String, PathBuf>,
}

impl MeshFiles {
    /// The file a URDF mesh name refers to; a clear error when it cannot be found.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf> {
        let path = if let Some(rest) = filename.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            match self.packages.get(pkg) {
                Some(dir) => dir.join(rel),
                None => bail!(
                    "mesh {filename}: unknown package `{pkg}` (known: {:?})",
                    self.packages.keys().collect::<Vec<_>>()
                ),
            }
        } else {
            let rel = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
            match (&self.base_dir, rel.is_absolute()) {
                (_, true) => rel.to_path_buf(),
                (Some(d), false) => d.join(rel),
                (None, false) => bail!("mesh {filename}: a relative mesh needs the URDF's folder"),
            }
        };
        if !path.is_file() {
            bail!("mesh {filename}: {} does not exist", path.display());
        }
        Ok(path)
    }
}

fn iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let t = Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]);
    // URDF rpy: fixed-axis roll, pitch, yaw = Rz(yaw) Ry(pitch) Rx(roll).
    let r = UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
    Isometry3::from_parts(t, r)
}

impl Robot {
    /// Loads a URDF file; meshes relative to its folder or through `packages`.
    pub fn load(path: impl AsRef<Path>, packages: HashMap<String, PathBuf>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading URDF {}", path.display()))?;
        let meshes = MeshFiles {
            base_dir: path.parent().map(Path::to_path_buf),
            packages,
        };
        Self::from_urdf_str(&text, &meshes)
            .with_context(|| format!("loading URDF {}", path.display()))
    }

    /// Parses URDF text; the tree must have one root.
    pub fn from_urdf_str(text: &str, meshes: &MeshFiles) -> Result<Self> {
        let robot = urdf_rs::read_from_string(text).context("parsing URDF")?;
        let mut link_by_name: HashMap<&str, &urdf_rs::Link> = HashMap::new();
        for l in &robot.links {
            if link_by_name.insert(l.name.as_str(), l).is_some() {
                bail!("duplicate link {}", l.name);
            }
        }
        let mut joint_names = std::collections::HashSet::new();
        let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            if !joint_names.insert(j.name.as_str()) {
                bail!("duplicate joint {}", j.name);
            }
            for l in [&j.parent.link, &j.child.link] {
                if !link_by_name.contains_key(l.as_str()) {
                    bail!("joint {} names missing link {l}", j.name);
                }
            }
            if parent_joint.insert(j.child.link.as_str(), j).is_some() {
                bail!("link {} has two parent joints", j.child.link);
            }
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|n| !parent_joint.contains_key(n))
            .collect();
        if roots.len() != 1 {
            bail!("expected one root link, found {:?}", roots);
        }
        let root = roots[0];
        // Breadth-first: parents before children. Children in URDF order.
        let mut links: Vec<Link> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut queue = std::collections::VecDeque::from([(root, None::<usize>)]);
        while let Some((name, parent)) = queue.pop_front() {
            let l = link_by_name[name];
            let JointSpec {
                joint_name,
                kind,
                origin,
                axis,
                limits,
                velocity_limit,
                effort_limit,
            } = JointSpec::of(parent_joint.get(name).copied())?;
            let collisions = collisions_of(l, meshes)
                .with_context(|| format!("collision geometry of link {name}"))?;
            let inertial = inertial_of(l).with_context(|| format!("<inertial> of link {name}"))?;
            index.insert(name.to_string(), links.len());
            links.push(Link {
                name: name.to_string(),
                parent,
                joint_name,
                kind,
                origin_is_identity: origin == Isometry3::identity(),
                origin,
                axis,
                limits,
                velocity_limit,
                dof: None,
                collisions,
                inertial,
                effort_limit,
            });
            let me = links.len() - 1;
            for j in children.get(name).map(|v| v.as_slice()).unwrap_or(&[]) {
                queue.push_back((j.child.link.as_str(), Some(me)));
            }
        }
        if links.len() != robot.links.len() {
            bail!(
                "{} links are not connected to the root {root}",
                robot.links.len() - links.len()
            );
        }
        // Configuration vector in URDF joint order.
        let mut names = Vec::new();
        let mut dof_links = Vec::new();
        for j in &robot.joints {
            let li = index[&j.child.link];
            if links[li].kind != JointKind::Fixed {
                links[li].dof = Some(names.len());
                names.push(j.name.clone());
                dof_links.push(li);
            }
        }
        Ok(Robot {
            name: robot.name,
            links,
            joint_names: names,
            dof_links,
        })
    }

    /// Number of movable joints.
    pub fn num_dofs(&self) -> usize {
        self.joint_names.len()
    }

    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The motion of link `i`'s joint at value `q` (in the joint frame).
    pub fn joint_motion(&self, i: usize, q: f64) -> Isometry3<f64> {
        let l = &self.links[i];
        match l.kind {
            JointKind::Fixed => Isometry3::identity(),
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&l.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(l.axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// Pose of link `i` given its parent's pose and the configuration.
    pub fn link_pose_from_parent(
        &self,
        i: usize,
        parent: &Isometry3<f64>,
        q: &[f64],
    ) -> Isometry3<f64> {
        let l = &self.links[i];
        // Most joints (inner revolutes of a ball) have an identity origin: skip that product.
        let base = if l.origin_is_identity {
            *parent
        } else {
            parent * l.origin
        };
        match l.dof {
            Some(d) => base * self.joint_motion(i, q[d]),
            None => base,
        }
    }

    /// Forward kinematics: world pose of every link for a root pose and configuration.
    pub fn forward_kinematics(
        &self,
        root: &Isometry3<f64>,
        q: &[f64],
        out: &mut Vec<Isometry3<f64>>,
    ) {
        assert_eq!(q.len(), self.num_dofs(), "configuration size");
        out.clear();
        out.push(*root);
        for i in 1..self.links.len() {
            let p = out[self.links[i].parent.expect("non-root")];
            let pose = self.link_pose_from_parent(i, &p, q);
            out.push(pose);
        }
    }

    /// The chain of link indices from `ancestor` (exclusive) down to `link` (inclusive).
    pub fn chain(&self, ancestor: usize, link: usize) -> Option<Vec<usize>> {
        let mut v = vec![];
        let mut i = link;
        while i != ancestor {
            v.push(i);
            i = self.links[i].parent?;
        }
        v.reverse();
        Some(v)
    }
}

/// A link's `<inertial>` (urdf-rs reads an absent one as zero mass and inertia).
fn inertial_of(l: &urdf_rs::Link) -> Result<Inertial> {
    let i = &l.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, //
        t.ixy, t.iyy, t.iyz, //
        t.ixz, t.iyz, t.izz,
    );
    if !m.is_finite() || m < 0.0 {
        bail!("mass {m} kg is not a non-negative number");
    }
    if tensor.iter().any(|v| !v.is_finite()) {
        bail!("inertia tensor {tensor:?} is not finite");
    }
    let frame = iso(&i.origin);
    let r = frame.rotation.to_rotation_matrix();
    Ok(Inertial {
        mass_kg: m,
        com_m: frame.translation.vector,
        inertia_kgm2: r.matrix() * tensor * r.matrix().transpose(),
    })
}

fn collisions_of(l: &urdf_rs::Link, meshes: &MeshFiles) -> Result<Vec<Collision>> {
    let mut out = Vec::new();
    for c in &l.collision {
        let name = c.name.clone().unwrap_or_default();
        let origin = iso(&c.origin);
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => Shape::Cuboid {
                half_extents_m: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
            },
            urdf_rs::Geometry::Sphere { radius } => {
                if name.contains("_capsule_cap") {
                    continue; // end cap of a capsule written as cylinder + spheres
                }
                Shape::Ball { radius_m: *radius }
            }
            urdf_rs::Geometry::Cylinder { radius, length } if name.ends_with("_capsule") => {
                Shape::Capsule {
                    half_height_m: length / 2.0,
                    radius_m: *radius,
                }
            }
            urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                half_height_m: length / 2.0,
                radius_m: *radius,
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                half_height_m: length / 2.0,
                radius_m: *radius,
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let path = meshes.resolve(filename)?;
                let s = scale.map(|s| [s[0], s[1], s[2]]).unwrap_or([1.0; 3]);
                Shape::ConvexHull {
                    points_m: mesh::hull_points(&path, s)?,
                }
            }
        };
        out.push(Collision {
            name,
            origin,
            shape,
        });
    }
    Ok(out)
}

/// What a link's parent joint says of it (the root's: fixed, at the identity, unlimited).
struct JointSpec {
    joint_name: String,
    kind: JointKind,
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    limits: [f64; 2],
    velocity_limit: f64,
    effort_limit: f64,
}

impl JointSpec {
    /// The URDF joint `j`'s type, origin, axis and limits (`None`: the root link's).
    fn of(j: Option<&urdf_rs::Joint>) -> Result<JointSpec> {
        let Some(j) = j else {
            return Ok(JointSpec {
                joint_name: String::new(),
                kind: JointKind::Fixed,
                origin: Isometry3::identity(),
                axis: Vector3::z_axis(),
                limits: [0.0, 0.0],
                velocity_limit: f64::INFINITY,
                effort_limit: f64::INFINITY,
            });
        };
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref t => bail!("joint {}: unsupported type {t:?}", j.name),
        };
        let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        if kind != JointKind::Fixed && a.norm() < 1e-9 {
            bail!("joint {} has a zero axis", j.name);
        }
        let limits = if matches!(j.joint_type, urdf_rs::JointType::Continuous) {
            [f64::NEG_INFINITY, f64::INFINITY]
        } else {
            [j.limit.lower, j.limit.upper]
        };
        let v = j.limit.velocity;
        let velocity_limit = if v > 0.0 && v.is_finite() {
            v
        } else {
            f64::INFINITY
        };
        let e = j.limit.effort;
        let effort_limit = if kind != JointKind::Fixed && e > 0.0 && e.is_finite() {
            e
        } else {
            f64::INFINITY
        };
        Ok(JointSpec {
            joint_name: j.name.clone(),
            kind,
            origin: iso(&j.origin),
            axis: Unit::new_normalize(a + Vector3::zeros()),
            limits,
            velocity_limit,
            effort_limit,
        })
    }
}
