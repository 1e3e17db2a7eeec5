//! What the benches share: the motion they time and the G1's joint map.
use reindiffuse_core::robot::{JointMap, Target};
use std::path::Path;

// The repository's root and the reference data, as the tests find them.
#[allow(dead_code)] // the benches read the reference data through `repo`, not `shared`
#[path = "../../tests/common/shared.rs"]
mod shared;
use shared::repo;

/// The benches' motion, 196 frames at 20 fps: MDM's running_in_circle_0 from ../shared when
/// present, else the rest pose swaying.
pub fn motion() -> ndarray::Array3<f32> {
    let p = repo().join("../shared/reference/mdm_outputs/running_in_circle_0.npy");
    if let Ok(a) = ndarray_npy::read_npy::<_, ndarray::Array3<f32>>(&p) {
        return a;
    }
    eprintln!("(../shared absent: using the rest pose swaying, 196 frames)");
    let sk = &reindiffuse_core::motion::skeleton::T2M;
    let off = sk.offsets_m();
    let mut a = ndarray::Array3::<f32>::zeros((196, 22, 3));
    for t in 0..196 {
        for c in 0..22 {
            let base = match sk.parents[c] {
                Some(p) => [a[[t, p, 0]], a[[t, p, 1]], a[[t, p, 2]]],
                None => [0.0, 0.92, 0.02 * t as f32],
            };
            let s = (t as f32 * 0.3).sin() * 0.05;
            for k in 0..3 {
                a[[t, c, k]] = base[k]
                    + off[c][k]
                    + if k == 2 && c > 0 {
                        s * off[c][1].abs()
                    } else {
                        0.0
                    };
            }
        }
    }
    a
}

/// Its first 4 s (80 frames at 20 fps: 196 frames at 50 Hz, a goal's length).
pub fn four_s() -> ndarray::Array3<f32> {
    motion().slice(ndarray::s![..80, .., ..]).to_owned()
}

/// The Unitree G1 through `urdf/g1.yaml`.
pub fn g1() -> Target {
    let map = repo().join("urdf/g1.yaml");
    Target::Mapped(Box::new(JointMap::load(Path::new(&map)).unwrap()))
}
