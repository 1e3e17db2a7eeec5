//! Fuzzing of the loaders a user hands files to: the `.npy` joints reader (`motion::io`), URDF
//! loading (`robot::model::Robot`, `robot::Humanoid`), joint-map YAML (`robot::joint_map`),
//! params files (`ros::params`) and checkpoint `config.json` (`model::config`).
//!
//! cargo-fuzz needs a nightly toolchain; this is a seeded mutation harness on stable instead, in
//! the AFL / libFuzzer style: each input is a real valid file (the repository's urdf/, params/,
//! models/default, the reference npy in ../shared) put through a stack of structured mutations
//! (the npy header's dtype, shape and lengths; a YAML/JSON/XML number, name or line) and
//! byte-level ones (bit flips, interesting bytes, cuts, splices). Every input must load or fail
//! with an error naming the file; a panic is a failure, and the input is saved under
//! `target/fuzz-crashes/<loader>/` to be kept in `tests/data/fuzz/<loader>/` (replayed below).
//!
//! The normal run is short and deterministic ([`SHORT_CASES`] inputs per loader, seed
//! [`DEFAULT_SEED`]). `REINDIFFUSE_FUZZ_SECS=600` runs each loader that many seconds instead
//! (`REINDIFFUSE_FUZZ_SEED` picks the seed), printing the inputs tried:
//! `REINDIFFUSE_FUZZ_SECS=600 nice cargo test --release --test fuzz_loaders -- --nocapture`.
mod common;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Inputs per loader in the normal (short, deterministic) run.
const SHORT_CASES: usize = 250;
/// Inputs of the joint-map loader in the short run: each loads the G1 URDF and its meshes.
const SHORT_CASES_JOINT_MAP: usize = 100;
/// The seed of the short run.
const DEFAULT_SEED: u64 = 37;
/// At most this many mutations are stacked on one input.
const MAX_STACKED: usize = 6;
/// Inputs larger than this are cut (a mutation that duplicates ranges can grow a file).
const MAX_INPUT_BYTES: usize = 1 << 20;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// How long each loader is fuzzed: `REINDIFFUSE_FUZZ_SECS`, else `cases` inputs.
enum Budget {
    Cases(usize),
    Until(Instant),
}

impl Budget {
    fn new(cases: usize) -> Budget {
        match std::env::var("REINDIFFUSE_FUZZ_SECS")
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
        {
            Some(s) => Budget::Until(Instant::now() + Duration::from_secs_f64(s)),
            None => Budget::Cases(cases),
        }
    }

    fn more(&self, done: usize) -> bool {
        match self {
            Budget::Cases(n) => done < *n,
            Budget::Until(t) => Instant::now() < *t,
        }
    }
}

fn seed() -> u64 {
    std::env::var("REINDIFFUSE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEED)
}

// ---------------------------------------------------------------------------------------------
// Mutations

/// Values that break parsers and size checks: zero, signs, the integer type limits, floats
/// that are not numbers.
const INTERESTING_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "2",
    "3",
    "22",
    "127",
    "255",
    "65535",
    "2147483647",
    "-2147483648",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "1e308",
    "1e309",
    "-1e309",
    "1e-320",
    "nan",
    "NaN",
    ".nan",
    "inf",
    ".inf",
    "-.inf",
    "0.5",
    "1.0e",
    "0x10",
    "",
];

/// Tokens that change the structure of YAML, JSON and XML text.
const STRUCTURE_TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    ":",
    ",",
    "\"",
    "'",
    "&a ",
    "*a",
    "!!binary ",
    "!!str ",
    "? ",
    "- ",
    "#",
    "\t",
    "\n",
    "<",
    ">",
    "/>",
    "</",
    "&amp;",
    "&#0;",
    "<!--",
    "]]>",
    "\u{feff}",
    "\u{0}",
    "~",
    "null",
    "true",
    "false",
];

/// Strings that replace a name or a path.
const INTERESTING_STRINGS: &[&str] = &[
    "",
    " ",
    "..",
    "../../../../etc/passwd",
    "/",
    "/nonexistent/file",
    "package://",
    "package://nope/x.stl",
    "example-robot-data:",
    "example-robot-data:../../..",
    "pelvis",
    "\u{1F600}",
    "a\u{0}b",
];

