//! The T2M text-motion matching evaluator (Guo et al. 2022, "Generating Diverse and Natural 3D
//! Human Motions from Text"), as used by MDM, T2M-GPT and ReinDiffuse for FID and R-precision.
//!
//! Architecture and parameter names follow T2M `networks/modules.py` (MDM's copy
//! `data_loaders/humanml/networks/modules.py`) and MDM's `EvaluatorMDMWrapper`:
//! `movement_encoder.*` ([`MovementConvEncoder`]), `text_encoder.*` ([`TextEncoderBiGRUCo`]),
//! `motion_encoder.*` ([`MotionEncoderBiGRUCo`]), so the official `finest.tar`, converted by
//! `tools/convert_t2m_evaluator.py`, loads unchanged.
//!
//! An evaluator folder holds `config.json` ([`Config`]), `model.safetensors`, and `mean.npy` /
//! `std.npy`: the statistics the evaluator normalises motions with (the official evaluator's are
//! HumanML3D's `t2m_mean.npy` / `t2m_std.npy`).
pub mod encoders;
pub mod layers;
pub mod movement;
pub mod words;

pub use encoders::{MotionEncoderBiGRUCo, TextEncoderBiGRUCo};
pub use movement::{MovementConvDecoder, MovementConvEncoder};
pub use words::{WordVectors, WordVectorsSpec, POS_ENUMERATOR};

use crate::motion::io::{read_npy, write_atomic, write_npy};
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};

/// Sizes of the evaluator (names as the reference `opt`). Defaults: the reference sizes with our
/// 384-d MiniLM word vectors; [`Config::official_t2m`] is the official GloVe evaluator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Config {
    /// Feature size of the motions (263 HumanML3D, 251 KIT); the encoder drops the last 4
    /// (foot contacts).
    pub dim_pose: i64,
    /// Hidden channels of the movement conv encoder.
    pub dim_movement_enc_hidden: i64,
    /// Channels of the movement latent (per snippet).
    pub dim_movement_latent: i64,
    /// Word vector size (300 GloVe, 384 MiniLM).
    pub dim_word: i64,
    /// `len(POS_enumerator)`.
    pub dim_pos_ohot: i64,
    /// Hidden size of the text GRU (per direction).
    pub dim_text_hidden: i64,
    /// Hidden size of the motion GRU (per direction).
    pub dim_motion_hidden: i64,
    /// Size of the shared embedding space.
    pub dim_coemb_hidden: i64,
    /// Frames per movement snippet (the conv encoder downsamples by this).
    pub unit_length: i64,
    /// Tokens kept per caption (then framed by sos/eos).
    pub max_text_len: usize,
    /// Longest motion in frames.
    pub max_motion_length: usize,
    /// Where the word vectors come from.
    pub word_vectors: WordVectorsSpec,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            dim_pose: 263,
            dim_movement_enc_hidden: 512,
            dim_movement_latent: 512,
            dim_word: 384,
            dim_pos_ohot: POS_ENUMERATOR.len() as i64,
            dim_text_hidden: 512,
            dim_motion_hidden: 1024,
            dim_coemb_hidden: 512,
            unit_length: 4,
            max_text_len: 20,
            max_motion_length: 196,
            word_vectors: WordVectorsSpec::default(),
        }
    }
}

impl Config {
    /// The official HumanML3D evaluator (`t2m/text_mot_match/model/finest.tar`): GloVe 300-d.
    pub fn official_t2m() -> Config {
        Config {
            dim_word: 300,
            word_vectors: WordVectorsSpec::Glove {
                dir: "glove".into(),
                prefix: "our_vab".into(),
            },
            ..Config::default()
        }
    }

    fn validate(&self) -> Result<()> {
        ensure!(
            self.dim_pose > 4,
            "dim_pose {} must exceed the 4 foot-contact channels",
            self.dim_pose
        );
        ensure!(
            self.unit_length == 4,
            "unit_length {} unsupported: the movement encoder downsamples by 4",
            self.unit_length
        );
        ensure!(
            self.dim_pos_ohot == POS_ENUMERATOR.len() as i64,
            "dim_pos_ohot {} != {} POS classes",
            self.dim_pos_ohot,
            POS_ENUMERATOR.len()
        );
        for (n, v) in [
            ("dim_movement_enc_hidden", self.dim_movement_enc_hidden),
            ("dim_movement_latent", self.dim_movement_latent),
            ("dim_word", self.dim_word),
            ("dim_text_hidden", self.dim_text_hidden),
            ("dim_motion_hidden", self.dim_motion_hidden),
            ("dim_coemb_hidden", self.dim_coemb_hidden),
        ] {
            ensure!(v > 0, "{n} must be positive, got {v}");
        }
        Ok(())
    }
}

