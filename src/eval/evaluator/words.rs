//! Word vectors and POS one-hots for the text encoder (T2M `utils/word_vectorizer.py`).
//!
//! Two vectorizers:
//! - [`WordVectors::MiniLm`] (our default): rows of the frozen all-MiniLM-L6-v2 token embedding
//!   table (`embeddings.word_embeddings.weight`, 384-d); a word is split into word pieces by the
//!   MiniLM tokenizer and its vector is the mean of its pieces' rows. `sos`/`eos`/`unk` map to
//!   `[CLS]`/`[SEP]`/`[UNK]`. The table is scaled by one global factor so that its mean row norm
//!   is [`MINILM_ROW_NORM`] (about a GloVe-300 vector's; MiniLM's rows have norm ~1, which left the
//!   words too faint beside the POS one-hots for the text encoder to learn quickly).
//! - [`WordVectors::Glove`]: the official GloVe vocabulary (`our_vab_data.npy` `[V, 300]` plus the
//!   word -> row map `our_vab_idx.pkl`, converted to `our_vab_idx.json` by
//!   `tools/convert_t2m_evaluator.py --glove`).
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// T2M's `POS_enumerator`: the 15 POS classes, in one-hot order.
pub const POS_ENUMERATOR: [&str; 15] = [
    "VERB", "NOUN", "DET", "ADP", "NUM", "AUX", "PRON", "ADJ", "ADV", "Loc_VIP", "Body_VIP",
    "Obj_VIP", "Act_VIP", "Desc_VIP", "OTHER",
];

const LOC_LIST: &[&str] = &[
    "left",
    "right",
    "clockwise",
    "counterclockwise",
    "anticlockwise",
    "forward",
    "back",
    "backward",
    "up",
    "down",
    "straight",
    "curve",
];
const BODY_LIST: &[&str] = &[
    "arm", "chin", "foot", "feet", "face", "hand", "mouth", "leg", "waist", "eye", "knee",
    "shoulder", "thigh",
];
const OBJ_LIST: &[&str] = &[
    "stair",
    "dumbbell",
    "chair",
    "window",
    "floor",
    "car",
    "ball",
    "handrail",
    "baseball",
    "basketball",
];
const ACT_LIST: &[&str] = &[
    "walk", "run", "swing", "pick", "bring", "kick", "put", "squat", "throw", "hop", "dance",
    "jump", "turn", "stumble", "dance", "stop", "sit", "lift", "lower", "raise", "wash", "stand",
    "kneel", "stroll", "rub", "bend", "balance", "flap", "jog", "shuffle", "lean", "rotate",
    "spin", "spread", "climb",
];
const DESC_LIST: &[&str] = &[
    "slowly",
    "carefully",
    "fast",
    "careful",
    "slow",
    "quickly",
    "happy",
    "angry",
    "sad",
    "happily",
    "angrily",
    "sadly",
];

/// Mean row norm the MiniLM token table is scaled to.
pub const MINILM_ROW_NORM: f32 = 6.0;

/// Index of a POS tag in [`POS_ENUMERATOR`]; unknown tags are `OTHER`.
pub fn pos_index(pos: &str) -> usize {
    POS_ENUMERATOR
        .iter()
        .position(|p| *p == pos)
        .unwrap_or(POS_ENUMERATOR.len() - 1)
}

/// The VIP category overriding the tagger's POS for motion-relevant words (`VIP_dict`).
pub fn vip_category(word: &str) -> Option<&'static str> {
    [
        ("Loc_VIP", LOC_LIST),
        ("Body_VIP", BODY_LIST),
        ("Obj_VIP", OBJ_LIST),
        ("Act_VIP", ACT_LIST),
        ("Desc_VIP", DESC_LIST),
    ]
    .into_iter()
    .find(|(_, list)| list.contains(&word))
    .map(|(k, _)| k)
}

/// `word/POS` tokens for a caption without HumanML3D tokens: lower-cased alphanumeric words, each
/// tagged `OTHER` (VIP words still get their category from the vectorizer).
pub fn tokens_from_caption(caption: &str) -> Vec<String> {
    caption
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| format!("{w}/OTHER"))
        .collect()
}

/// Which word vectors an evaluator uses (its `config.json` field `word_vectors`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WordVectorsSpec {
    /// MiniLM token embeddings. `dir` (holding `model.safetensors`, `tokenizer.json`) defaults to
    /// [`default_minilm_dir`].
    #[serde(rename = "minilm")]
    MiniLm {
        /// The MiniLM folder; `None`: the default one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        dir: Option<PathBuf>,
    },
    /// GloVe vectors `<dir>/<prefix>_data.npy` and `<dir>/<prefix>_idx.json`; a relative `dir` is
    /// relative to the evaluator folder.
    Glove {
        /// The folder of the two files.
        dir: PathBuf,
        /// Their file-name prefix.
        prefix: String,
    },
}

