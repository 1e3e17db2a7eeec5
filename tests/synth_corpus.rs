//! The corpus on disk: HumanML3D layout read back by the project's dataset reader, features
//! that recover the written joints, Mean/Std with HumanML3D's group weighting, determinism,
//! and clean failures on bad input.
use reindiffuse::motion::dataset::{read_captions, Dataset, Split};
use reindiffuse::motion::features::FeatureLayout;
use reindiffuse::motion::io::read_npy;
use reindiffuse::motion::recover::recover_from_ric;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::synth::corpus::{parse_families, write_corpus, CorpusOptions, Manifest};
use reindiffuse::synth::Family;
use std::path::Path;
use tch::{Kind, Tensor};

fn opts(out: &Path, count: usize, seed: u64) -> CorpusOptions {
    CorpusOptions {
        out: out.to_path_buf(),
        count,
        seed,
        families: Family::ALL.to_vec(),
        force: false,
        progress: false,
        mirror: false,
        paraphrases: 0,
        hold_out: Default::default(),
    }
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

#[test]
fn corpus_has_humanml3d_layout_and_round_trips() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("corpus");
    let m = write_corpus(&opts(&out, 40, 7)).unwrap();
    assert!(leftovers(tmp.path()).is_empty());
    let manifest: Manifest =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest.count, 40);
    assert_eq!(manifest.family_counts.values().sum::<usize>(), 40);
    assert_eq!(m.splits["all"], 40);
    assert_eq!(m.splits["train"] + m.splits["val"] + m.splits["test"], 40);
    assert_eq!(m.splits["train_val"], m.splits["train"] + m.splits["val"]);
    assert!(manifest.quality.bone_std_max_m < 1e-3);
    assert!(
        manifest.quality.max_joint_speed_m_s < 12.0,
        "{}",
        manifest.quality.max_joint_speed_m_s
    );
    assert_eq!(manifest.quality.penetrate_total_m, 0.0);
    assert_eq!(manifest.quality.clip_total_m, 0.0);
    assert!(manifest.quality.physical_mean.skate_ratio <= 0.06);

    // Every motion: joints and features agree in length, features recover the joints.
    let all = std::fs::read_to_string(out.join("all.txt")).unwrap();
    for name in all.lines() {
        let j = read_npy(out.join("new_joints").join(format!("{name}.npy"))).unwrap();
        let f = read_npy(out.join("new_joint_vecs").join(format!("{name}.npy"))).unwrap();
        assert_eq!(j.shape()[1..], [22, 3]);
        assert_eq!(f.shape()[1], 263);
        assert_eq!(j.shape()[0], f.shape()[0], "{name}");
        let t = f.shape()[0] as i64;
        let x = Tensor::from_slice(f.as_slice().unwrap()).reshape([t, 263]);
        let r = Vec::<f32>::try_from(
            recover_from_ric(&x, &T2M)
                .to_kind(Kind::Float)
                .reshape([-1]),
        )
        .unwrap();
        let err = j
            .iter()
            .zip(&r)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(err < 1e-3, "{name}: round trip {err}");
        let caps = read_captions(&out.join("texts").join(format!("{name}.txt"))).unwrap();
        assert!(caps.len() >= 3, "{name}");
        for c in &caps {
            assert!(
                !c.tokens.is_empty() && c.tokens.iter().all(|t| t.contains('/')),
                "{name}: {:?}",
                c.tokens
            );
        }
    }

    // Std: one value per HumanML3D feature group, computed over train.
    let std = read_npy(out.join("Std.npy")).unwrap();
    let mean = read_npy(out.join("Mean.npy")).unwrap();
    assert_eq!(std.shape(), [263]);
    assert_eq!(mean.shape(), [263]);
    let l = FeatureLayout::of(&T2M);
    for r in [
        l.root_rot_vel,
        l.root_lin_vel,
        l.root_y,
        l.ric,
        l.rot6d,
        l.local_vel,
        l.foot_contact,
    ] {
        let v: Vec<f32> = std.as_slice().unwrap()[r.clone()].to_vec();
        assert!(
            v.iter().all(|x| *x == v[0] && *x > 0.0),
            "group {r:?}: {v:?}"
        );
    }

    // The project's reader takes it unchanged.
    let ds = Dataset::open(&out, Split::Train, &T2M).unwrap();
    assert!(ds.len() >= m.splits["train"], "{} samples", ds.len());
    assert_eq!(ds.skipped, 0);
}