/// The three networks of the evaluator.
#[derive(Debug)]
pub struct Networks {
    /// Features -> movement latents (one per `unit_length` frames).
    pub movement_encoder: MovementConvEncoder,
    /// Words and POS -> the shared embedding.
    pub text_encoder: TextEncoderBiGRUCo,
    /// Movement latents -> the shared embedding.
    pub motion_encoder: MotionEncoderBiGRUCo,
}

impl Networks {
    /// Builds the networks under `root` (names `movement_encoder.*`, `text_encoder.*`,
    /// `motion_encoder.*`).
    pub fn new(root: &nn::Path, c: &Config) -> Networks {
        Networks {
            movement_encoder: MovementConvEncoder::new(
                root / "movement_encoder",
                c.dim_pose - 4,
                c.dim_movement_enc_hidden,
                c.dim_movement_latent,
            ),
            text_encoder: TextEncoderBiGRUCo::new(
                root / "text_encoder",
                c.dim_word,
                c.dim_pos_ohot,
                c.dim_text_hidden,
                c.dim_coemb_hidden,
            ),
            motion_encoder: MotionEncoderBiGRUCo::new(
                root / "motion_encoder",
                c.dim_movement_latent,
                c.dim_motion_hidden,
                c.dim_coemb_hidden,
            ),
        }
    }
}

/// Padded text batch for the text encoder.
#[derive(Debug)]
pub struct TextBatch {
    /// Word vectors `[B, L, dim_word]`.
    pub word_embs: Tensor,
    /// POS one-hots `[B, L, dim_pos_ohot]`.
    pub pos_ohot: Tensor,
    /// Tokens per caption `[B]` (sos and eos included).
    pub cap_lens: Tensor,
}

/// A loaded evaluator: networks, normalisation statistics and word vectors.
#[derive(Debug)]
pub struct Evaluator {
    /// The network sizes.
    pub config: Config,
    /// The weights.
    pub vs: nn::VarStore,
    /// The networks on `vs`.
    pub nets: Networks,
    /// `[dim_pose]` statistics motions are normalised with before encoding.
    pub mean: Tensor,
    /// `[dim_pose]` standard deviations, with `mean`.
    pub std: Tensor,
    /// The word vector table of the text encoder.
    pub words: WordVectors,
}

impl Evaluator {
    /// A freshly initialised evaluator (for training).
    pub fn new(
        config: Config,
        mean: Tensor,
        std: Tensor,
        words: WordVectors,
        device: Device,
    ) -> Result<Evaluator> {
        config.validate()?;
        ensure!(
            words.dim() as i64 == config.dim_word,
            "word vectors are {}-d but the evaluator config says dim_word {}",
            words.dim(),
            config.dim_word
        );
        for (n, t) in [("mean", &mean), ("std", &std)] {
            ensure!(
                t.size() == [config.dim_pose],
                "evaluator {n} has shape {:?}, expected [{}]",
                t.size(),
                config.dim_pose
            );
        }
        let vs = nn::VarStore::new(device);
        let nets = Networks::new(&vs.root(), &config);
        Ok(Evaluator {
            config,
            vs,
            nets,
            mean: mean.to_kind(Kind::Float).to_device(device),
            std: std.to_kind(Kind::Float).to_device(device),
            words,
        })
    }

    /// Loads an evaluator folder (`config.json`, `model.safetensors`, `mean.npy`, `std.npy`).
    pub fn load(dir: &Path, device: Device) -> Result<Evaluator> {
        let cfg_path = dir.join("config.json");
        let text = std::fs::read_to_string(&cfg_path)
            .with_context(|| format!("reading evaluator config {}", cfg_path.display()))?;
        let config: Config = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", cfg_path.display()))?;
        config
            .validate()
            .with_context(|| format!("in {}", cfg_path.display()))?;
        let stat = |name: &str| -> Result<Tensor> {
            let p = dir.join(name);
            let a = read_npy(&p)?;
            ensure!(
                a.shape() == [config.dim_pose as usize],
                "{} has shape {:?} but the evaluator's dim_pose is {}",
                p.display(),
                a.shape(),
                config.dim_pose
            );
            Ok(Tensor::from_slice(
                a.as_slice().context("non-contiguous array")?,
            ))
        };
        let (mean, std) = (stat("mean.npy")?, stat("std.npy")?);
        let words = WordVectors::load(&config.word_vectors, dir)
            .with_context(|| format!("loading the word vectors of evaluator {}", dir.display()))?;
        let mut ev = Evaluator::new(config, mean, std, words, device)
            .with_context(|| format!("evaluator {}", dir.display()))?;
        ev.load_weights(&dir.join("model.safetensors"))?;
        Ok(ev)
    }

