//! `.npy` input/output through `ndarray-npy` (no hand parser). Reads accept float32 and float64
//! (HumanML3D ships both); writes are float32 and atomic (temporary file, then rename).
use anyhow::{bail, Context, Result};
use ndarray::ArrayD;
use ndarray_npy::{ReadNpyError, ReadNpyExt, WriteNpyExt};
use std::io::{BufWriter, Write};
use std::path::Path;

/// Reads an `.npy` file of float32 or float64 values as `f32`.
///
/// Errors name the file and the problem: missing, empty, not an npy file, a dtype that is not
/// a float, or a truncated payload.
pub fn read_npy(path: impl AsRef<Path>) -> Result<ArrayD<f32>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    if bytes.is_empty() {
        bail!("{}: empty file (expected an .npy array)", path.display());
    }
    if !bytes.starts_with(b"\x93NUMPY") {
        bail!("{}: not an .npy file (missing the \\x93NUMPY magic)", path.display());
    }
    let parsed = match ArrayD::<f32>::read_npy(&bytes[..]) {
        Err(ReadNpyError::WrongDescriptor(_)) => {
            ArrayD::<f64>::read_npy(&bytes[..]).map(|a| a.mapv(|x| x as f32))
        }
        other => other,
    };
    parsed.map_err(|e| match e {
        ReadNpyError::WrongDescriptor(d) => {
            anyhow::anyhow!("{}: unsupported dtype {d} (expected float32 or float64)", path.display())
        }
        e => anyhow::anyhow!("{}: malformed .npy file: {e}", path.display()),
    })
}

/// Reads a `[N, D]` matrix (float32 or float64) such as a set of embeddings.
pub fn read_matrix(path: impl AsRef<Path>) -> Result<ndarray::Array2<f32>> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    let shape = a.shape().to_vec();
    a.into_dimensionality::<ndarray::Ix2>()
        .map_err(|_| anyhow::anyhow!("{}: expected a 2-d [N, D] array, got shape {shape:?}", path.display()))
}

/// Writes `array` as a float32 `.npy` file: to a temporary file next to `path`, then renamed, so a
/// reader never sees a half-written file.
pub fn write_npy(path: impl AsRef<Path>, array: &ArrayD<f32>) -> Result<()> {
    let path = path.as_ref();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("{}: cannot create a temporary file in {}", path.display(), dir.display()))?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        // `write_npy` needs standard layout; `as_standard_layout` copies only when needed.
        array
            .as_standard_layout()
            .write_npy(&mut w)
            .with_context(|| format!("{}: cannot write npy data", path.display()))?;
        w.flush().with_context(|| format!("{}: cannot write", path.display()))?;
    }
    tmp.persist(path).with_context(|| format!("{}: cannot rename the temporary file into place", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, IxDyn};

    #[test]
    fn round_trips_and_reads_f64() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let a = array![[1.5f32, -2.0], [3.0, 4.25]].into_dyn();
        write_npy(&p, &a).unwrap();
        assert_eq!(read_npy(&p).unwrap(), a);
        // Only the target file remains (the temporary one was renamed).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        let p64 = dir.path().join("b.npy");
        let b = ArrayD::<f64>::from_shape_vec(IxDyn(&[3]), vec![0.1, 0.2, 1e10]).unwrap();
        b.write_npy(std::fs::File::create(&p64).unwrap()).unwrap();
        let r = read_npy(&p64).unwrap();
        assert_eq!(r.shape(), &[3]);
        assert!((r[1] - 0.2).abs() < 1e-7 && r[2] == 1e10);
    }

    #[test]
    fn bad_files_are_named_and_explained() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &[u8], &str); 3] = [
            ("empty.npy", b"", "empty file"),
            ("text.npy", b"hello world", "not an .npy file"),
            ("trunc.npy", b"\x93NUMPY\x01\x00", "malformed"),
        ];
        for (name, bytes, want) in cases {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = format!("{:#}", read_npy(&p).unwrap_err());
            assert!(e.contains(name) && e.contains(want), "{e}");
        }
        let p = dir.path().join("ints.npy");
        ArrayD::<i64>::zeros(IxDyn(&[2])).write_npy(std::fs::File::create(&p).unwrap()).unwrap();
        let e = format!("{:#}", read_npy(&p).unwrap_err());
        assert!(e.contains("ints.npy") && e.contains("unsupported dtype"), "{e}");
        let e = format!("{:#}", read_npy(dir.path().join("missing.npy")).unwrap_err());
        assert!(e.contains("missing.npy") && e.contains("cannot read"), "{e}");
    }
}