/// Bytes that break binary headers.
const INTERESTING_BYTES: &[u8] = &[
    0x00, 0x01, 0x7f, 0x80, 0xff, b'\n', b' ', b'{', b'(', b',', b'\'',
];

/// A byte-level mutation of `data` (bit flip, byte set, insert, delete, duplicate, cut, splice
/// with `other`).
fn mutate_bytes(data: &mut Vec<u8>, other: &[u8], rng: &mut StdRng) {
    let len = data.len();
    let pos = |rng: &mut StdRng, n: usize| if n == 0 { 0 } else { rng.random_range(0..n) };
    match rng.random_range(0..9) {
        0 if len > 0 => {
            let i = pos(rng, len);
            data[i] ^= 1 << rng.random_range(0..8);
        }
        1 if len > 0 => {
            let i = pos(rng, len);
            data[i] = INTERESTING_BYTES[rng.random_range(0..INTERESTING_BYTES.len())];
        }
        2 => {
            let i = pos(rng, len + 1);
            let n = rng.random_range(1..9);
            let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            data.splice(i..i, bytes);
        }
        3 if len > 0 => {
            let i = pos(rng, len);
            let n = rng.random_range(1..=(len - i).min(64));
            data.drain(i..i + n);
        }
        4 if len > 0 => {
            let i = pos(rng, len);
            let n = rng.random_range(1..=(len - i).min(256));
            let chunk = data[i..i + n].to_vec();
            let j = pos(rng, len + 1);
            data.splice(j..j, chunk);
        }
        5 => data.truncate(pos(rng, len + 1)),
        6 if !other.is_empty() => {
            // Splice: this input's head, the other's tail.
            let i = pos(rng, len + 1);
            let j = pos(rng, other.len());
            data.truncate(i);
            data.extend_from_slice(&other[j..]);
        }
        7 if len >= 4 => {
            // An interesting little-endian integer over 1, 2 or 4 bytes.
            let w = [1usize, 2, 4][rng.random_range(0..3)];
            let i = pos(rng, len - w + 1);
            let v: u32 =
                [0, 1, 0x7f, 0x80, 0xff, 0xffff, 0x7fff_ffff, u32::MAX][rng.random_range(0..8)];
            data[i..i + w].copy_from_slice(&v.to_le_bytes()[..w]);
        }
        _ => {
            let i = pos(rng, len + 1);
            let t = STRUCTURE_TOKENS[rng.random_range(0..STRUCTURE_TOKENS.len())];
            data.splice(i..i, t.bytes());
        }
    }
}

/// The byte ranges of the number tokens of a text (a digit run with its sign, point, exponent).
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && (text[s - 1] == b'-' || text[s - 1] == b'+') {
                s -= 1;
            }
            let mut e = i;
            while e < text.len() && (text[e].is_ascii_alphanumeric() || b".+-".contains(&text[e])) {
                e += 1;
            }
            spans.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    spans
}

/// The byte ranges of the quoted strings and `key: value` values of a text.
fn value_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        if c == b'"' || c == b'\'' {
            if let Some(n) = text[i + 1..].iter().position(|&b| b == c) {
                spans.push((i + 1, i + 1 + n));
                i += n + 2;
                continue;
            }
        } else if c == b':' && text.get(i + 1) == Some(&b' ') {
            let s = i + 2;
            let e = text[s..]
                .iter()
                .position(|&b| b"\n,}#".contains(&b))
                .map_or(text.len(), |n| s + n);
            spans.push((s, e));
        }
        i += 1;
    }
    spans
}

/// Line ranges of a text (each with its newline).
fn lines(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < text.len() {
        out.push((s, text.len()));
    }
    out
}