    /// Loads weights, checking every parameter's presence and shape (a clear error instead of
    /// libtorch's silent broadcasting copy).
    pub fn load_weights(&mut self, path: &Path) -> Result<()> {
        let tensors = Tensor::read_safetensors(path)
            .with_context(|| format!("reading {}", path.display()))?;
        let by_name: std::collections::HashMap<_, _> = tensors.into_iter().collect();
        let mut vars = self.vs.variables();
        let mut names: Vec<_> = vars.keys().cloned().collect();
        names.sort();
        for name in names {
            let var = vars.get_mut(&name).unwrap();
            let Some(src) = by_name.get(&name) else {
                bail!(
                    "{}: missing parameter {name} (is this a T2M evaluator checkpoint?)",
                    path.display()
                );
            };
            ensure!(
                src.size() == var.size(),
                "{}: parameter {name} has shape {:?}, the config expects {:?} (config.json and weights disagree)",
                path.display(),
                src.size(),
                var.size()
            );
            tch::no_grad(|| var.copy_(&src.to_kind(Kind::Float)));
        }
        Ok(())
    }

    /// Writes `config.json`, `model.safetensors`, `mean.npy`, `std.npy` into `dir` (each atomically).
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let st = dir.join("model.safetensors");
        let tmp = dir.join("model.tmp.safetensors");
        self.vs
            .save(&tmp)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &st).with_context(|| format!("renaming to {}", st.display()))?;
        for (name, t) in [("mean.npy", &self.mean), ("std.npy", &self.std)] {
            let v = Vec::<f32>::try_from(t.to_device(Device::Cpu))?;
            write_npy(
                dir.join(name),
                &ndarray::ArrayD::from_shape_vec(vec![v.len()], v)?,
            )?;
        }
        write_atomic(
            dir.join("config.json"),
            serde_json::to_string_pretty(&self.config)?.as_bytes(),
        )
    }

    /// The device the evaluator runs on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// `(raw - mean) / std` with the evaluator's statistics; `raw: [..., dim_pose]`.
    pub fn normalize(&self, raw: &Tensor) -> Tensor {
        (raw.to_device(self.device()) - &self.mean) / &self.std
    }

    /// Checks a feature tensor's last dimension against the evaluator.
    pub fn check_features(&self, what: &str, f: i64) -> Result<()> {
        ensure!(
            f == self.config.dim_pose,
            "{what} has {f}-d features but the evaluator expects {} (dim_pose in its config.json)",
            self.config.dim_pose
        );
        Ok(())
    }

    /// Motion embeddings `[B, coemb]` of evaluator-normalised motions `[B, T, dim_pose]` with
    /// lengths in frames (MDM `get_motion_embeddings`, without its reordering: rows keep their
    /// order). `train` enables the movement encoder's dropout.
    pub fn motion_embeddings_t(&self, motions: &Tensor, lens: &[usize], train: bool) -> Tensor {
        let d = self.device();
        let f = self.config.dim_pose;
        let movements = self
            .nets
            .movement_encoder
            .forward_t(&motions.to_device(d).narrow(-1, 0, f - 4), train);
        let u = self.config.unit_length as usize;
        let snippets: Vec<i64> = lens.iter().map(|&l| (l / u).max(1) as i64).collect();
        self.nets
            .motion_encoder
            .forward(&movements, &Tensor::from_slice(&snippets).to_device(d))
    }

    /// Inference motion embeddings (no grad).
    pub fn motion_embeddings(&self, motions: &Tensor, lens: &[usize]) -> Tensor {
        tch::no_grad(|| self.motion_embeddings_t(motions, lens, false))
    }

    /// Word vectors, POS one-hots and lengths of captions given as `word/POS` tokens.
    pub fn text_batch(&self, tokens: &[Vec<String>]) -> TextBatch {
        let encoded: Vec<_> = tokens
            .iter()
            .map(|t| self.words.encode(t, self.config.max_text_len))
            .collect();
        let b = encoded.len() as i64;
        let steps = (self.config.max_text_len + 2) as i64;
        let w: Vec<f32> = encoded
            .iter()
            .flat_map(|e| e.word_embs.iter().copied())
            .collect();
        let p: Vec<f32> = encoded
            .iter()
            .flat_map(|e| e.pos_ohot.iter().copied())
            .collect();
        let l: Vec<i64> = encoded.iter().map(|e| e.len as i64).collect();
        let d = self.device();
        TextBatch {
            word_embs: Tensor::from_slice(&w)
                .view([b, steps, self.config.dim_word])
                .to_device(d),
            pos_ohot: Tensor::from_slice(&p)
                .view([b, steps, self.config.dim_pos_ohot])
                .to_device(d),
            cap_lens: Tensor::from_slice(&l).to_device(d),
        }
    }

    /// Text embeddings `[B, coemb]` of a prepared batch (with grad when the caller trains).
    pub fn text_embeddings_t(&self, batch: &TextBatch) -> Tensor {
        self.nets
            .text_encoder
            .forward(&batch.word_embs, &batch.pos_ohot, &batch.cap_lens)
    }

    /// Inference text embeddings of token lists (no grad).
    pub fn text_embeddings(&self, tokens: &[Vec<String>]) -> Tensor {
        let batch = self.text_batch(tokens);
        tch::no_grad(|| self.text_embeddings_t(&batch))
    }
}

