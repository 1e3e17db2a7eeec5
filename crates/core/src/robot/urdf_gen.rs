//! Generates `urdf/humanoid.urdf` from the t2m skeleton and [`super::design`]. The committed
//! file is checked against this generator by a test (`crates/core/tests/robot_urdf.rs`), so the two cannot
//! drift; `REINDIFFUSE_BLESS=1 cargo test --test robot_urdf` rewrites it.
//!
//! Structure (REP 103 frames; every joint origin has identity rotation, so the rest pose has all
//! link frames aligned with the pelvis):
//! - `pelvis` is the root link (the floating base); `base_link` is a fixed frame at the pelvis
//!   (identity), for ROS tools that expect one, and carries the pelvis mass (KDL ignores the
//!   root link's inertia).
//! - every skeleton joint has a link named after it whose origin is at the joint;
//! - a ball joint is three revolute joints `<joint>_{pitch,roll,yaw}` (the shoulders:
//!   `<joint>_{oblique,swing,yaw}`; in the order of [`super::design::Ball::axes`]) through
//!   massless intermediate links `<joint>_<name>_link`;
//! - hips and collars sit on three prismatic joints `<joint>_offset_{x,y,z}` (see
//!   [`super::design::Mount::Offset`]); leaves (toes, head, wrists) are fixed frames.

use super::design::{self, Mount, Primitive, OFFSET_RANGE_M};
use crate::motion::skeleton::Skeleton;
use std::fmt::Write;

fn f(x: f64) -> String {
    let s = format!("{x:.6}");
    if s == "-0.000000" {
        "0.000000".into()
    } else {
        s
    }
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

/// Rest offset of joint `c` from its parent in REP 103 coordinates, metres
/// ([`design::rest_direction_hml`] times the bone length).
pub fn rest_offset_ros(skel: &Skeleton, c: usize) -> [f64; 3] {
    let r = design::hml_to_ros(design::rest_direction_hml(skel, c));
    let l = skel.bone_lengths_m[c] as f64;
    [r[0] as f64 * l, r[1] as f64 * l, r[2] as f64 * l]
}

fn geometry_xml(p: &Primitive, link: &str, collision: bool, out: &mut String, material: &str) {
    let tag = if collision { "collision" } else { "visual" };
    let mat = if collision {
        String::new()
    } else {
        format!("\n      <material name=\"{material}\"/>")
    };
    match p {
        Primitive::Capsule { a, b, radius_m } => {
            let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let mid = [
                (a[0] + b[0]) / 2.0,
                (a[1] + b[1]) / 2.0,
                (a[2] + b[2]) / 2.0,
            ];
            // A cylinder's axis is its z: turn it onto the segment (segments are axis-aligned).
            let rpy = if d[0].abs() > 0.5 * len {
                [0.0, std::f64::consts::FRAC_PI_2, 0.0]
            } else if d[1].abs() > 0.5 * len {
                [-std::f64::consts::FRAC_PI_2, 0.0, 0.0]
            } else {
                [0.0, 0.0, 0.0]
            };
            let _ = write!(
                out,
                "    <{tag} name=\"{link}_capsule\">\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <geometry><cylinder radius=\"{}\" length=\"{}\"/></geometry>{mat}\n    </{tag}>\n",
                v3(mid), v3(rpy), f(*radius_m), f(len)
            );
            for (i, e) in [a, b].iter().enumerate() {
                let _ = write!(
                    out,
                    "    <{tag} name=\"{link}_capsule_cap{i}\">\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry><sphere radius=\"{}\"/></geometry>{mat}\n    </{tag}>\n",
                    v3(**e), f(*radius_m)
                );
            }
        }
        Primitive::Box {
            center,
            size,
            pitch_rad,
        } => {
            let _ = write!(
                out,
                "    <{tag} name=\"{link}_sole_box\">\n      <origin xyz=\"{}\" rpy=\"0 {} 0\"/>\n      <geometry><box size=\"{}\"/></geometry>{mat}\n    </{tag}>\n",
                v3(*center), f(*pitch_rad), v3(*size)
            );
        }
        Primitive::Sphere { center, radius_m } => {
            let _ = write!(
                out,
                "    <{tag} name=\"{link}_sphere\">\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry><sphere radius=\"{}\"/></geometry>{mat}\n    </{tag}>\n",
                v3(*center), f(*radius_m)
            );
        }
    }
}

/// Inertia of a solid primitive of mass `m` about its centre, in the link frame
/// (capsules as cylinders along their axis, boxes ignoring their small pitch).
fn inertial_xml(p: Option<&Primitive>, m: f64, out: &mut String) {
    let (c, i) = match p {
        None => ([0.0; 3], [1e-6; 3]),
        Some(Primitive::Capsule { a, b, radius_m: r }) => {
            let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let h = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() + 2.0 * r;
            let axial = m * r * r / 2.0;
            let trans = m * (3.0 * r * r + h * h) / 12.0;
            let axis = (0..3)
                .max_by(|&x, &y| d[x].abs().total_cmp(&d[y].abs()))
                .unwrap();
            let mut i = [trans; 3];
            i[axis] = axial;
            (
                [
                    (a[0] + b[0]) / 2.0,
                    (a[1] + b[1]) / 2.0,
                    (a[2] + b[2]) / 2.0,
                ],
                i,
            )
        }
        Some(Primitive::Box {
            center, size: s, ..
        }) => (
            *center,
            [
                m * (s[1] * s[1] + s[2] * s[2]) / 12.0,
                m * (s[0] * s[0] + s[2] * s[2]) / 12.0,
                m * (s[0] * s[0] + s[1] * s[1]) / 12.0,
            ],
        ),
        Some(Primitive::Sphere {
            center,
            radius_m: r,
        }) => (*center, [0.4 * m * r * r; 3]),
    };
    let m = if m > 0.0 { m } else { 1e-3 };
    let i = if p.is_none() { [1e-6; 3] } else { i };
    let _ = write!(
        out,
        "    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>\n    </inertial>\n",
        v3(c), f(m), f(i[0].max(1e-6)), f(i[1].max(1e-6)), f(i[2].max(1e-6))
    );
}

fn dummy_link(name: &str, out: &mut String) {
    let _ = writeln!(out, "  <link name=\"{name}\">");
    inertial_xml(None, 1e-3, out);
    let _ = writeln!(out, "  </link>");
}

fn joint_xml(
    out: &mut String,
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    xyz: [f64; 3],
    axis: Option<([f64; 3], f64, f64)>,
) {
    let _ = write!(
        out,
        "  <joint name=\"{name}\" type=\"{kind}\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n",
        v3(xyz)
    );
    if let Some((a, lo, hi)) = axis {
        let (effort, vel) = if kind == "prismatic" {
            (1000.0, 1.0)
        } else {
            (300.0, 20.0)
        };
        let _ = write!(
            out,
            "    <axis xyz=\"{}\"/>\n    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>\n",
            v3(a), f(lo), f(hi), f(effort), f(vel)
        );
    }
    let _ = writeln!(out, "  </joint>");
}

fn material(joint: usize) -> &'static str {
    match joint {
        7 | 8 => "sole",
        15 | 20 | 21 => "skin",
        _ => "suit",
    }
}