/// A structured mutation of a text format (YAML, JSON, XML): a number or a value replaced by an
/// interesting one, a line deleted, duplicated, moved or re-indented, a tag or key renamed.
fn mutate_text(data: &mut Vec<u8>, rng: &mut StdRng) {
    let pick = |rng: &mut StdRng, v: &[(usize, usize)]| v[rng.random_range(0..v.len())];
    match rng.random_range(0..6) {
        0 => {
            let spans = number_spans(data);
            if !spans.is_empty() {
                let (s, e) = pick(rng, &spans);
                let n = INTERESTING_NUMBERS[rng.random_range(0..INTERESTING_NUMBERS.len())];
                data.splice(s..e, n.bytes());
                return;
            }
            mutate_bytes(data, &[], rng);
        }
        1 => {
            let spans = value_spans(data);
            if !spans.is_empty() {
                let (s, e) = pick(rng, &spans);
                let v = match rng.random_range(0..3) {
                    0 => INTERESTING_STRINGS[rng.random_range(0..INTERESTING_STRINGS.len())]
                        .to_string(),
                    1 => INTERESTING_NUMBERS[rng.random_range(0..INTERESTING_NUMBERS.len())]
                        .to_string(),
                    _ => "x".repeat(rng.random_range(1..5000)),
                };
                data.splice(s..e, v.bytes());
                return;
            }
            mutate_bytes(data, &[], rng);
        }
        2 | 3 => {
            let ls = lines(data);
            if ls.is_empty() {
                return mutate_bytes(data, &[], rng);
            }
            let (s, e) = pick(rng, &ls);
            let line = data[s..e].to_vec();
            match rng.random_range(0..4) {
                0 => {
                    data.drain(s..e);
                }
                1 => {
                    data.splice(s..s, line);
                }
                2 => {
                    data.drain(s..e);
                    let ls = lines(data);
                    let at = if ls.is_empty() { 0 } else { pick(rng, &ls).0 };
                    data.splice(at..at, line);
                }
                _ => {
                    // Indentation is YAML's structure: shift the line in or out.
                    if rng.random_bool(0.5) {
                        data.splice(s..s, b"  ".iter().copied());
                    } else if data[s..e].starts_with(b"  ") {
                        data.drain(s..s + 2);
                    }
                }
            }
        }
        4 => {
            // Rename a word (a key, tag or attribute name) to another word of the file.
            let text = String::from_utf8_lossy(data).into_owned();
            let words: Vec<(usize, &str)> = text
                .match_indices(|c: char| c.is_ascii_alphabetic() || c == '_')
                .map(|(i, _)| i)
                .filter(|&i| i == 0 || !text.as_bytes()[i - 1].is_ascii_alphanumeric())
                .map(|i| {
                    let e = text[i..]
                        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                        .map_or(text.len(), |n| i + n);
                    (i, &text[i..e])
                })
                .collect();
            if words.len() < 2 {
                return mutate_bytes(data, &[], rng);
            }
            let (i, w) = words[rng.random_range(0..words.len())];
            let (_, other) = words[rng.random_range(0..words.len())];
            let mut out = text[..i].to_string();
            out.push_str(other);
            out.push_str(&text[i + w.len()..]);
            *data = out.into_bytes();
        }
        _ => mutate_bytes(data, &[], rng),
    }
}

