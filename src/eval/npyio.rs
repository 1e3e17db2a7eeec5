//! Reading `.npy` arrays as f32 whatever their float type (the evaluation inputs come from numpy
//! as float32 or float64). Errors name the file.
use anyhow::{bail, Context, Result};
use ndarray::{ArrayD, Ix2};
use ndarray_npy::ReadNpyExt;
use std::path::Path;

/// Reads an f32 or f64 `.npy` file as an f32 array.
pub fn read_f32(path: &Path) -> Result<ArrayD<f32>> {
    let open = || std::fs::File::open(path).with_context(|| format!("opening {}", path.display()));
    if let Ok(a) = ArrayD::<f32>::read_npy(open()?) {
        return Ok(a);
    }
    match ArrayD::<f64>::read_npy(open()?) {
        Ok(a) => Ok(a.mapv(|v| v as f32)),
        Err(e) => bail!("{}: not an f32/f64 .npy array: {e}", path.display()),
    }
}

/// Reads a `[N, D]` matrix (f32 or f64) as f32.
pub fn read_matrix(path: &Path) -> Result<ndarray::Array2<f32>> {
    let a = read_f32(path)?;
    let shape = a.shape().to_vec();
    a.into_dimensionality::<Ix2>().map_err(|_| {
        anyhow::anyhow!(
            "{}: expected a 2-d [N, D] array, got shape {shape:?}",
            path.display()
        )
    })
}

/// Writes an f32 array to `path` atomically (temporary file, then rename).
pub fn write_f32(path: &Path, a: &ArrayD<f32>) -> Result<()> {
    use ndarray_npy::WriteNpyExt;
    let tmp = tmp_path(path);
    let f = std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    a.write_npy(std::io::BufWriter::new(f))
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}

/// Sibling temporary path used for atomic writes.
pub fn tmp_path(path: &Path) -> std::path::PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// Writes bytes atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}
