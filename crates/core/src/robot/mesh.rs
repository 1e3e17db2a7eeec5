//! STL meshes (binary and ASCII), read just far enough to build convex collision hulls.

use anyhow::{bail, Context, Result};
use rapier3d::parry::math::Vector;
use std::path::Path;

/// Vertices of an STL file, each coordinate multiplied by `scale`.
pub fn read_stl_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let raw = parse_stl(&bytes).with_context(|| format!("parsing STL {}", path.display()))?;
    Ok(raw
        .into_iter()
        .map(|v| [v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]])
        .collect())
}

/// The vertices of the convex hull of an STL mesh (parry's quickhull), metres.
pub fn hull_points(path: &Path, scale: [f64; 3]) -> Result<Vec<[f64; 3]>> {
    let v = read_stl_vertices(path, scale)?;
    let pts: Vec<Vector> = v
        .iter()
        .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect();
    if pts.len() < 4 {
        bail!("{}: {} vertices, a hull needs 4", path.display(), pts.len());
    }
    let (hull, _) = rapier3d::parry::transformation::convex_hull(&pts);
    Ok(hull
        .iter()
        .map(|p| [p.x as f64, p.y as f64, p.z as f64])
        .collect())
}

/// Binary STL: 80-byte header, u32 triangle count, 50 bytes per triangle (normal, 3 vertices,
/// attribute). ASCII STL: `vertex x y z` lines. Binary files may also start with "solid", so the
/// size decides.
fn parse_stl(b: &[u8]) -> Result<Vec<[f64; 3]>> {
    if b.len() >= 84 {
        let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
        if b.len() == 84 + 50 * n {
            let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as f64;
            let mut out = Vec::with_capacity(3 * n);
            for t in 0..n {
                let base = 84 + 50 * t + 12;
                for k in 0..3 {
                    let o = base + 12 * k;
                    out.push([f(o), f(o + 4), f(o + 8)]);
                }
            }
            return Ok(out);
        }
    }
    let text = std::str::from_utf8(b).context("neither binary STL (size) nor ASCII")?;
    if !text.trim_start().starts_with("solid") {
        bail!("neither binary STL (size) nor ASCII (no `solid`)");
    }
    let mut out = Vec::new();
    for line in text.lines() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let c: Vec<f64> = w.map(str::parse).collect::<Result<_, _>>()?;
            if c.len() != 3 {
                bail!("bad vertex line `{line}`");
            }
            out.push([c[0], c[1], c[2]]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_and_ascii_stl_give_the_same_vertices() {
        let tri = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]];
        let mut bin = vec![0u8; 80];
        bin.extend(1u32.to_le_bytes());
        bin.extend([0u8; 12]);
        for v in tri {
            for c in v {
                bin.extend(c.to_le_bytes());
            }
        }
        bin.extend([0u8; 2]);
        let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n\
                     vertex 0 2 0.5\nendloop\nendfacet\nendsolid t\n";
        let a = parse_stl(&bin).unwrap();
        let b = parse_stl(ascii.as_bytes()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a[2], [0.0, 2.0, 0.5]);
        assert!(parse_stl(b"solid x\nvertex 1 2\n").is_err());
        assert!(parse_stl(&bin[..100]).is_err());
    }
}