/// A structured mutation of an `.npy` file: its header rewritten with another dtype, shape,
/// order, version or length field, or its payload cut or grown (the npy format, numpy's
/// `lib/format.py`: magic, version, header length, a Python dict literal padded to 64 bytes).
fn mutate_npy(data: &mut Vec<u8>, rng: &mut StdRng) {
    const DESCRS: &[&str] = &[
        "<f4", "<f8", ">f4", ">f8", "|f1", "<f2", "<f16", "<i4", "<i8", "|u1", "|b1", "<c8", "|O",
        "<U3", "|V8", "f4", "", "<f4<f4",
    ];
    const DIMS: &[&str] = &[
        "0",
        "1",
        "2",
        "3",
        "21",
        "22",
        "170",
        "251",
        "263",
        "-1",
        "2147483648",
        "4294967297",
        "9223372036854775807",
        "18446744073709551615",
        "99999999999999999999",
        "1.5",
        "'a'",
    ];
    let header_end = if data.len() >= 10 && data.starts_with(b"\x93NUMPY") {
        let v1 = data[6] == 1;
        let (start, n) = if v1 {
            (10, u16::from_le_bytes([data[8], data[9]]) as usize)
        } else if data.len() >= 12 {
            (
                12,
                u32::from_le_bytes([data[8], data[9], data[10], data[11]]) as usize,
            )
        } else {
            return mutate_bytes(data, &[], rng);
        };
        (start + n).min(data.len())
    } else {
        return mutate_bytes(data, &[], rng);
    };
    let payload = data[header_end..].to_vec();
    let descr = DESCRS[rng.random_range(0..DESCRS.len())];
    let ndim = [0, 1, 2, 3, 3, 3, 4, 4, 5, 33][rng.random_range(0..10)];
    let dims: Vec<&str> = (0..ndim)
        .map(|_| DIMS[rng.random_range(0..DIMS.len())])
        .collect();
    let shape = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let fortran = ["False", "True", "0", "None"][rng.random_range(0..4)];
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
    if rng.random_bool(0.1) {
        dict = dict.replace("'descr'", "'dtype'");
    }
    let version = [1u8, 2, 3, 0, 9][rng.random_range(0..5)];
    let prefix = if version == 1 { 10 } else { 12 };
    let pad = (64 - (prefix + dict.len() + 1) % 64) % 64;
    let mut header = dict.into_bytes();
    header.extend(std::iter::repeat_n(b' ', pad));
    header.push(b'\n');
    let mut len_field = header.len() as u32;
    if rng.random_bool(0.15) {
        len_field = [0, 1, 63, 65535, u32::MAX, len_field + 64][rng.random_range(0..6)];
    }
    let mut out = b"\x93NUMPY".to_vec();
    out.push(version);
    out.push(0);
    if version == 1 {
        out.extend_from_slice(&(len_field as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&len_field.to_le_bytes());
    }
    out.extend_from_slice(&header);
    let payload_len = match rng.random_range(0..5) {
        0 => payload.len(),
        1 => payload.len() / 2,
        2 => 0,
        3 => payload.len().saturating_sub(1),
        _ => payload.len() + 4,
    };
    out.extend((0..payload_len).map(|i| payload.get(i).copied().unwrap_or(0xff)));
    *data = out;
}

/// The kind of file a loader reads, which picks the structured mutations.
#[derive(Clone, Copy)]
enum Format {
    Npy,
    Text,
}

/// One fuzz input from `seeds`: a seed with 1..=[`MAX_STACKED`] mutations stacked.
fn next_input(seeds: &[Vec<u8>], format: Format, rng: &mut StdRng) -> Vec<u8> {
    let mut data = seeds[rng.random_range(0..seeds.len())].clone();
    let other = &seeds[rng.random_range(0..seeds.len())];
    for _ in 0..rng.random_range(1..=MAX_STACKED) {
        match (format, rng.random_range(0..3)) {
            (Format::Npy, 0) => mutate_npy(&mut data, rng),
            (Format::Text, 0 | 1) => mutate_text(&mut data, rng),
            _ => mutate_bytes(&mut data, other, rng),
        }
        data.truncate(MAX_INPUT_BYTES);
    }
    data
}

// ---------------------------------------------------------------------------------------------
// The harness

/// What one loader run found.
#[derive(Debug, Default)]
struct Report {
    inputs: usize,
    loaded: usize,
    errors: usize,
    /// Inputs that panicked (saved under `target/fuzz-crashes/`).
    panics: Vec<PathBuf>,
    /// Errors that did not name the file.
    unnamed: Vec<String>,
}

/// Runs `load` on `input` written to `path`: a load, an error naming `path` (counted), or a
/// panic (the input saved).
fn check_one(
    name: &str,
    path: &Path,
    input: &[u8],
    load: &dyn Fn(&Path) -> anyhow::Result<()>,
    report: &mut Report,
) {
    std::fs::write(path, input).unwrap();
    report.inputs += 1;
    match catch_unwind(AssertUnwindSafe(|| load(path))) {
        Ok(Ok(())) => report.loaded += 1,
        Ok(Err(e)) => {
            report.errors += 1;
            let msg = format!("{e:#}");
            if !msg.contains(&path.display().to_string()) && report.unnamed.len() < 5 {
                report.unnamed.push(msg);
            }
        }
        Err(_) => {
            let dir = repo().join("target/fuzz-crashes").join(name);
            std::fs::create_dir_all(&dir).unwrap();
            let file_name = path.file_name().unwrap().to_string_lossy();
            let saved = dir.join(format!("{:016x}-{file_name}", fnv1a(input)));
            std::fs::write(&saved, input).unwrap();
            report.panics.push(saved);
        }
    }
}

thread_local! {
    /// Whether this thread's panics are expected (a fuzzed loader's), so not printed.
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Silences the panic messages of this thread while it fuzzes (each panic is recorded with its
/// input); other threads' (the other tests') still print. The hook is installed once, as the
/// test threads share it.
fn quiet_panics_on_this_thread(on: bool) {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET_PANICS.with(|q| q.get()) {
                default(info)
            }
        }));
    });
    QUIET_PANICS.with(|q| q.set(on));
}