/// Tensor `[rows, cols]` to an ndarray matrix on the CPU.
pub fn to_matrix(t: &Tensor) -> Result<ndarray::Array2<f32>> {
    let t = t.to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
    let size = t.size();
    ensure!(size.len() == 2, "expected a matrix, got shape {size:?}");
    let v = Vec::<f32>::try_from(t.view([-1]))?;
    Ok(ndarray::Array2::from_shape_vec(
        (size[0] as usize, size[1] as usize),
        v,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glove_stub(dir: &Path, dim: usize) {
        let v = ndarray::Array2::from_shape_fn((4, dim), |(i, j)| ((i * 7 + j) % 5) as f32 - 2.0)
            .into_dyn();
        write_npy(dir.join("glove/our_vab_data.npy"), &v).unwrap();
        std::fs::write(
            dir.join("glove/our_vab_idx.json"),
            r#"{"unk":0,"sos":1,"eos":2,"walk":3}"#,
        )
        .unwrap();
    }

    /// The state-dict names and shapes of the official evaluator (T2M `modules.py` with the
    /// `EvaluatorMDMWrapper` sizes).
    #[test]
    fn parameter_names_and_shapes_match_the_reference_state_dict() {
        let c = Config::official_t2m();
        let vs = nn::VarStore::new(Device::Cpu);
        let _nets = Networks::new(&vs.root(), &c);
        let mut got: Vec<(String, Vec<i64>)> = vs
            .variables()
            .into_iter()
            .map(|(n, t)| (n, t.size()))
            .collect();
        got.sort();
        let gru = |p: &str, i: i64, h: i64| {
            let mut v = vec![];
            for s in ["", "_reverse"] {
                v.push((format!("{p}.gru.weight_ih_l0{s}"), vec![3 * h, i]));
                v.push((format!("{p}.gru.weight_hh_l0{s}"), vec![3 * h, h]));
                v.push((format!("{p}.gru.bias_ih_l0{s}"), vec![3 * h]));
                v.push((format!("{p}.gru.bias_hh_l0{s}"), vec![3 * h]));
            }
            v
        };
        let out = |p: &str, h: i64, o: i64| {
            vec![
                (format!("{p}.output_net.0.weight"), vec![h, 2 * h]),
                (format!("{p}.output_net.0.bias"), vec![h]),
                (format!("{p}.output_net.1.weight"), vec![h]),
                (format!("{p}.output_net.1.bias"), vec![h]),
                (format!("{p}.output_net.3.weight"), vec![o, h]),
                (format!("{p}.output_net.3.bias"), vec![o]),
                (format!("{p}.hidden"), vec![2, 1, h]),
            ]
        };
        let mut want: Vec<(String, Vec<i64>)> = vec![
            ("movement_encoder.main.0.weight".into(), vec![512, 259, 4]),
            ("movement_encoder.main.0.bias".into(), vec![512]),
            ("movement_encoder.main.3.weight".into(), vec![512, 512, 4]),
            ("movement_encoder.main.3.bias".into(), vec![512]),
            ("movement_encoder.out_net.weight".into(), vec![512, 512]),
            ("movement_encoder.out_net.bias".into(), vec![512]),
            ("text_encoder.pos_emb.weight".into(), vec![300, 15]),
            ("text_encoder.pos_emb.bias".into(), vec![300]),
            ("text_encoder.input_emb.weight".into(), vec![512, 300]),
            ("text_encoder.input_emb.bias".into(), vec![512]),
            ("motion_encoder.input_emb.weight".into(), vec![1024, 512]),
            ("motion_encoder.input_emb.bias".into(), vec![1024]),
        ];
        want.extend(gru("text_encoder", 512, 512));
        want.extend(out("text_encoder", 512, 512));
        want.extend(gru("motion_encoder", 1024, 1024));
        want.extend(out("motion_encoder", 1024, 512));
        want.sort();
        assert_eq!(got, want);
    }

    fn tiny_config() -> Config {
        Config {
            dim_pose: 12,
            dim_movement_enc_hidden: 8,
            dim_movement_latent: 8,
            dim_word: 6,
            dim_text_hidden: 8,
            dim_motion_hidden: 10,
            dim_coemb_hidden: 5,
            word_vectors: WordVectorsSpec::Glove {
                dir: "glove".into(),
                prefix: "our_vab".into(),
            },
            ..Config::default()
        }
    }

    #[test]
    fn save_load_round_trip_and_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("glove")).unwrap();
        glove_stub(dir.path(), 6);
        let c = tiny_config();
        let words = WordVectors::load(&c.word_vectors, dir.path()).unwrap();
        let mean = Tensor::from_slice(&[0.5f32; 12]);
        let std = Tensor::from_slice(&[2.0f32; 12]);
        let ev = Evaluator::new(c.clone(), mean, std, words, Device::Cpu).unwrap();
        ev.save(dir.path()).unwrap();
        let back = Evaluator::load(dir.path(), Device::Cpu).unwrap();
        assert_eq!(back.config, c);
        let motions = Tensor::randn([3, 16, 12], (Kind::Float, Device::Cpu));
        let lens = [16, 9, 4];
        let a = ev.motion_embeddings(&motions, &lens);
        assert_eq!(a.size(), [3, 5]);
        assert!(a.allclose(&back.motion_embeddings(&motions, &lens), 1e-6, 1e-6, false));
        let toks = vec![
            vec!["a/DET".to_string(), "walk/VERB".into()],
            vec!["walk/VERB".into()],
        ];
        let t = ev.text_embeddings(&toks);
        assert!(t.allclose(&back.text_embeddings(&toks), 1e-6, 1e-6, false));
        // Only the amount of zero padding after a motion is free: its embedding does not depend on
        // it (packed GRU), though the convolutions do see the first zero frames, as in the reference.
        let short = Tensor::cat(
            &[
                motions.narrow(0, 2, 1).narrow(1, 0, 4),
                Tensor::zeros([1, 8, 12], (Kind::Float, Device::Cpu)),
            ],
            1,
        );
        let long = Tensor::cat(
            &[
                short.shallow_clone(),
                Tensor::zeros([1, 20, 12], (Kind::Float, Device::Cpu)),
            ],
            1,
        );
        let (es, el) = (
            ev.motion_embeddings(&short, &[4]),
            ev.motion_embeddings(&long, &[4]),
        );
        assert!(es.allclose(&el, 1e-5, 1e-5, false));
        assert!(
            !es.allclose(&a.narrow(0, 2, 1), 1e-5, 1e-5, false),
            "non-zero padding should be seen"
        );
        // Mismatched weights and configs are reported by name.
        let mut cfg = c.clone();
        cfg.dim_coemb_hidden = 7;
        std::fs::write(
            dir.path().join("config.json"),
            serde_json::to_string(&cfg).unwrap(),
        )
        .unwrap();
        let err = format!(
            "{:#}",
            Evaluator::load(dir.path(), Device::Cpu).unwrap_err()
        );
        assert!(
            err.contains("output_net.3") && err.contains("disagree"),
            "{err}"
        );
        cfg = c.clone();
        cfg.dim_pose = 14;
        std::fs::write(
            dir.path().join("config.json"),
            serde_json::to_string(&cfg).unwrap(),
        )
        .unwrap();
        let err = format!(
            "{:#}",
            Evaluator::load(dir.path(), Device::Cpu).unwrap_err()
        );
        assert!(
            err.contains("mean.npy") && err.contains("dim_pose"),
            "{err}"
        );
        assert!(ev.check_features("dataset", 263).is_err());
    }
}
