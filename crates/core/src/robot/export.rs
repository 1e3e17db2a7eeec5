//! Trajectory files that tracking pipelines load as they are:
//! - [`write_csv`]: the Unitree LAFAN1 G1 / BeyondMimic CSV, **headerless** (BeyondMimic's
//!   `scripts/csv_to_npz.py` reads it with `np.loadtxt(file, delimiter=",")`, no `skiprows`):
//!   one row per frame, root `x y z`, root quaternion `x y z w`, then the joint positions in URDF
//!   movable-joint order. A CSV has no room for the rate, so a JSON sidecar `F.json` beside it
//!   says it (`fps`, `joint_names`, `columns`, `frames`, `consumer_hint`), and [`csv_rate_note`]
//!   gives the line the CLI prints (`csv_to_npz.py --input_fps 50`);
//! - [`write_gmr_pickle`]: GMR's robot motion pickle (YanjieZe/GMR,
//!   `general_motion_retargeting/data_loader.py::load_robot_motion`): a pickled dict with `fps`
//!   (a Python int when the rate is integral, else a float), `root_pos` `[T, 3]`, `root_rot`
//!   `[T, 4]` **xyzw**, `dof_pos` `[T, n]` (numpy float64 arrays) and `local_body_pos`,
//!   `link_body_list` both `None` (as GMR's own `scripts/smplx_to_robot.py` leaves them when it
//!   has no body positions);
//! - [`write_npz`]: the project's own NPZ (GMR-like keys plus `joint_names`, *not* GMR's format:
//!   GMR reads pickles).

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::retarget::Trajectory;
use crate::motion::io::write_atomic;

/// The CSV's first seven columns: root position, root quaternion xyzw (LAFAN1 / BeyondMimic).
pub const CSV_ROOT_COLUMNS: [&str; 7] = [
    "root_x", "root_y", "root_z", "root_qx", "root_qy", "root_qz", "root_qw",
];

/// How close to an integer a rate must be for BeyondMimic's integer `--input_fps` to replay it
/// at its own speed, Hz.
const INTEGER_RATE_TOLERANCE_HZ: f64 = 1e-9;

/// The rate of `traj` as BeyondMimic's `csv_to_npz.py --input_fps` (an `int` argument) takes it:
/// `Some(n)` when the rate is an integer.
pub fn integer_rate(fps: f64) -> Option<u32> {
    let r = fps.round();
    ((fps - r).abs() < INTEGER_RATE_TOLERANCE_HZ && r >= 1.0 && r <= u32::MAX as f64)
        .then_some(r as u32)
}

/// What the user must tell BeyondMimic about a CSV at `fps`: the note printed after the file name
/// (`50 Hz: csv_to_npz.py --input_fps 50`) and, when the rate is not an integer (the script's
/// `--input_fps` is an `int`, so the replay would run at the wrong speed), a warning.
pub fn csv_rate_note(fps: f64) -> (String, Option<String>) {
    match integer_rate(fps) {
        Some(n) => (format!("{n} Hz: csv_to_npz.py --input_fps {n}"), None),
        None => (
            format!("{fps} Hz: not an integer, csv_to_npz.py's --input_fps is an int"),
            Some(format!(
                "the CSV's rate {fps} Hz is not an integer: BeyondMimic's csv_to_npz.py takes \
                 an integer --input_fps and would replay it at the wrong speed; retarget with an \
                 integer --rate (e.g. --rate {})",
                fps.round().max(1.0)
            )),
        ),
    }
}

/// The command BeyondMimic (HybridRobotics/whole_body_tracking) converts the CSV with.
fn csv_consumer_hint(path: &Path, fps: f64) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "motion".into());
    let file = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match integer_rate(fps) {
        Some(n) => format!(
            "BeyondMimic (whole_body_tracking): python scripts/csv_to_npz.py --input_file {file} \
             --input_fps {n} --output_name {stem} --headless"
        ),
        None => format!(
            "BeyondMimic's csv_to_npz.py takes an integer --input_fps: this file is at {fps} Hz, \
             retarget with an integer --rate first"
        ),
    }
}

/// The sidecar of a CSV: `F.json` beside `F` (`X_g1.csv` -> `X_g1.csv.json`, so it never
/// collides with the trajectory's own `X_g1.json`).
pub fn csv_sidecar_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// The CSV's columns: [`CSV_ROOT_COLUMNS`] then the joint names.
pub fn csv_columns(traj: &Trajectory) -> Vec<String> {
    CSV_ROOT_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(traj.joint_names.iter().cloned())
        .collect()
}

