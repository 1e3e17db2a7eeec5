//! Retargeting the synthetic corpus: FK from the URDF reproduces every family's 22 joints within
//! the bound (mean < 1 cm, max < 3 cm).
use rand::SeedableRng;
use reindiffuse::robot::{retarget, Humanoid};
use reindiffuse::synth::{families::Family, generate_family};

#[test]
fn fk_reproduces_every_corpus_family() {
    let h = Humanoid::t2m();
    for (i, fam) in Family::ALL.into_iter().enumerate() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(100 + i as u64);
        let m = generate_family(fam, &mut rng);
        let traj = retarget(&h, m.joints.view(), 20.0).unwrap();
        let e = &traj.fk_error;
        assert!(
            e.mean_m < 0.01 && e.max_m < 0.03,
            "{}: FK error mean {:.4} m, max {:.4} m at {:?}",
            fam.name(),
            e.mean_m,
            e.max_m,
            e.max_at
        );
        assert_eq!(traj.frames.len(), m.joints.shape()[0]);
    }
}
