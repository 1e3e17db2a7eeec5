//! Quality bar of the procedural corpus, measured with the project's own metrics on a few
//! motions of every family: exact bone lengths, no joint faster than 12 m/s, skate ratio,
//! penetration and clipping, and the joints -> features -> joints round trip.
use ndarray::{s, Array3};
use rand::SeedableRng;
use reindiffuse::eval::physical::physical_metrics;
use reindiffuse::motion::process::joints_to_features;
use reindiffuse::motion::recover::recover_from_ric;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::synth::quality::kinematics;
use reindiffuse::synth::{generate_family, generate_twin, Family};
use tch::{Kind, Tensor};

fn round_trip_err(joints: &Array3<f32>) -> f64 {
    let f = joints_to_features(joints, &T2M).unwrap();
    let (t, d) = f.dim();
    let x = Tensor::from_slice(f.as_slice().unwrap()).reshape([t as i64, d as i64]);
    let r = recover_from_ric(&x, &T2M)
        .to_kind(Kind::Float)
        .reshape([-1]);
    let r = Vec::<f32>::try_from(r).unwrap();
    let orig = joints.slice(s![..t, .., ..]);
    orig.iter()
        .zip(&r)
        .map(|(a, b)| (a - b).abs() as f64)
        .fold(0.0, f64::max)
}

#[test]
fn every_family_meets_the_quality_bar() {
    let per_family = 3;
    let mut skate_sum = 0.0;
    let mut n = 0;
    for fam in Family::EXTENDED {
        for k in 0..per_family {
            let mut rng = rand::rngs::StdRng::seed_from_u64(1000 + k as u64 * 7919 + fam as u64);
            let m = generate_family(fam, &mut rng);
            let (t, j, _) = m.joints.dim();
            assert_eq!(j, 22);
            assert!((41..=197).contains(&t), "{} frames {t}", fam.name());
            let kin = kinematics(m.joints.view(), &T2M);
            let phys = physical_metrics(m.joints.view(), &T2M);
            let rt = round_trip_err(&m.joints);
            println!(
                "{:14} T={t:3} bone_err={:.1e} speed={:5.2} miny={:+.4} skate={:.3} pen={:.4} clip={:.4} float={:.2} rt={:.1e}  {}",
                fam.name(), kin.bone_err_max_m, kin.max_speed_m_s, kin.min_y_m, phys.skate_ratio,
                phys.penetrate_m, phys.clip_m, phys.float_m, rt, m.captions[0].text
            );
            assert!(
                kin.bone_std_max_m < 1e-3,
                "{}: bone std {}",
                fam.name(),
                kin.bone_std_max_m
            );
            assert!(
                kin.bone_err_max_m < 1e-4,
                "{}: bone error {}",
                fam.name(),
                kin.bone_err_max_m
            );
            assert!(
                kin.max_speed_m_s < 12.0,
                "{}: speed {}",
                fam.name(),
                kin.max_speed_m_s
            );
            assert_eq!(phys.penetrate_m, 0.0, "{}", fam.name());
            assert_eq!(phys.clip_m, 0.0, "{}", fam.name());
            assert!(
                phys.skate_ratio <= 0.15,
                "{}: skate {}",
                fam.name(),
                phys.skate_ratio
            );
            assert!(rt < 1e-3, "{}: round trip {rt}", fam.name());
            assert!(m.captions.len() >= 3);
            skate_sum += phys.skate_ratio;
            n += 1;
        }
    }
    let mean = skate_sum / n as f64;
    println!("mean skate ratio {mean:.4}");
    assert!(mean <= 0.06, "mean skate ratio {mean}");
}

/// The families robot users asked for (issue 35) as clean as the rest, on both sides: 12
/// motions of each and their mirrored twins, none with a skating, penetrating or clipping foot
/// (a planted foot never moves, a lifted one rises above the contact band before it travels),
/// every bone its skeleton length, no joint faster than 12 m/s.
#[test]
fn added_families_are_clean_on_both_sides() {
    let mut worst_skate = 0.0f64;
    for fam in Family::ADDED {
        for i in 0..12u64 {
            for mirror in [false, true] {
                let m = generate_twin(5, i, &[fam], mirror);
                let kin = kinematics(m.joints.view(), &T2M);
                let phys = physical_metrics(m.joints.view(), &T2M);
                let what = format!("{} {i} mirror {mirror}: {}", fam.name(), m.captions[0].text);
                assert!(
                    kin.bone_err_max_m < 1e-4,
                    "{what}: bone error {}",
                    kin.bone_err_max_m
                );
                assert!(
                    kin.max_speed_m_s < 12.0,
                    "{what}: speed {}",
                    kin.max_speed_m_s
                );
                assert!(kin.min_y_m >= -1e-6, "{what}: lowest joint {}", kin.min_y_m);
                assert_eq!(phys.penetrate_m, 0.0, "{what}");
                assert_eq!(phys.clip_m, 0.0, "{what}");
                assert_eq!(phys.skate_ratio, 0.0, "{what}: skate");
                worst_skate = worst_skate.max(phys.skate_ratio);
            }
        }
    }
    println!("worst skate ratio {worst_skate}");
}