#[test]
fn same_seed_same_corpus_other_seed_differs() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    write_corpus(&opts(&a, 6, 3)).unwrap();
    write_corpus(&opts(&b, 6, 3)).unwrap();
    write_corpus(&opts(&c, 6, 4)).unwrap();
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for f in [
        "new_joints/000003.npy",
        "new_joint_vecs/000005.npy",
        "texts/000001.txt",
        "Std.npy",
        "train.txt",
    ] {
        assert_eq!(read(&a, f), read(&b, f), "{f}");
    }
    assert_ne!(
        read(&a, "new_joints/000003.npy"),
        read(&c, "new_joints/000003.npy")
    );
}

#[test]
fn family_selection_is_respected() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("kicks");
    let mut o = opts(&out, 5, 1);
    o.families = parse_families(Some("kick,wave")).unwrap();
    let m = write_corpus(&o).unwrap();
    assert!(
        m.family_counts.keys().all(|k| k == "kick" || k == "wave"),
        "{:?}",
        m.family_counts
    );
    for name in ["000000", "000004"] {
        let caps = read_captions(&out.join("texts").join(format!("{name}.txt"))).unwrap();
        assert!(
            caps.iter()
                .all(|c| c.text.contains("kick") || c.text.contains("wav")),
            "{:?}",
            caps
        );
    }
}

#[test]
fn bad_input_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let e = parse_families(Some("walk,moonwalk")).unwrap_err();
    assert!(
        format!("{e:#}").contains("unknown family 'moonwalk'"),
        "{e:#}"
    );

    let out = tmp.path().join("zero");
    let e = write_corpus(&opts(&out, 0, 1)).unwrap_err();
    assert!(format!("{e:#}").contains("--count"), "{e:#}");
    assert!(!out.exists());

    // Existing non-empty directory: refused without --force, untouched; replaced with it.
    let out = tmp.path().join("full");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "x").unwrap();
    let e = write_corpus(&opts(&out, 2, 1)).unwrap_err();
    assert!(format!("{e:#}").contains("not empty"), "{e:#}");
    assert!(out.join("keep.txt").exists());
    let mut o = opts(&out, 2, 1);
    o.force = true;
    write_corpus(&o).unwrap();
    assert!(!out.join("keep.txt").exists() && out.join("manifest.json").exists());

    // Unwritable: the parent is a file.
    let file = tmp.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    let e = write_corpus(&opts(&file.join("corpus"), 2, 1)).unwrap_err();
    assert!(format!("{e:#}").contains("afile"), "{e:#}");
    assert!(leftovers(tmp.path()).is_empty());
}