/// The URDF text of the humanoid for `skel` (only t2m has a design).
pub fn generate_urdf(skel: &Skeleton) -> String {
    assert_eq!(
        skel.name, "t2m",
        "the humanoid is designed for the t2m skeleton"
    );
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str("<!-- Generated by reindiffuse (crates/core/src/robot/urdf_gen.rs) from the HumanML3D t2m skeleton. Do not edit:\n     REINDIFFUSE_BLESS=1 cargo test (crates/core/tests/robot_urdf.rs) regenerates it. REP 103 frames (x forward, y left, z up). -->\n");
    out.push_str("<robot name=\"reindiffuse_humanoid\">\n");
    out.push_str("  <material name=\"suit\"><color rgba=\"0.25 0.45 0.75 1\"/></material>\n");
    out.push_str("  <material name=\"skin\"><color rgba=\"0.9 0.75 0.65 1\"/></material>\n");
    out.push_str("  <material name=\"sole\"><color rgba=\"0.15 0.15 0.15 1\"/></material>\n");
    let n = skel.num_joints();
    for c in 0..n {
        let name = skel.joint_names[c];
        let d = design::t2m_design(c);
        let child_offset = design::primary_child(skel, c).map(|k| rest_offset_ros(skel, k));
        let prims = design::t2m_geometry(skel, c, child_offset);
        // The joint(s) from the parent to this link.
        if let Some(p) = skel.parents[c] {
            let parent = skel.joint_names[p];
            let o = rest_offset_ros(skel, c);
            let mut prev = parent.to_string();
            let mut origin = o;
            if d.mount == Mount::Offset {
                for (k, ax) in ["x", "y", "z"].iter().enumerate() {
                    let j = format!("{name}_offset_{ax}");
                    let l = format!("{j}_link");
                    dummy_link(&l, &mut out);
                    let mut a = [0.0; 3];
                    a[k] = 1.0;
                    joint_xml(
                        &mut out,
                        &j,
                        "prismatic",
                        &prev,
                        &l,
                        origin,
                        Some((a, -OFFSET_RANGE_M, OFFSET_RANGE_M)),
                    );
                    prev = l;
                    origin = [0.0; 3];
                }
            }
            match d.ball {
                None => joint_xml(
                    &mut out,
                    &format!("{name}_joint"),
                    "fixed",
                    &prev,
                    name,
                    origin,
                    None,
                ),
                Some(b) => {
                    let b = if design::is_right(name) {
                        b.mirrored()
                    } else {
                        b
                    };
                    for i in 0..3 {
                        let j = format!("{name}_{}", b.names[i]);
                        let child = if i == 2 {
                            name.to_string()
                        } else {
                            format!("{j}_link")
                        };
                        if i < 2 {
                            dummy_link(&child, &mut out);
                        }
                        let [lo, hi] = b.limits_deg[i];
                        joint_xml(
                            &mut out,
                            &j,
                            "revolute",
                            &prev,
                            &child,
                            origin,
                            Some((b.axes[i], lo.to_radians(), hi.to_radians())),
                        );
                        prev = child;
                        origin = [0.0; 3];
                    }
                }
            }
        }
        let _ = writeln!(out, "  <link name=\"{name}\">");
        if c != 0 {
            inertial_xml(prims.first(), d.mass_kg, &mut out);
        }
        for p in &prims {
            geometry_xml(p, name, false, &mut out, material(c));
        }
        for p in &prims {
            geometry_xml(p, name, true, &mut out, material(c));
        }
        let _ = writeln!(out, "  </link>");
        if c == 0 {
            joint_xml(
                &mut out,
                "base_link_joint",
                "fixed",
                name,
                "base_link",
                [0.0; 3],
                None,
            );
            let _ = writeln!(out, "  <link name=\"base_link\">");
            inertial_xml(prims.first(), d.mass_kg, &mut out);
            let _ = writeln!(out, "  </link>");
        }
    }
    out.push_str("</robot>\n");
    out
}
