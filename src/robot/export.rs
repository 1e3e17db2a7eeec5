//! Trajectory files that tracking pipelines load:
//! - CSV in BeyondMimic's layout: one row per frame, root `x y z`, root quaternion `qx qy qz qw`,
//!   then the joint positions in URDF order, under a header naming the columns;
//! - NPZ with GMR's keys: `fps` (scalar), `root_pos` `[T, 3]`, `root_rot` `[T, 4]` (xyzw),
//!   `dof_pos` `[T, n]` (float64), `joint_names` `[n]` (unicode strings).

use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;

use super::retarget::Trajectory;
use crate::motion::io::write_atomic;

/// Writes the BeyondMimic CSV.
pub fn write_csv(traj: &Trajectory, path: &Path) -> Result<()> {
    let mut s = String::from("root_x,root_y,root_z,root_qx,root_qy,root_qz,root_qw");
    for n in &traj.joint_names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for f in &traj.frames {
        let vals = f
            .root
            .position
            .iter()
            .chain(&f.root.orientation)
            .chain(&f.positions);
        let row: Vec<String> = vals.map(|v| format!("{v:.9}")).collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

/// An `.npy` (format 1.0) of little-endian float64 values, C order.
fn npy_f64(shape: &[usize], data: impl Iterator<Item = f64>) -> Vec<u8> {
    let shape_s = match shape {
        [] => "()".to_string(),
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut out = npy_header(&format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_s}, }}"
    ));
    for v in data {
        out.extend(v.to_le_bytes());
    }
    out
}

/// An `.npy` of unicode strings (`<U{max}`: UTF-32LE, zero padded), as numpy writes `np.array(
/// [str, ...])`.
fn npy_strings(items: &[String]) -> Vec<u8> {
    let width = items
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(1)
        .max(1);
    let mut out = npy_header(&format!(
        "{{'descr': '<U{width}', 'fortran_order': False, 'shape': ({},), }}",
        items.len()
    ));
    for s in items {
        let mut n = 0;
        for c in s.chars() {
            out.extend((c as u32).to_le_bytes());
            n += 1;
        }
        out.extend(std::iter::repeat_n(0u8, 4 * (width - n)));
    }
    out
}

/// Magic, version 1.0, header length, header dict padded with spaces to a 64-byte boundary.
fn npy_header(dict: &str) -> Vec<u8> {
    let mut h = dict.to_string();
    let unpadded = 10 + h.len() + 1;
    h.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    out
}

/// Writes the GMR-style NPZ (a zip of `.npy` files, stored uncompressed like `np.savez`).
pub fn write_npz(traj: &Trajectory, path: &Path) -> Result<()> {
    let t = traj.frames.len();
    let n = traj.joint_names.len();
    let entries: Vec<(&str, Vec<u8>)> = vec![
        ("fps", npy_f64(&[], std::iter::once(traj.fps))),
        (
            "root_pos",
            npy_f64(&[t, 3], traj.frames.iter().flat_map(|f| f.root.position)),
        ),
        (
            "root_rot",
            npy_f64(&[t, 4], traj.frames.iter().flat_map(|f| f.root.orientation)),
        ),
        (
            "dof_pos",
            npy_f64(
                &[t, n],
                traj.frames.iter().flat_map(|f| f.positions.iter().copied()),
            ),
        ),
        ("joint_names", npy_strings(&traj.joint_names)),
    ];
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in entries {
        zip.start_file(format!("{name}.npy"), opts)?;
        zip.write_all(&bytes)?;
    }
    let bytes = zip.finish().context("writing the npz")?.into_inner();
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_headers_are_64_byte_aligned_and_parse() {
        let a = npy_f64(&[2, 3], (0..6).map(|i| i as f64));
        let hl = u16::from_le_bytes([a[8], a[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(a.len(), 10 + hl + 48);
        let h = std::str::from_utf8(&a[10..10 + hl]).unwrap();
        assert!(h.contains("'shape': (2, 3)") && h.ends_with('\n'));
        let s = npy_strings(&["ab".into(), "c".into()]);
        let hl = u16::from_le_bytes([s[8], s[9]]) as usize;
        assert!(std::str::from_utf8(&s[10..10 + hl])
            .unwrap()
            .contains("'<U2'"));
        assert_eq!(&s[10 + hl..10 + hl + 4], &[b'a', 0, 0, 0]);
        assert_eq!(s.len(), 10 + hl + 16);
    }
}