impl Default for WordVectorsSpec {
    fn default() -> Self {
        WordVectorsSpec::MiniLm { dir: None }
    }
}

pub use crate::text::default_minilm_dir;

/// A word -> vector table.
pub enum WordVectors {
    /// MiniLM's token embedding table, words split by its tokenizer.
    MiniLm {
        /// MiniLM's WordPiece tokenizer.
        tokenizer: Box<tokenizers::Tokenizer>,
        /// `[vocab, dim]` row-major.
        table: Vec<f32>,
        /// Vector size.
        dim: usize,
        /// Id of `[CLS]` (the sos token).
        cls: u32,
        /// Id of `[SEP]` (the eos token).
        sep: u32,
        /// Id of `[UNK]`.
        unk: u32,
    },
    /// GloVe vectors, one per word.
    Glove {
        /// Word -> row of `vectors`.
        index: HashMap<String, usize>,
        /// `[words, dim]`.
        vectors: ndarray::Array2<f32>,
    },
}

impl std::fmt::Debug for WordVectors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WordVectors::MiniLm { dim, .. } => write!(f, "WordVectors::MiniLm({dim}-d)"),
            WordVectors::Glove { vectors, .. } => {
                write!(f, "WordVectors::Glove({:?})", vectors.dim())
            }
        }
    }
}

impl WordVectors {
    /// Loads the vectors `spec` names; relative GloVe paths are taken from `base`.
    pub fn load(spec: &WordVectorsSpec, base: &Path) -> Result<WordVectors> {
        match spec {
            WordVectorsSpec::MiniLm { dir } => {
                let dir = dir.clone().unwrap_or_else(default_minilm_dir);
                Self::load_minilm(&dir)
            }
            WordVectorsSpec::Glove { dir, prefix } => {
                let dir = if dir.is_relative() {
                    base.join(dir)
                } else {
                    dir.clone()
                };
                Self::load_glove(&dir, prefix)
            }
        }
    }

    /// MiniLM's tokenizer and token embedding table from `dir`.
    pub fn load_minilm(dir: &Path) -> Result<WordVectors> {
        let tok_path = dir.join("tokenizer.json");
        let mut tokenizer = tokenizers::Tokenizer::from_file(&tok_path)
            .map_err(|e| anyhow::anyhow!("loading {}: {e}", tok_path.display()))?;
        // The sentence-transformers tokenizer.json pads every encoding to 128 with [PAD] (and
        // truncates): left on, each "word vector" would be the mean of its pieces and ~127 [PAD]
        // rows, i.e. nearly the same vector for every word.
        tokenizer.with_padding(None);
        tokenizer
            .with_truncation(None)
            .map_err(|e| anyhow::anyhow!("{}: disabling truncation: {e}", tok_path.display()))?;
        let st = dir.join("model.safetensors");
        let tensors = tch::Tensor::read_safetensors(&st)
            .with_context(|| format!("reading {}", st.display()))?;
        let name = "embeddings.word_embeddings.weight";
        let Some((_, t)) = tensors
            .into_iter()
            .find(|(n, _)| n == name || n.ends_with(name))
        else {
            bail!("{}: no tensor {name}", st.display());
        };
        let size = t.size();
        ensure!(
            size.len() == 2,
            "{}: {name} has shape {size:?}, expected [vocab, dim]",
            st.display()
        );
        let t = t.to_kind(tch::Kind::Float).contiguous();
        let mut table = Vec::<f32>::try_from(t.view([-1]))?;
        let dim = size[1] as usize;
        let mean_norm = table
            .chunks(dim)
            .map(|r| r.iter().map(|x| x * x).sum::<f32>().sqrt())
            .sum::<f32>()
            / size[0] as f32;
        ensure!(mean_norm > 0.0, "{}: {name} is all zeros", st.display());
        let scale = MINILM_ROW_NORM / mean_norm;
        table.iter_mut().for_each(|x| *x *= scale);
        let id = |s: &str| {
            tokenizer
                .token_to_id(s)
                .with_context(|| format!("{}: no {s} token", tok_path.display()))
        };
        Ok(WordVectors::MiniLm {
            cls: id("[CLS]")?,
            sep: id("[SEP]")?,
            unk: id("[UNK]")?,
            tokenizer: Box::new(tokenizer),
            table,
            dim,
        })
    }