/// FNV-1a, the name of a saved crashing input.
fn fnv1a(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Fuzzes `load` from `seeds` (each must load: they are valid files), after replaying the kept
/// regression inputs of `tests/data/fuzz/<name>/`. `file_name` is the name the input is written
/// as (in a fresh folder). Asserts no panic and that every error names the file.
fn fuzz(
    name: &str,
    file_name: &str,
    format: Format,
    seeds: Vec<Vec<u8>>,
    cases: usize,
    load: &dyn Fn(&Path) -> anyhow::Result<()>,
) -> Report {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(file_name);
    for (k, s) in seeds.iter().enumerate() {
        std::fs::write(&path, s).unwrap();
        if let Err(e) = load(&path) {
            panic!("{name}: seed {k} does not load: {e:#}");
        }
    }
    if matches!(Budget::new(cases), Budget::Until(_)) {
        // An abort (not a panic: e.g. a failed allocation) ends the process; the input that
        // did it is then the file left here.
        eprintln!("fuzz {name}: each input is written to {}", path.display());
    }
    quiet_panics_on_this_thread(true);
    let mut report = Report::default();
    let kept = repo().join("tests/data/fuzz").join(name);
    let mut regressions: Vec<PathBuf> = std::fs::read_dir(&kept)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    regressions.sort();
    for r in &regressions {
        check_one(name, &path, &std::fs::read(r).unwrap(), load, &mut report);
    }
    let budget = Budget::new(cases);
    let mut rng = StdRng::seed_from_u64(seed() ^ fnv1a(name.as_bytes()));
    let t0 = Instant::now();
    let mut done = 0;
    while budget.more(done) {
        let input = next_input(&seeds, format, &mut rng);
        check_one(name, &path, &input, load, &mut report);
        done += 1;
    }
    quiet_panics_on_this_thread(false);
    // Nothing but the input itself is left in the folder: no partial or temporary file.
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != file_name)
        .collect();
    assert!(
        left.is_empty(),
        "{name}: files left beside the input: {left:?}"
    );
    eprintln!(
        "fuzz {name}: {} inputs ({} kept regressions) in {:.1} s, seed {}: {} loaded, {} errors, {} panics",
        report.inputs,
        regressions.len(),
        t0.elapsed().as_secs_f64(),
        seed(),
        report.loaded,
        report.errors,
        report.panics.len()
    );
    assert!(
        report.panics.is_empty(),
        "{name}: {} inputs panicked, saved as {:?} (keep them in tests/data/fuzz/{name}/)",
        report.panics.len(),
        report.panics
    );
    assert!(
        report.unnamed.is_empty(),
        "{name}: errors that do not name the file: {:#?}",
        report.unnamed
    );
    assert!(report.errors > 0, "{name}: no mutated input was refused");
    report
}

/// `rel` of the reference data, if present.
fn shared_file(rel: &str) -> Option<Vec<u8>> {
    common::shared(rel).map(|p| std::fs::read(p).unwrap())
}