/// `--mirror` writes a twin `M<name>` of every motion into the same split, the same family, the
/// other side: the classifier sees the twin of a left wave wave right, and its captions say so.
#[test]
fn mirrored_twins_take_the_other_side_in_the_same_split() {
    use rand::SeedableRng;
    use reindiffuse::eval::kinematic::{classify_joints, MotionClass, Side};
    use reindiffuse::synth::generate_family_mirrored;
    let mut checked = 0;
    for fam in [Family::Wave, Family::Kick] {
        for seed in 0..8u64 {
            let gen = |mirror| {
                generate_family_mirrored(fam, &mut rand::rngs::StdRng::seed_from_u64(seed), mirror)
            };
            let (a, b) = (gen(false), gen(true));
            let side = |m: &reindiffuse::synth::SynthMotion| match classify_joints(
                m.joints.view(),
                &reindiffuse::motion::skeleton::T2M,
            )
            .unwrap()
            {
                MotionClass::Wave(s) | MotionClass::Kick(s) => s,
                other => panic!("{} seed {seed}: classified {other}", fam.name()),
            };
            let (sa, sb) = (side(&a), side(&b));
            let text = |m: &reindiffuse::synth::SynthMotion| {
                m.captions
                    .iter()
                    .map(|c| c.text.clone())
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            match sa {
                Side::Both => assert_eq!(sb, Side::Both, "{} seed {seed}", fam.name()),
                Side::Left => {
                    assert_eq!(sb, Side::Right, "{} seed {seed}: {}", fam.name(), text(&b));
                    assert!(
                        text(&a).contains("left")
                            && text(&b).contains("right")
                            && !text(&b).contains("left"),
                        "{} / {}",
                        text(&a),
                        text(&b)
                    );
                    checked += 1;
                }
                Side::Right => {
                    assert_eq!(sb, Side::Left, "{} seed {seed}: {}", fam.name(), text(&b));
                    assert!(
                        text(&a).contains("right")
                            && text(&b).contains("left")
                            && !text(&b).contains("right"),
                        "{} / {}",
                        text(&a),
                        text(&b)
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 8, "only {checked} one-sided pairs");

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let m = write_corpus(&CorpusOptions {
        mirror: true,
        ..opts(&out, 10, 4)
    })
    .unwrap();
    assert_eq!(m.count, 20);
    for split in ["train", "val", "test"] {
        let names = std::fs::read_to_string(out.join(format!("{split}.txt"))).unwrap();
        let names: Vec<&str> = names.lines().collect();
        for n in &names {
            let twin = n
                .strip_prefix('M')
                .map(str::to_string)
                .unwrap_or(format!("M{n}"));
            assert!(
                names.contains(&twin.as_str()),
                "{split}: {n} without its twin {twin}"
            );
            assert_eq!(m.families[*n], m.families[&twin]);
        }
    }
    assert!(out.join("new_joint_vecs/M000003.npy").exists());
}

/// `--paraphrases`: the same motions, Mean/Std, splits and test captions as without it; each
/// train / val motion keeps its generator captions and gains paraphrases of them.
#[test]
fn paraphrases_add_train_captions_and_change_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, para) = (dir.path().join("plain"), dir.path().join("para"));
    write_corpus(&opts(&plain, 40, 2)).unwrap();
    let m = write_corpus(&CorpusOptions {
        paraphrases: 1,
        ..opts(&para, 40, 2)
    })
    .unwrap();
    assert_eq!(m.paraphrases, 1);
    let read = |root: &Path, rel: String| std::fs::read(root.join(rel)).unwrap();
    for f in ["Mean.npy", "Std.npy", "train.txt", "val.txt", "test.txt"] {
        assert_eq!(read(&plain, f.into()), read(&para, f.into()), "{f}");
    }
    let names = |split: &str| -> Vec<String> {
        String::from_utf8(read(&plain, format!("{split}.txt")))
            .unwrap()
            .lines()
            .map(String::from)
            .collect()
    };
    let (mut added, mut sided_kept) = (0, 0);
    for n in names("test") {
        assert_eq!(
            read(&plain, format!("texts/{n}.txt")),
            read(&para, format!("texts/{n}.txt")),
            "test captions of {n}"
        );
    }
    for n in names("train").into_iter().chain(names("val")) {
        assert_eq!(
            read(&plain, format!("new_joint_vecs/{n}.npy")),
            read(&para, format!("new_joint_vecs/{n}.npy")),
            "motion {n}"
        );
        let lines = |root: &Path| -> Vec<String> {
            String::from_utf8(read(root, format!("texts/{n}.txt")))
                .unwrap()
                .lines()
                .map(|l| l.split('#').next().unwrap().to_string())
                .collect()
        };
        let (old, new) = (lines(&plain), lines(&para));
        assert_eq!(
            new[..old.len()],
            old[..],
            "{n}: the generator's captions first"
        );
        added += new.len() - old.len();
        // A caption naming one side keeps it in every paraphrase.
        for side in ["left", "right"] {
            let other = if side == "left" { "right" } else { "left" };
            if old.iter().all(|c| c.contains(side) && !c.contains(other)) {
                assert!(
                    new.iter().all(|c| c.contains(side) && !c.contains(other)),
                    "{n}: {new:?}"
                );
                sided_kept += 1;
            }
        }
    }
    assert!(added >= 60, "only {added} paraphrases over 34 motions");
    assert!(
        sided_kept >= 3,
        "only {sided_kept} one-sided motions checked"
    );
}