    /// GloVe vectors `<prefix>_data.npy` and the word -> row map `<prefix>_idx.json`.
    pub fn load_glove(dir: &Path, prefix: &str) -> Result<WordVectors> {
        let data = dir.join(format!("{prefix}_data.npy"));
        let vectors = crate::motion::io::read_matrix(&data)?;
        let idx_path = dir.join(format!("{prefix}_idx.json"));
        let text = std::fs::read_to_string(&idx_path).with_context(|| {
            format!(
                "reading {} (convert {prefix}_idx.pkl with tools/convert_t2m_evaluator.py --glove)",
                idx_path.display()
            )
        })?;
        let index: HashMap<String, usize> = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", idx_path.display()))?;
        if let Some((w, &i)) = index.iter().find(|(_, &i)| i >= vectors.nrows()) {
            bail!(
                "{}: word {w:?} maps to row {i} but {} has {} rows",
                idx_path.display(),
                data.display(),
                vectors.nrows()
            );
        }
        ensure!(
            index.contains_key("unk"),
            "{}: the vocabulary has no 'unk' word",
            idx_path.display()
        );
        Ok(WordVectors::Glove { index, vectors })
    }

    /// Vector size.
    pub fn dim(&self) -> usize {
        match self {
            WordVectors::MiniLm { dim, .. } => *dim,
            WordVectors::Glove { vectors, .. } => vectors.ncols(),
        }
    }

    fn minilm_row(table: &[f32], dim: usize, id: u32) -> Vec<f32> {
        table[id as usize * dim..(id as usize + 1) * dim].to_vec()
    }

    /// The vector of `word`, or `None` when the vocabulary does not know it.
    pub fn vector(&self, word: &str) -> Option<Vec<f32>> {
        match self {
            WordVectors::MiniLm {
                tokenizer,
                table,
                dim,
                cls,
                sep,
                unk,
            } => {
                let special = match word {
                    "sos" => Some(*cls),
                    "eos" => Some(*sep),
                    "unk" => Some(*unk),
                    _ => None,
                };
                if let Some(id) = special {
                    return Some(Self::minilm_row(table, *dim, id));
                }
                let enc = tokenizer.encode(word, false).ok()?;
                let ids: Vec<u32> = enc
                    .get_ids()
                    .iter()
                    .copied()
                    .filter(|&i| i != *unk)
                    .collect();
                if ids.is_empty() {
                    return None;
                }
                let mut v = vec![0f32; *dim];
                for &id in &ids {
                    for (acc, x) in v
                        .iter_mut()
                        .zip(&table[id as usize * dim..(id as usize + 1) * dim])
                    {
                        *acc += x;
                    }
                }
                v.iter_mut().for_each(|x| *x /= ids.len() as f32);
                Some(v)
            }
            WordVectors::Glove { index, vectors } => {
                index.get(word).map(|&i| vectors.row(i).to_vec())
            }
        }
    }

    /// Vector and POS one-hot index of one `word/POS` token, as `WordVectorizer.__getitem__`:
    /// a known word takes its VIP category or its tag; an unknown word is `unk` / `OTHER`.
    pub fn token(&self, token: &str) -> (Vec<f32>, usize) {
        let (word, pos) = token.rsplit_once('/').unwrap_or((token, "OTHER"));
        match self.vector(word) {
            Some(v) => (v, pos_index(vip_category(word).unwrap_or(pos))),
            None => (
                self.vector("unk").unwrap_or_else(|| vec![0.0; self.dim()]),
                pos_index("OTHER"),
            ),
        }
    }

    /// Word vectors `[(max_len+2) * dim]`, POS one-hots `[(max_len+2) * 15]` and length of a
    /// caption's tokens framed as T2M's `Text2MotionDatasetV2`: `sos`, at most `max_len` tokens,
    /// `eos`, then `unk` padding.
    pub fn encode(&self, tokens: &[String], max_len: usize) -> EncodedText {
        let mut framed = vec!["sos/OTHER".to_string()];
        framed.extend(tokens.iter().take(max_len).cloned());
        framed.push("eos/OTHER".to_string());
        let len = framed.len();
        framed.resize(max_len + 2, "unk/OTHER".to_string());
        let dim = self.dim();
        let mut word_embs = Vec::with_capacity(framed.len() * dim);
        let mut pos_ohot = vec![0f32; framed.len() * POS_ENUMERATOR.len()];
        for (i, t) in framed.iter().enumerate() {
            let (v, p) = self.token(t);
            word_embs.extend(v);
            pos_ohot[i * POS_ENUMERATOR.len() + p] = 1.0;
        }
        EncodedText {
            word_embs,
            pos_ohot,
            len,
            steps: framed.len(),
        }
    }
}