/// Writes the LAFAN1 / BeyondMimic CSV (headerless unless `header`: a row naming the columns,
/// which BeyondMimic's loader cannot read) and its JSON sidecar (`F.json`). Values are written in
/// Rust's shortest round-trip form, so they parse back to TRAJ.json's f64 values exactly.
pub fn write_csv(traj: &Trajectory, path: &Path, header: bool) -> Result<()> {
    let columns = csv_columns(traj);
    let mut s = String::new();
    if header {
        s.push_str(&columns.join(","));
        s.push('\n');
    }
    for f in &traj.frames {
        let vals = f
            .root
            .position
            .iter()
            .chain(&f.root.orientation)
            .chain(&f.positions);
        let row: Vec<String> = vals.map(|v| format!("{v}")).collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())?;
    let sidecar = serde_json::json!({
        "fps": traj.fps,
        "joint_names": traj.joint_names,
        "columns": columns,
        "frames": traj.frames.len(),
        "header": header,
        "quaternion": "xyzw",
        "consumer_hint": csv_consumer_hint(path, traj.fps),
    });
    write_atomic(
        csv_sidecar_path(path),
        serde_json::to_string_pretty(&sidecar)?.as_bytes(),
    )
    .with_context(|| format!("writing the sidecar of {}", path.display()))
}

/// The note printed after a GMR pickle's name.
pub fn gmr_rate_note(fps: f64) -> String {
    match integer_rate(fps) {
        Some(n) => format!("{n} Hz: GMR load_robot_motion, fps {n}"),
        None => format!("{fps} Hz: GMR load_robot_motion, fps {fps}"),
    }
}

/// A pickle stream (protocol 3, as `pickle.dumps(..., protocol=3)` writes it, without the memo,
/// which the format makes optional) of a dict of GMR's motion: numpy arrays are pickled as numpy
/// pickles them (`ndarray.__reduce__`: `numpy.core.multiarray._reconstruct(ndarray, (0,), b'b')`
/// then `BUILD` with `(1, shape, dtype('f8'), False, raw bytes)`). The module path
/// `numpy.core.multiarray` is numpy 1.x's, which numpy 2.x keeps importable without a warning
/// "to support old pickle files" (numpy/core/multiarray.py): both load it.
struct Pickler {
    out: Vec<u8>,
}

impl Pickler {
    // Opcodes (CPython Lib/pickle.py).
    const PROTO: u8 = 0x80;
    const EMPTY_DICT: u8 = b'}';
    const MARK: u8 = b'(';
    const SETITEMS: u8 = b'u';
    const STOP: u8 = b'.';
    const BINUNICODE: u8 = b'X';
    const BININT: u8 = b'J';
    const BININT1: u8 = b'K';
    const BININT2: u8 = b'M';
    const BINFLOAT: u8 = b'G';
    const NONE: u8 = b'N';
    const NEWTRUE: u8 = 0x88;
    const NEWFALSE: u8 = 0x89;
    const GLOBAL: u8 = b'c';
    const TUPLE: u8 = b't';
    const TUPLE1: u8 = 0x85;
    const TUPLE2: u8 = 0x86;
    const TUPLE3: u8 = 0x87;
    const REDUCE: u8 = b'R';
    const BUILD: u8 = b'b';
    const SHORT_BINBYTES: u8 = b'C';
    const BINBYTES: u8 = b'B';

    fn new() -> Self {
        Pickler {
            out: vec![Self::PROTO, 3],
        }
    }

    fn op(&mut self, op: u8) {
        self.out.push(op);
    }

    fn str(&mut self, s: &str) {
        self.op(Self::BINUNICODE);
        self.out.extend((s.len() as u32).to_le_bytes());
        self.out.extend(s.as_bytes());
    }

    fn int(&mut self, v: i64) -> Result<()> {
        match v {
            0..=0xff => {
                self.op(Self::BININT1);
                self.out.push(v as u8);
            }
            0x100..=0xffff => {
                self.op(Self::BININT2);
                self.out.extend((v as u16).to_le_bytes());
            }
            _ => {
                let v = i32::try_from(v).context("an integer beyond 32 bits in a pickle")?;
                self.op(Self::BININT);
                self.out.extend(v.to_le_bytes());
            }
        }
        Ok(())
    }

    fn float(&mut self, v: f64) {
        self.op(Self::BINFLOAT);
        self.out.extend(v.to_be_bytes());
    }

    fn bytes(&mut self, b: &[u8]) {
        if b.len() < 256 {
            self.op(Self::SHORT_BINBYTES);
            self.out.push(b.len() as u8);
        } else {
            self.op(Self::BINBYTES);
            self.out.extend((b.len() as u32).to_le_bytes());
        }
        self.out.extend(b);
    }

    fn global(&mut self, module: &str, name: &str) {
        self.op(Self::GLOBAL);
        self.out.extend(format!("{module}\n{name}\n").as_bytes());
    }