/// The npy seeds: the real 012314 joints and features and MDM outputs (../shared), the shipped
/// Mean.npy, and a float64 batch `[2, T, 22, 3]` (`reindiffuse generate`'s layout).
fn npy_seeds() -> Vec<Vec<u8>> {
    let mut seeds: Vec<Vec<u8>> = [
        "reference/humanml3d/new_joints/012314.npy",
        "reference/humanml3d/new_joint_vecs/012314.npy",
        "reference/mdm_outputs/walk_pick_up_toolbox_0.npy",
    ]
    .iter()
    .filter_map(|r| shared_file(r))
    .collect();
    seeds.push(std::fs::read(repo().join("models/default/Mean.npy")).unwrap());
    let (joints, _) = common::real_or_synthetic();
    let t = joints.dim().0.min(40);
    let batch = ndarray::stack![
        ndarray::Axis(0),
        joints.slice(ndarray::s![..t, .., ..]),
        joints.slice(ndarray::s![..t, .., ..])
    ]
    .mapv(f64::from);
    let mut b = Vec::new();
    ndarray_npy::WriteNpyExt::write_npy(&batch, &mut b).unwrap();
    seeds.push(b);
    seeds
}

#[test]
fn npy_joints_reader_survives_mutated_files() {
    use reindiffuse::motion::io;
    fuzz(
        "npy",
        "joints.npy",
        Format::Npy,
        npy_seeds(),
        SHORT_CASES,
        &|p| {
            // The three readers the tools use. An input loads when it reads as an array (the
            // shape checks of the other two may refuse it); an error of any of them that does
            // not name the file is the one returned, so the harness flags it.
            let shown = p.display().to_string();
            let errors = [
                io::read_npy(p).err(),
                io::read_motion(p).err(),
                io::read_motion_joints(p, 0).err(),
                io::read_motion_joints(p, 1).err(),
            ];
            let mut errors = errors.into_iter().flatten();
            match errors.find(|e| !format!("{e:#}").contains(&shown)) {
                Some(unnamed) => Err(unnamed),
                None => io::read_npy(p).map(drop),
            }
        },
    );
}

/// The G1 URDF of example-robot-data and its share folder.
fn g1_urdf() -> (Vec<u8>, PathBuf) {
    let share = reindiffuse::robot::assets::example_robot_data().unwrap();
    let urdf = share.join("robots/g1_description/urdf/g1_29dof_rev_1_0.urdf");
    (std::fs::read(urdf).unwrap(), share)
}

#[test]
fn urdf_loaders_survive_mutated_files() {
    let humanoid = std::fs::read(repo().join("urdf/humanoid.urdf")).unwrap();
    let (g1, share) = g1_urdf();
    let packages = HashMap::from([("example-robot-data".to_string(), share)]);
    fuzz(
        "urdf",
        "robot.urdf",
        Format::Text,
        vec![humanoid, g1],
        SHORT_CASES,
        &|p| {
            // The node's humanoid (urdf_path) and the joint maps' robot model (with its meshes).
            let text = std::fs::read_to_string(p);
            if let Ok(text) = text {
                let _ = reindiffuse::robot::Humanoid::from_urdf_str(&text);
            }
            reindiffuse::robot::model::Robot::load(p, packages.clone()).map(drop)
        },
    );
}

#[test]
fn joint_map_loader_survives_mutated_files() {
    let seeds = ["urdf/g1.yaml", "urdf/talos.yaml", "urdf/talos_soles.yaml"]
        .iter()
        .map(|f| std::fs::read(repo().join(f)).unwrap())
        .collect();
    fuzz(
        "joint_map",
        "robot.yaml",
        Format::Text,
        seeds,
        SHORT_CASES_JOINT_MAP,
        &|p| reindiffuse::robot::joint_map::JointMap::load(p).map(drop),
    );
}