/// One caption ready for the text encoder.
#[derive(Debug, Clone)]
pub struct EncodedText {
    /// `[steps, dim]` row-major word vectors.
    pub word_embs: Vec<f32>,
    /// `[steps, 15]` row-major POS one-hots.
    pub pos_ohot: Vec<f32>,
    /// Number of real steps (sos + tokens + eos).
    pub len: usize,
    /// Padded number of steps (`max_len + 2`).
    pub steps: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pos_tags_follow_the_reference_enumerator_and_vip_lists() {
        assert_eq!(POS_ENUMERATOR.len(), 15);
        assert_eq!(pos_index("VERB"), 0);
        assert_eq!(pos_index("Desc_VIP"), 13);
        assert_eq!(pos_index("PROPN"), 14);
        assert_eq!(vip_category("left"), Some("Loc_VIP"));
        assert_eq!(vip_category("walk"), Some("Act_VIP"));
        assert_eq!(vip_category("person"), None);
        assert_eq!(
            tokens_from_caption("A man walks, slowly!"),
            ["a/OTHER", "man/OTHER", "walks/OTHER", "slowly/OTHER"]
        );
    }

    #[test]
    fn glove_layout_frames_and_tags_tokens() {
        let dir = tempfile::tempdir().unwrap();
        let vectors =
            ndarray::Array2::from_shape_fn((5, 3), |(i, j)| (i * 10 + j) as f32).into_dyn();
        crate::motion::io::write_npy(dir.path().join("v_data.npy"), &vectors).unwrap();
        std::fs::write(
            dir.path().join("v_idx.json"),
            r#"{"unk": 0, "sos": 1, "eos": 2, "walk": 3, "man": 4}"#,
        )
        .unwrap();
        let wv = WordVectors::load(
            &WordVectorsSpec::Glove {
                dir: dir.path().into(),
                prefix: "v".into(),
            },
            Path::new("/"),
        )
        .unwrap();
        assert_eq!(wv.dim(), 3);
        let toks: Vec<String> = ["a/DET", "man/NOUN", "walk/VERB"]
            .map(String::from)
            .to_vec();
        let e = wv.encode(&toks, 4);
        assert_eq!((e.len, e.steps), (5, 6));
        let row = |i: usize| e.word_embs[i * 3..i * 3 + 3].to_vec();
        let pos = |i: usize| {
            e.pos_ohot[i * 15..i * 15 + 15]
                .iter()
                .position(|&x| x == 1.0)
                .unwrap()
        };
        assert_eq!(row(0), [10.0, 11.0, 12.0]); // sos
        assert_eq!((row(1), pos(1)), (vec![0.0, 1.0, 2.0], 14)); // "a" unknown -> unk / OTHER
        assert_eq!((row(2), pos(2)), (vec![40.0, 41.0, 42.0], 1)); // man / NOUN
        assert_eq!(pos(3), 12); // walk -> Act_VIP overrides VERB
        assert_eq!(row(4), [20.0, 21.0, 22.0]); // eos
        assert_eq!(row(5), [0.0, 1.0, 2.0]); // unk padding
                                             // Cropping to max_len tokens.
        assert_eq!(wv.encode(&toks, 2).len, 4);
        // A bad index is a clear error.
        std::fs::write(dir.path().join("v_idx.json"), r#"{"unk": 9}"#).unwrap();
        let err = WordVectors::load_glove(dir.path(), "v")
            .unwrap_err()
            .to_string();
        assert!(err.contains("row 9"), "{err}");
    }

    #[test]
    fn minilm_vectors_average_word_pieces() {
        let dir = default_minilm_dir();
        if !dir.join("model.safetensors").exists() {
            eprintln!("skipping: no MiniLM at {}", dir.display());
            return;
        }
        let wv = WordVectors::load_minilm(&dir).unwrap();
        assert_eq!(wv.dim(), 384);
        let walk = wv.vector("walk").unwrap();
        let jog = wv.vector("jog").unwrap();
        assert_ne!(walk, jog);
        assert_eq!(wv.vector("sos").unwrap().len(), 384);
        // A multi-piece word is the mean of its pieces.
        let WordVectors::MiniLm {
            tokenizer,
            table,
            dim,
            ..
        } = &wv
        else {
            unreachable!()
        };
        let ids = tokenizer
            .encode("counterclockwise", false)
            .unwrap()
            .get_ids()
            .to_vec();
        assert!(ids.len() > 1 && ids.len() < 6, "{ids:?}");
        // One word is one piece (no [PAD] rows mixed in), and words differ clearly.
        assert_eq!(tokenizer.encode("walk", false).unwrap().get_ids().len(), 1);
        let cos = walk.iter().zip(&jog).map(|(a, b)| a * b).sum::<f32>()
            / (walk.iter().map(|a| a * a).sum::<f32>() * jog.iter().map(|b| b * b).sum::<f32>())
                .sqrt();
        assert!(cos < 0.9, "walk and jog vectors have cosine {cos}");
        let want: Vec<f32> = (0..*dim)
            .map(|j| {
                ids.iter()
                    .map(|&i| table[i as usize * dim + j])
                    .sum::<f32>()
                    / ids.len() as f32
            })
            .collect();
        let got = wv.vector("counterclockwise").unwrap();
        assert!(got.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-6));
    }
}