    /// A C-order float64 numpy array of `shape`.
    fn array_f64(&mut self, shape: &[usize], data: impl Iterator<Item = f64>) -> Result<()> {
        let mut raw = Vec::with_capacity(8 * shape.iter().product::<usize>());
        for v in data {
            raw.extend(v.to_le_bytes());
        }
        anyhow::ensure!(
            raw.len() == 8 * shape.iter().product::<usize>(),
            "array of shape {shape:?} got {} values",
            raw.len() / 8
        );
        self.global("numpy.core.multiarray", "_reconstruct");
        self.global("numpy", "ndarray");
        self.int(0)?;
        self.op(Self::TUPLE1);
        self.bytes(b"b");
        self.op(Self::TUPLE3);
        self.op(Self::REDUCE);
        // State: (version 1, shape, dtype, is_fortran, raw data).
        self.op(Self::MARK);
        self.int(1)?;
        if !(1..=3).contains(&shape.len()) {
            self.op(Self::MARK);
        }
        for &d in shape {
            self.int(d as i64)?;
        }
        self.op(match shape.len() {
            1 => Self::TUPLE1,
            2 => Self::TUPLE2,
            3 => Self::TUPLE3,
            _ => Self::TUPLE,
        });
        // dtype('f8', align=False, copy=True) with its state (3, '<', None, None, None, -1, -1,
        // 0), as numpy's `arraydescr_reduce` writes it.
        self.global("numpy", "dtype");
        self.str("f8");
        self.op(Self::NEWFALSE);
        self.op(Self::NEWTRUE);
        self.op(Self::TUPLE3);
        self.op(Self::REDUCE);
        self.op(Self::MARK);
        self.int(3)?;
        self.str("<");
        self.op(Self::NONE);
        self.op(Self::NONE);
        self.op(Self::NONE);
        self.int(-1)?;
        self.int(-1)?;
        self.int(0)?;
        self.op(Self::TUPLE);
        self.op(Self::BUILD);
        self.op(Self::NEWFALSE);
        self.bytes(&raw);
        self.op(Self::TUPLE);
        self.op(Self::BUILD);
        Ok(())
    }
}

/// Writes GMR's robot motion pickle (see the module docs); `pickle.load` with numpy installed
/// gives the dict `load_robot_motion` reads.
pub fn write_gmr_pickle(traj: &Trajectory, path: &Path) -> Result<()> {
    let t = traj.frames.len();
    let n = traj.joint_names.len();
    let mut p = Pickler::new();
    p.op(Pickler::EMPTY_DICT);
    p.op(Pickler::MARK);
    p.str("fps");
    match integer_rate(traj.fps) {
        Some(r) => p.int(r as i64)?,
        None => p.float(traj.fps),
    }
    p.str("root_pos");
    p.array_f64(&[t, 3], traj.frames.iter().flat_map(|f| f.root.position))?;
    p.str("root_rot");
    p.array_f64(&[t, 4], traj.frames.iter().flat_map(|f| f.root.orientation))?;
    p.str("dof_pos");
    p.array_f64(
        &[t, n],
        traj.frames.iter().flat_map(|f| f.positions.iter().copied()),
    )?;
    p.str("local_body_pos");
    p.op(Pickler::NONE);
    p.str("link_body_list");
    p.op(Pickler::NONE);
    p.op(Pickler::SETITEMS);
    p.op(Pickler::STOP);
    write_atomic(path, &p.out).with_context(|| format!("writing {}", path.display()))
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

/// Writes the project's own NPZ (a zip of `.npy` files, stored uncompressed like `np.savez`):
/// `fps` (scalar), `root_pos` `[T, 3]`, `root_rot` `[T, 4]` xyzw, `dof_pos` `[T, n]` (float64),
/// `joint_names` `[n]` (unicode). GMR-like keys, but not GMR's format (that is
/// [`write_gmr_pickle`]).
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

    #[test]
    fn rates_are_integers_only_when_they_are() {
        assert_eq!(integer_rate(50.0), Some(50));
        assert_eq!(integer_rate(29.97), None);
        assert_eq!(integer_rate(0.0), None);
        assert!(csv_rate_note(50.0).0.contains("--input_fps 50"));
        let (note, warn) = csv_rate_note(29.97);
        assert!(note.contains("not an integer") && warn.unwrap().contains("--rate 30"));
    }

    /// The bytes of a pickled `(2, 3)` float64 array, opcode for opcode as numpy 2.4's
    /// `pickle.dumps(np.arange(6.).reshape(2, 3), protocol=3)` without its `BINPUT` memo
    /// entries and with numpy 1.x's module path.
    #[test]
    fn arrays_are_pickled_as_numpy_pickles_them() {
        let mut p = Pickler::new();
        p.array_f64(&[2, 3], (0..6).map(|i| i as f64)).unwrap();
        let mut want: Vec<u8> = b"\x80\x03cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\n\
            K\x00\x85C\x01b\x87R(K\x01K\x02K\x03\x86cnumpy\ndtype\nX\x02\x00\x00\x00f8\x89\x88\x87R\
            (K\x03X\x01\x00\x00\x00<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89C\x30"
            .to_vec();
        for i in 0..6 {
            want.extend((i as f64).to_le_bytes());
        }
        want.extend(b"tb");
        assert_eq!(p.out, want);
    }
}