#[test]
fn params_file_parser_survives_mutated_files() {
    use reindiffuse::ros::params::{LaunchArgs, NodeParams};
    let seeds = vec![std::fs::read(repo().join("params/motion_node.yaml")).unwrap()];
    fuzz(
        "params",
        "motion_node.yaml",
        Format::Text,
        seeds,
        SHORT_CASES,
        &|p| {
            // As motion_node reads `--params-file`: the file's sections, the names resolved,
            // then the whole set checked.
            let launch = LaunchArgs {
                params_files: vec![p.to_path_buf()],
                ..LaunchArgs::default()
            };
            NodeParams::from_launch(&launch).map(drop)
        },
    );
}

#[test]
fn checkpoint_config_loader_survives_mutated_files() {
    let mut seeds = vec![std::fs::read(repo().join("models/default/config.json")).unwrap()];
    seeds.extend(shared_file("fixtures/mdm_parity_small/config.json"));
    fuzz(
        "config",
        "config.json",
        Format::Text,
        seeds,
        SHORT_CASES,
        &|p| reindiffuse::model::Config::load(p).map(drop),
    );
}

/// Inputs of [`bad_inputs_leave_no_output_file`] per loader.
const CLI_CASES: usize = 4;

/// The first `n` mutated inputs of `seeds` that `load` refuses.
fn refused_inputs(
    seeds: &[Vec<u8>],
    format: Format,
    file: &Path,
    n: usize,
    load: &dyn Fn(&Path) -> anyhow::Result<()>,
) -> Vec<Vec<u8>> {
    let mut rng = StdRng::seed_from_u64(DEFAULT_SEED);
    let mut out = Vec::new();
    while out.len() < n {
        let input = next_input(seeds, format, &mut rng);
        std::fs::write(file, &input).unwrap();
        if load(file).is_err() {
            out.push(input);
        }
    }
    out
}

/// Bad joints and bad joint maps through `reindiffuse retarget` with every output asked for
/// (trajectory JSON, CSV, NPZ): the command fails naming the bad file, and none of the outputs,
/// nor a temporary file, is left.
#[test]
fn bad_inputs_leave_no_output_file() {
    use reindiffuse::motion::io::read_motion_joints;
    use reindiffuse::robot::joint_map::JointMap;
    let dir = tempfile::tempdir().unwrap();
    let good_joints = dir.path().join("good.npy");
    let (joints, _) = common::real_or_synthetic();
    reindiffuse::motion::io::write_npy(&good_joints, &joints.into_dyn()).unwrap();
    let probe = dir.path().join("probe");
    let bad_npy = refused_inputs(&npy_seeds(), Format::Npy, &probe, CLI_CASES, &|p| {
        read_motion_joints(p, 0).map(drop)
    });
    let map_seed = vec![std::fs::read(repo().join("urdf/g1.yaml")).unwrap()];
    let probe_map = dir.path().join("probe.yaml");
    let bad_maps = refused_inputs(&map_seed, Format::Text, &probe_map, CLI_CASES, &|p| {
        JointMap::load(p).map(drop)
    });
    std::fs::remove_file(&probe).unwrap();
    std::fs::remove_file(&probe_map).unwrap();
    let cases = bad_npy
        .into_iter()
        .map(|b| ("joints.npy", b, false))
        .chain(bad_maps.into_iter().map(|b| ("robot.yaml", b, true)));
    for (k, (name, bytes, is_map)) in cases.enumerate() {
        let input = dir.path().join(format!("{k}-{name}"));
        std::fs::write(&input, &bytes).unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut cmd = common::reindiffuse();
        cmd.arg("retarget");
        if is_map {
            cmd.arg(&good_joints).arg("--robot").arg(&input);
        } else {
            cmd.arg(&input);
        }
        let o = cmd
            .arg("-o")
            .arg(out.path().join("traj.json"))
            .arg("--csv")
            .arg(out.path().join("traj.csv"))
            .arg("--npz")
            .arg(out.path().join("traj.npz"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "case {k} ({name}) succeeded");
        assert!(
            err.contains(&input.display().to_string()),
            "case {k}: the error does not name {}: {err}",
            input.display()
        );
        let left: Vec<_> = std::fs::read_dir(out.path()).unwrap().collect();
        assert!(left.is_empty(), "case {k}: files left: {left:?}");
    }
}
