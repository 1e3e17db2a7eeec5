//! The kinematic motion classifier on motions whose kind is known: every procedural family
//! (several seeds, the side read from the caption) and the real MDM output in `../shared`.
mod common;
use rand::SeedableRng;
use reindiffuse::eval::kinematic::{
    classify, kinematic_features, Direction, KinematicFeatures, MotionClass, Side,
};
use reindiffuse::motion::io::read_npy;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::synth::{generate_family, generate_twin, Family};

/// The side the captions name (`Both` for both hands or alternating, `Right` when they name none).
fn caption_side(captions: &[String]) -> Side {
    let all = captions
        .join(" ")
        .to_lowercase()
        .replace("counterclockwise", "left")
        .replace("clockwise", "right");
    match (
        all.contains("left"),
        all.contains("right"),
        all.contains("both") || all.contains("alternating"),
    ) {
        (_, _, true) | (true, true, _) => Side::Both,
        (true, false, _) => Side::Left,
        _ => Side::Right,
    }
}

/// The classes a family's motions may get (jogging is slow running: walk or run).
fn expected(fam: Family, side: Side) -> Option<Vec<MotionClass>> {
    use MotionClass::*;
    Some(match fam {
        Family::Walk
        | Family::WalkBackward
        | Family::WalkSideways
        | Family::WalkTurn
        | Family::WalkCircle
        | Family::StepOver => vec![Walk],
        Family::Jog => vec![Walk, Run],
        Family::Run => vec![Run],
        Family::JumpInPlace | Family::JumpForward => vec![Jump],
        Family::Squat | Family::SitStand | Family::PickUp => vec![Crouch],
        Family::Wave => vec![Wave(side)],
        Family::Kick => vec![Kick(side)],
        Family::Punch => vec![Punch(side)],
        Family::TurnInPlace => vec![Turn(side)],
        Family::Idle => vec![Other],
        Family::Sequence => return None,
        Family::Bow => vec![Bow],
        Family::Clap => vec![Clap],
        Family::Salute => vec![Salute(side)],
        Family::Point => vec![Point(side)],
        Family::RaiseArms => vec![Raise(side)],
        Family::HandsOnHips => vec![HandsOnHips],
        Family::ShakeHands => vec![Handshake(side)],
        Family::Throw => vec![Throw(side)],
        Family::MarchInPlace => vec![March],
        Family::StandOnOneLeg => vec![OneLeg(side)],
        Family::Lunge => vec![Lunge(side)],
        Family::Stretch => vec![Stretch],
        Family::CrouchWalk => vec![CrouchWalk],
    })
}

/// Whether a class is one of the added families' (issue 35).
fn is_added_class(c: MotionClass) -> bool {
    Family::ADDED
        .iter()
        .any(|f| f.kinematic_classes().contains(&c.family()))
}

/// The locomotion families' direction and turn: walking backwards goes backwards, side steps go
/// to the side the caption names, turns and circles turn to it, straight walks do not turn.
fn direction_ok(fam: Family, side: Side, k: &KinematicFeatures) -> Result<(), String> {
    let lr = |s: Side| {
        if s == Side::Left {
            Direction::Left
        } else {
            Direction::Right
        }
    };
    let (dir, turn) = (k.travel_direction(), k.turn_side());
    let ok = match fam {
        Family::Walk | Family::Jog | Family::Run => {
            dir == Some(Direction::Forward) && turn.is_none()
        }
        Family::WalkBackward => dir == Some(Direction::Backward) && turn.is_none(),
        Family::WalkSideways => dir == Some(lr(side)) && turn.is_none(),
        Family::WalkTurn | Family::WalkCircle => turn == Some(side),
        _ => true,
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "travel {dir:?}, turn {turn:?} (caption side {side:?})"
        ))
    }
}

#[test]
fn classifies_every_procedural_family() {
    let mut wrong = Vec::new();
    let mut n = 0;
    for fam in Family::EXTENDED {
        for seed in 0..6u64 {
            let mut rng = rand::rngs::StdRng::seed_from_u64(1000 * seed + fam as u64);
            let m = generate_family(fam, &mut rng);
            let texts: Vec<String> = m.captions.iter().map(|c| c.text.clone()).collect();
            let Some(ok) = expected(fam, caption_side(&texts)) else {
                continue;
            };
            let k = kinematic_features(m.joints.view(), &T2M).unwrap();
            let got = classify(&k);
            n += 1;
            if !ok.contains(&got) {
                wrong.push(format!(
                    "{} seed {seed}: {got} (want {ok:?}) {k:?} {:?}",
                    fam.name(),
                    texts.first()
                ));
            }
            if let Err(e) = direction_ok(fam, caption_side(&texts), &k) {
                wrong.push(format!(
                    "{} seed {seed}: {e} {k:?} {:?}",
                    fam.name(),
                    texts.first()
                ));
            }
        }
    }
    assert!(n >= 100, "only {n} motions classified");
    assert!(
        wrong.is_empty(),
        "{} of {n} misclassified:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}

/// Issue 35's bar for the added families' rules: on the generator's own motions of each added
/// family, both sides (every motion and its mirrored twin), the classifier names the family and
/// the side the captions name in at least 95 % (here: all but at most one of 40 per family).
#[test]
fn names_every_added_family_and_side() {
    const PER_FAMILY: u64 = 20;
    let mut report = Vec::new();
    let mut worst = 1.0f64;
    for fam in Family::ADDED {
        let (mut right, mut n, mut sides) = (0, 0, std::collections::BTreeSet::new());
        for i in 0..PER_FAMILY {
            for mirror in [false, true] {
                let m = generate_twin(35, i, &[fam], mirror);
                let texts: Vec<String> = m.captions.iter().map(|c| c.text.clone()).collect();
                let side = caption_side(&texts);
                let want = expected(fam, side).unwrap();
                let k = kinematic_features(m.joints.view(), &T2M).unwrap();
                let got = classify(&k);
                n += 1;
                sides.insert(format!("{side:?}"));
                if want.contains(&got) {
                    right += 1;
                } else {
                    report.push(format!(
                        "{} {i} mirror {mirror}: {got} (want {want:?}) {:?}\n    {k:?}",
                        fam.name(),
                        texts.first()
                    ));
                }
            }
        }
        let rate = right as f64 / n as f64;
        worst = worst.min(rate);
        println!("{:16} {right}/{n} right, sides {sides:?}", fam.name());
        assert!(
            rate >= 0.95,
            "{}: {right}/{n}\n{}",
            fam.name(),
            report.join("\n")
        );
    }
    println!("worst {worst:.3}\n{}", report.join("\n"));
}

/// The added rules do not fire on the default corpus's families: 30 motions of each (and their
/// twins) are never named an added family.
#[test]
fn default_families_are_not_named_added_ones() {
    let mut wrong = Vec::new();
    let mut n = 0;
    for fam in Family::ALL {
        for i in 0..30u64 {
            for mirror in [false, true] {
                let m = generate_twin(77, i, &[fam], mirror);
                let k = kinematic_features(m.joints.view(), &T2M).unwrap();
                let got = classify(&k);
                n += 1;
                if is_added_class(got) {
                    wrong.push(format!(
                        "{} {i} mirror {mirror}: {got} {:?}\n    {k:?}",
                        fam.name(),
                        m.captions.first().map(|c| &c.text)
                    ));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {n} named an added family:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}

#[test]
fn real_mdm_running_motion_is_locomotion() {
    let Some(path) = common::shared("reference/mdm_outputs/running_in_circle_0.npy") else {
        return;
    };
    let j = read_npy(&path).unwrap();
    let j = j.into_dimensionality::<ndarray::Ix3>().unwrap();
    let got = classify(&kinematic_features(j.view(), &T2M).unwrap());
    assert!(
        matches!(got, MotionClass::Run | MotionClass::Walk),
        "running in a circle classified as {got}"
    );
}

#[test]
fn bad_input_is_an_error() {
    let one = ndarray::Array3::<f32>::zeros((1, 22, 3));
    assert!(kinematic_features(one.view(), &T2M).is_err());
    let mut nan = ndarray::Array3::<f32>::zeros((10, 22, 3));
    nan[[3, 4, 1]] = f32::NAN;
    assert!(kinematic_features(nan.view(), &T2M)
        .unwrap_err()
        .to_string()
        .contains("NaN"));
    let wrong = ndarray::Array3::<f32>::zeros((10, 21, 3));
    assert!(kinematic_features(wrong.view(), &T2M).is_err());
}
