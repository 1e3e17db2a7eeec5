//! Caption paraphrases: a synonym grammar over the generator's own captions, for a wider
//! vocabulary than the families' 4-6 predicates.
//!
//! HumanML3D's captions come from many annotators (about 3 per motion, thousands of distinct
//! verbs); the families here write each action a handful of ways, so a model trained on them meets
//! "backs away" or "swerves" for the first time at inference and falls back on the nearest caption
//! it knows ("backs up" came out as a squat). Each [`Rule`] rewrites one phrase of a caption into
//! other phrasings that mean the same motion, keeping its side (`{d}`: left / right), its rotation
//! (`{r}`: clockwise / counterclockwise) and its possessive (`{p}`). A paraphrase applies some of
//! the rules that match, so one caption gives several sentences. The draws come from their own
//! stream (see `corpus::CorpusOptions::paraphrases`): the motions and the generator's captions stay
//! bit for bit what they were.
use rand::Rng;

/// One phrase and the phrasings it may become. Placeholders: `{d}` a side (`left`, `right`),
/// `{r}` a rotation (`clockwise`, `counterclockwise`), `{p}` a possessive (`his`, `her`,
/// `their`); a rule keeps each placeholder's value. A `from` starting with `^` matches only at
/// the start of the caption (the subject).
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    /// The phrase replaced.
    pub from: &'static str,
    /// Its replacements (one is drawn).
    pub to: &'static [&'static str],
}

const fn rule(from: &'static str, to: &'static [&'static str]) -> Rule {
    Rule { from, to }
}

/// The grammar, over the predicates of `families` and the subjects of `synth::SUBJECTS`.
pub const RULES: &[Rule] = &[
    // Subjects (possessives stay right: "their" for the neutral ones).
    rule(
        "^a person",
        &[
            "an individual",
            "somebody",
            "a subject",
            "the character",
            "a robot",
            "the actor",
        ],
    ),
    rule("^someone", &["somebody", "an individual", "a person"]),
    rule(
        "^the person",
        &["this person", "the individual", "the subject", "the robot"],
    ),
    rule("^a human", &["a human being", "a humanoid", "a robot"]),
    rule(
        "^the figure",
        &["the character", "the avatar", "the humanoid"],
    ),
    rule("^a man", &["a guy", "a boy", "a gentleman", "an old man"]),
    rule("^the man", &["the guy", "this man", "the boy"]),
    rule(
        "^a woman",
        &["a lady", "a girl", "this woman", "a young woman"],
    ),
    // Walking forward.
    rule(
        "walks forward",
        &[
            "walks ahead",
            "goes forward",
            "strolls forward",
            "heads forward",
            "paces forward",
            "proceeds forward",
            "walks on",
        ],
    ),
    rule(
        "walks straight ahead",
        &[
            "heads straight ahead",
            "goes straight on",
            "walks directly forward",
        ],
    ),
    rule(
        "moves forward",
        &["advances", "goes ahead", "makes its way forward"],
    ),
    rule(
        "in a straight line",
        &["along a straight path", "in a line"],
    ),
    // Walking backward.
    rule(
        "walks backward",
        &[
            "walks in reverse",
            "moves backwards",
            "goes backward",
            "backs up",
            "backs away",
            "retreats",
            "walks back",
            "reverses",
        ],
    ),
    rule(
        "walks backwards",
        &[
            "backs up",
            "goes backwards",
            "retreats backwards",
            "walks back",
            "moves in reverse",
        ],
    ),
    rule(
        "is walking backwards",
        &[
            "is backing up",
            "is moving backwards",
            "is retreating",
            "is walking in reverse",
        ],
    ),
    rule(
        "steps back carefully",
        &[
            "backs away carefully",
            "retreats carefully",
            "carefully moves back",
            "steps backward with care",
        ],
    ),
    rule(
        "moves backward while facing forward",
        &[
            "backs up while facing forward",
            "retreats while still facing ahead",
            "moves back facing the front",
            "goes backwards without turning around",
        ],
    ),
    rule("steps backward", &["steps back", "backward steps"]),
    // Side steps.
    rule(
        "walks sideways to the {d}",
        &[
            "sidesteps to the {d}",
            "steps sideways to the {d}",
            "moves sideways to the {d}",
            "walks to the {d} sideways",
            "strafes to the {d}",
            "crab walks to the {d}",
            "slides to the {d} with side steps",
        ],
    ),
    rule(
        "side steps to the {d}",
        &[
            "sidesteps to the {d}",
            "takes side steps to the {d}",
            "steps to the {d} sideways",
        ],
    ),
    rule(
        "shuffles sideways to {p} {d}",
        &[
            "shuffles to {p} {d}",
            "side-shuffles to {p} {d}",
            "moves sideways to {p} {d}",
        ],
    ),
    rule(
        "steps sideways toward the {d}",
        &[
            "moves sideways toward the {d}",
            "sidles toward the {d}",
            "sidesteps toward the {d}",
        ],
    ),
    rule(
        "moves to the {d} with side steps",
        &[
            "travels to the {d} with side steps",
            "goes to the {d} stepping sideways",
        ],
    ),
    // Turning while walking.
    rule(
        "and turns {d}",
        &[
            "and veers {d}",
            "and bears {d}",
            "and makes a {d} turn",
            "and heads {d}",
            "and curves {d}",
            "and swings {d}",
            "and turns to the {d}",
        ],
    ),
    rule(
        "turning to {p} {d}",
        &[
            "bearing to {p} {d}",
            "curving to {p} {d}",
            "veering to {p} {d}",
            "swinging to {p} {d}",
        ],
    ),
    rule(
        "changes direction to the {d}",
        &[
            "changes course to the {d}",
            "veers off to the {d}",
            "swerves to the {d}",
            "steers to the {d}",
            "heads off to the {d}",
        ],
    ),
    rule(
        "curves to the {d}",
        &["bends to the {d}", "veers to the {d}", "arcs to the {d}"],
    ),
    // Circles.
    rule(
        "walks in a circle",
        &[
            "walks around in a circle",
            "walks in a loop",
            "goes around in a circle",
            "walks round in a circle",
            "walks in a ring",
            "walks a circle",
        ],
    ),
    rule(
        "walks in a {r} circle",
        &[
            "walks a {r} circle",
            "walks in a {r} loop",
            "goes around {r}",
            "walks around {r}",
            "walks round in a {r} circle",
            "makes a {r} circle on foot",
        ],
    ),
    rule(
        "walks around in a circle to the {d}",
        &[
            "walks a loop to the {d}",
            "circles around to the {d}",
            "goes round in a circle to the {d}",
            "walks around in a circle toward the {d}",
            "loops around to the {d}",
        ],
    ),
    rule(
        "in a circle, turning {d}",
        &["in a circle, curving {d}", "in a loop, turning {d}"],
    ),
    rule(
        "circles {r}",
        &[
            "loops {r}",
            "goes around {r}",
            "walks around {r}",
            "circles around {r}",
        ],
    ),
    rule("counterclockwise", &["anticlockwise", "counter-clockwise"]),
    // Turning in place.
    rule(
        "turns {d} in place",
        &[
            "turns {d} on the spot",
            "rotates {d} in place",
            "pivots {d} in place",
            "spins {d} on the spot",
            "turns {d} without walking",
            "turns {d} while standing still",
        ],
    ),
    rule(
        "rotates in place to {p} {d}",
        &[
            "rotates on the spot to {p} {d}",
            "pivots to {p} {d}",
            "swivels to {p} {d}",
            "spins in place to {p} {d}",
        ],
    ),
    rule(
        "stands and turns {d}",
        &[
            "stands still and turns {d}",
            "stays in place and turns {d}",
            "turns {d} while standing",
        ],
    ),
    rule(
        "turns around to the {d}",
        &[
            "spins around to the {d}",
            "turns all the way around to the {d}",
        ],
    ),
    // Waving.
    rule(
        "waves with the {d} hand",
        &[
            "waves using the {d} hand",
            "waves the {d} hand",
            "waves hello with the {d} hand",
            "waves goodbye with the {d} hand",
            "gives a wave with the {d} hand",
            "waves with the {d} arm",
        ],
    ),
    rule(
        "raises {p} {d} hand and waves",
        &[
            "lifts {p} {d} hand and waves",
            "puts {p} {d} hand up and waves",
            "raises {p} {d} arm and waves",
            "holds up {p} {d} hand and waves",
        ],
    ),
    rule(
        "waves hello with {p} {d} arm",
        &[
            "waves hi with {p} {d} arm",
            "waves goodbye with {p} {d} arm",
            "says hello waving {p} {d} arm",
        ],
    ),
    rule(
        "waves {p} {d} hand",
        &[
            "waves {p} {d} hand in greeting",
            "waves {p} {d} hand to say hi",
            "gives a wave of {p} {d} hand",
        ],
    ),
    // Kicking.
    rule(
        "kicks with the {d} leg",
        &[
            "kicks using the {d} leg",
            "kicks out with the {d} leg",
            "does a kick with the {d} leg",
            "kicks the air with the {d} leg",
            "throws a kick with the {d} leg",
            "kicks with the {d} foot",
        ],
    ),
    rule(
        "kicks forward with {p} {d} foot",
        &[
            "kicks ahead with {p} {d} foot",
            "kicks out with {p} {d} foot",
            "kicks {p} {d} foot forward",
            "kicks straight out with {p} {d} foot",
        ],
    ),
    rule(
        "front kick with the {d} leg",
        &[
            "front kick with the {d} foot",
            "forward kick with the {d} leg",
        ],
    ),
    rule(
        "lifts {p} {d} leg and kicks",
        &[
            "raises {p} {d} leg and kicks",
            "brings up {p} {d} leg and kicks",
        ],
    ),
    // Punching.
    rule(
        "punches with the {d} hand",
        &[
            "punches using the {d} hand",
            "punches with the {d} arm",
            "throws a punch with the {d} hand",
            "hits forward with the {d} hand",
            "boxes with the {d} hand",
            "punches the air with the {d} hand",
        ],
    ),
    rule(
        "punches forward with {p} {d} fist",
        &[
            "punches ahead with {p} {d} fist",
            "punches straight out with {p} {d} fist",
            "thrusts {p} {d} fist forward",
            "punches forward with {p} {d} hand",
        ],
    ),
    rule(
        "jabs with {p} {d} arm",
        &[
            "jabs forward with {p} {d} arm",
            "throws a jab with {p} {d} arm",
            "jabs with {p} {d} hand",
        ],
    ),
    rule(
        "throws a {d} punch",
        &["throws a {d} jab", "lands a {d} punch", "does a {d} punch"],
    ),
    // Jogging, running, jumping.
    rule("jogs forward", &["jogs ahead", "trots forward", "jogs on"]),
    rule(
        "runs forward",
        &["runs ahead", "dashes forward", "races forward"],
    ),
    rule(
        "sprints forward",
        &["dashes forward at full speed", "sprints ahead"],
    ),
    rule(
        "jumps forward",
        &["leaps ahead", "jumps ahead", "bounds forward"],
    ),
    rule(
        "jumps in place",
        &[
            "jumps on the spot",
            "hops in place",
            "jumps without moving forward",
        ],
    ),
    rule(
        "jumps up and down",
        &["bounces up and down", "hops up and down"],
    ),
    // Squats, sitting, picking up, standing.
    rule(
        "squats down and stands back up",
        &[
            "crouches down and gets back up",
            "squats and rises again",
            "does a squat and stands up",
        ],
    ),
    rule("sits down", &["takes a seat", "sits"]),
    rule("stands back up", &["gets back up", "rises again"]),
    rule("bends down", &["leans down", "stoops down"]),
    rule(
        "picks something up",
        &["picks an object up", "lifts something up"],
    ),
    rule(
        "stands still",
        &[
            "stands motionless",
            "stays still",
            "remains standing",
            "stands without moving",
        ],
    ),
    rule(
        "steps over an obstacle",
        &[
            "steps over a hurdle",
            "climbs over an obstacle",
            "steps across an obstacle",
        ],
    ),
    // The families robot users asked for (issue 35): phrases only their captions have, so the
    // default corpus's paraphrases stay what they were.
    rule(
        "takes a bow",
        &["makes a bow", "bows politely", "gives a bow"],
    ),
    rule(
        "bows with {p} arms at {p} sides",
        &[
            "bows keeping {p} arms at {p} sides",
            "bows with arms by {p} sides",
        ],
    ),
    rule(
        "claps {p} hands together",
        &["brings {p} palms together", "smacks {p} palms together"],
    ),
    rule(
        "gives a short round of applause",
        &["applauds briefly", "claps a little"],
    ),
    rule(
        "salutes with the {d} hand",
        &[
            "gives a salute with the {d} hand",
            "does a salute using the {d} hand",
        ],
    ),
    rule(
        "gives a military salute",
        &["gives a formal salute", "snaps a salute"],
    ),
    rule(
        "points with the {d} hand",
        &[
            "points using the {d} hand",
            "makes a pointing gesture with the {d} hand",
        ],
    ),
    rule(
        "points at something",
        &["points at an object", "indicates something"],
    ),
    rule(
        "raises both arms",
        &["puts both arms up", "brings both arms up"],
    ),
    rule(
        "puts both hands up in the air",
        &[
            "reaches both hands into the air",
            "holds both hands up high",
        ],
    ),
    rule(
        "holds {p} {d} arm straight up",
        &["keeps {p} {d} arm raised straight up"],
    ),
    rule(
        "stands akimbo",
        &["stands with arms akimbo", "poses with arms akimbo"],
    ),
    rule(
        "puts {p} hands on {p} hips",
        &["sets {p} hands on {p} hips", "rests both hands on {p} hips"],
    ),
    rule(
        "shakes hands with the {d} hand",
        &[
            "shakes hands using the {d} hand",
            "does a handshake with the {d} hand",
        ],
    ),
    rule(
        "reaches out {p} {d} hand for a handshake",
        &[
            "extends {p} {d} hand for a handshake",
            "offers a {d} handed handshake",
        ],
    ),
    rule(
        "throws a ball overhand",
        &[
            "tosses a ball overhand",
            "hurls a ball overhand",
            "throws a ball over the top",
        ],
    ),
    rule("pitches a ball", &["pitches a baseball", "hurls a ball"]),
    rule(
        "marches in place",
        &[
            "marches without going anywhere",
            "does marching steps in place",
        ],
    ),
    rule(
        "balances on the {d} foot",
        &[
            "keeps balance on the {d} foot",
            "stays balanced on the {d} foot",
        ],
    ),
    rule(
        "lunges forward with the {d} leg",
        &[
            "lunges ahead with the {d} leg",
            "does a lunge forward with the {d} leg",
        ],
    ),
    rule(
        "sinks into a lunge",
        &["drops into a lunge", "lowers into a lunge"],
    ),
    rule(
        "stretches {p} arms over {p} head",
        &[
            "stretches {p} arms overhead",
            "reaches {p} arms above {p} head",
        ],
    ),
    rule(
        "crouch walks forward",
        &["walks forward crouching", "creeps forward crouched"],
    ),
    rule(
        "sneaks forward in a crouch",
        &["creeps forward in a crouch", "sneaks ahead crouching"],
    ),
];

/// The values each placeholder stands for.
const PLACEHOLDERS: &[(&str, &[&str])] = &[
    ("{d}", &["left", "right"]),
    ("{r}", &["clockwise", "counterclockwise"]),
    ("{p}", &["his", "her", "their"]),
];

/// `text` with every placeholder of `binding` replaced.
fn bind(text: &str, binding: &[(&str, &str)]) -> String {
    binding
        .iter()
        .fold(text.to_string(), |s, (k, v)| s.replace(k, v))
}

/// Every concrete form of `rule.from` (each placeholder bound to each of its values), with its
/// binding.
fn expansions(from: &str) -> Vec<(String, Vec<(&'static str, &'static str)>)> {
    let mut out = vec![(from.to_string(), Vec::new())];
    for &(key, values) in PLACEHOLDERS {
        if !from.contains(key) {
            continue;
        }
        out = out
            .into_iter()
            .flat_map(|(s, b)| {
                values.iter().map(move |v| {
                    let mut b = b.clone();
                    b.push((key, *v));
                    (s.replace(key, v), b)
                })
            })
            .collect();
    }
    out
}

/// Where `phrase` occurs in `text` as whole words (byte offset), if it does.
fn find_words(text: &str, phrase: &str) -> Option<usize> {
    let anchored = phrase.strip_prefix('^');
    let phrase = anchored.unwrap_or(phrase);
    let boundary = |c: Option<char>| c.is_none_or(|c| !c.is_alphanumeric() && c != '-');
    let mut from = 0;
    while let Some(i) = text[from..].find(phrase).map(|i| i + from) {
        let before = text[..i].chars().next_back();
        let after = text[i + phrase.len()..].chars().next();
        if (anchored.is_none() || i == 0) && boundary(before) && boundary(after) {
            return Some(i);
        }
        if anchored.is_some() {
            return None;
        }
        from = i + 1;
    }
    None
}

/// A match of one rule in a caption: the byte span and the rule's bound alternatives.
struct Match {
    start: usize,
    end: usize,
    to: Vec<String>,
}

/// The rules matching `lower` (a lower-cased caption), longest first, without overlaps.
fn matches(lower: &str) -> Vec<Match> {
    let mut found: Vec<Match> = RULES
        .iter()
        .flat_map(|r| {
            expansions(r.from)
                .into_iter()
                .filter_map(move |(phrase, binding)| {
                    find_words(lower, &phrase).map(|start| Match {
                        start,
                        end: start + phrase.trim_start_matches('^').len(),
                        to: r.to.iter().map(|t| bind(t, &binding)).collect(),
                    })
                })
        })
        .collect();
    found.sort_by_key(|m| (std::cmp::Reverse(m.end - m.start), m.start));
    let mut kept: Vec<Match> = Vec::new();
    for m in found {
        if kept.iter().all(|k| m.end <= k.start || m.start >= k.end) {
            kept.push(m);
        }
    }
    kept.sort_by_key(|m| m.start);
    kept
}

/// Subjects a normalised caption drops from its start: the generator's (`synth::SUBJECTS`), the
/// grammar's and the usual others ("a guy", "somebody", ...), longest first when matched.
const SUBJECT_WORDS: &[&str] = &[
    "a person",
    "someone",
    "the person",
    "a human",
    "a human being",
    "the figure",
    "a man",
    "the man",
    "a woman",
    "the woman",
    "an individual",
    "somebody",
    "a subject",
    "the subject",
    "the character",
    "a robot",
    "the robot",
    "the actor",
    "this person",
    "the individual",
    "a humanoid",
    "the humanoid",
    "the avatar",
    "a guy",
    "the guy",
    "a boy",
    "the boy",
    "a gentleman",
    "an old man",
    "this man",
    "a lady",
    "the lady",
    "a girl",
    "the girl",
    "this woman",
    "a young woman",
    "a figure",
    "the human",
    "he",
    "she",
    "they",
];
/// Possessives and the definite article, dropped by [`normalised_caption`]: "with his left
/// foot", "with the left foot" and "with their left foot" ask for the same motion.
const DETERMINERS: &[&str] = &["his", "her", "their", "its", "your", "my", "the"];

/// Lower case, every character but letters and digits a space, words single-spaced, the
/// determiners dropped.
fn plain_words(text: &str) -> String {
    let lower: String = text
        .to_lowercase()
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { ' ' })
        .collect();
    lower
        .split_whitespace()
        .filter(|w| !DETERMINERS.contains(w))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The grammar's phrasings as (alternative, the phrase it rewrites), both as [`plain_words`],
/// longest alternative first: reading a caption back through them maps every synonym the
/// grammar writes onto the generator's phrase.
fn synonym_pairs() -> &'static [(String, String)] {
    static PAIRS: std::sync::OnceLock<Vec<(String, String)>> = std::sync::OnceLock::new();
    PAIRS.get_or_init(|| {
        let mut pairs: Vec<(String, String)> = RULES
            .iter()
            .filter(|r| !r.from.starts_with('^'))
            .flat_map(|r| {
                expansions(r.from)
                    .into_iter()
                    .flat_map(move |(from, binding)| {
                        let canon = plain_words(&from);
                        r.to.iter()
                            .map(move |t| (plain_words(&bind(t, &binding)), canon.clone()))
                            .collect::<Vec<_>>()
                    })
            })
            .filter(|(alt, canon)| !alt.is_empty() && alt != canon)
            .collect();
        pairs.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then_with(|| a.cmp(b)));
        pairs.dedup_by(|a, b| a.0 == b.0);
        pairs
    })
}

/// A caption as held-out prompts are compared with training captions: lower case, no
/// punctuation, no leading subject ("a person", "a guy", ...), no possessives or "the", and
/// every synonym of `synth::paraphrase`'s grammar read back as the generator's phrase. "A guy
/// kicks out with his left foot twice." becomes "kicks forward with left foot twice".
pub fn normalised_caption(text: &str) -> String {
    let words = surface_caption(text);
    let mut padded = format!(" {words} ");
    for (alt, canon) in synonym_pairs() {
        let needle = format!(" {alt} ");
        if padded.contains(&needle) {
            padded = padded.replace(&needle, &format!(" {canon} "));
        }
    }
    padded.trim().to_string()
}

/// [`normalised_caption`] without the synonyms: lower case, no punctuation, no leading subject,
/// no possessives or "the". What tells a generator caption (which the grammar's synonyms map
/// the held-out prompts onto by design) from a copy of a held-out prompt.
pub fn surface_caption(text: &str) -> String {
    let mut words = plain_words(text);
    let subject = SUBJECT_WORDS
        .iter()
        .map(|s| plain_words(s))
        .filter(|s| words == *s || words.starts_with(&format!("{s} ")))
        .max_by_key(String::len);
    if let Some(s) = subject {
        words = words[s.len()..].trim_start().to_string();
    }
    words
}

/// Whether a caption repeats a held-out prompt: its [`normalised_caption`] contains the
/// prompt's (`held_out`, already normalised) as whole words. "A guy kicks out with his left
/// foot twice." repeats "a man kicks out with his left foot".
pub fn repeats_held_out(caption: &str, held_out: &str) -> bool {
    !held_out.is_empty()
        && format!(" {} ", normalised_caption(caption)).contains(&format!(" {held_out} "))
}

/// Up to `n` distinct paraphrases of `caption` (none equal to it), drawn with `rng`: each applies
/// every matching rule with probability 1/2 (at least one), with one of its phrasings. Fewer
/// (or none) when the caption has few (or no) phrases the rules know. Capitalised, with the
/// caption's final period.
pub fn paraphrases(caption: &str, n: usize, rng: &mut impl Rng) -> Vec<String> {
    let body = caption.trim_end_matches('.');
    let lower = body.to_lowercase();
    let found = matches(&lower);
    let mut out: Vec<String> = Vec::new();
    if found.is_empty() {
        return out;
    }
    for _ in 0..4 * n {
        if out.len() >= n {
            break;
        }
        let forced = rng.random_range(0..found.len());
        let mut s = String::with_capacity(lower.len() + 16);
        let mut at = 0;
        for (k, m) in found.iter().enumerate() {
            s.push_str(&lower[at..m.start]);
            if k == forced || rng.random_bool(0.5) {
                s.push_str(&m.to[rng.random_range(0..m.to.len())]);
            } else {
                s.push_str(&lower[m.start..m.end]);
            }
            at = m.end;
        }
        s.push_str(&lower[at..]);
        let mut c = s.chars();
        let s = match c.next() {
            Some(f) => f.to_uppercase().collect::<String>() + c.as_str() + ".",
            None => continue,
        };
        if s.to_lowercase() != caption.to_lowercase() && !out.contains(&s) {
            out.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn paraphrases_keep_the_side_the_rotation_and_the_possessive() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let p = paraphrases("A man raises his left hand and waves.", 6, &mut rng);
        assert!(p.len() >= 3, "{p:?}");
        for s in &p {
            assert!(
                s.ends_with('.') && s.chars().next().unwrap().is_uppercase(),
                "{s}"
            );
            assert!(s.contains("left") && !s.contains("right"), "{s}");
        }
        let p = paraphrases(
            "The person walks in a counterclockwise circle.",
            8,
            &mut rng,
        );
        assert!(
            p.iter().all(|s| s.contains("counterclockwise")
                || s.contains("anticlockwise")
                || s.contains("counter-clockwise")),
            "{p:?}"
        );
        assert!(
            p.iter().all(|s| !s.to_lowercase().contains(" clockwise")),
            "{p:?}"
        );
        let p = paraphrases("Someone shuffles sideways to their right.", 4, &mut rng);
        assert!(p.iter().all(|s| s.contains("their right")), "{p:?}");
    }

    #[test]
    fn held_out_prompts_match_through_case_punctuation_subject_possessive_and_synonyms() {
        let held = normalised_caption("a man kicks out with his left foot");
        assert!(repeats_held_out(
            "A man kicks out with his left foot twice.",
            &held
        ));
        assert!(repeats_held_out(
            "A guy kicks out with his left foot.",
            &held
        ));
        assert!(repeats_held_out(
            "The person kicks out with her left foot!",
            &held
        ));
        // A synonym of the grammar is the same phrase.
        assert!(repeats_held_out(
            "Somebody kicks ahead with their left foot.",
            &held
        ));
        // The other side, or another motion, is not.
        assert!(!repeats_held_out(
            "A guy kicks out with his right foot twice.",
            &held
        ));
        assert!(!repeats_held_out("A man waves his left hand.", &held));
        // Whole words only: "foot" is not "footwork".
        let h = normalised_caption("someone taps a foot");
        assert!(!repeats_held_out("Someone taps a footwork drill.", &h));
    }

    #[test]
    fn only_whole_phrases_match() {
        // "clockwise" inside "counterclockwise", the subject rule away from the start.
        assert_eq!(find_words("circles counterclockwise", "clockwise"), None);
        assert_eq!(find_words("circles clockwise", "clockwise"), Some(8));
        assert_eq!(find_words("he follows a person", "^a person"), None);
        assert_eq!(find_words("a person waves", "^a person"), Some(0));
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        assert!(paraphrases("Xyz qrs.", 3, &mut rng).is_empty());
    }

    #[test]
    fn every_rule_matches_a_phrase_the_generator_writes() {
        // A rule whose phrase no caption has is dead grammar (a typo in `from`).
        let mut text = String::new();
        for i in 0..600u64 {
            for m in [false, true] {
                let fams = &crate::synth::Family::EXTENDED;
                for c in crate::synth::generate_twin(3, i, fams, m).captions {
                    text.push_str(&c.text.to_lowercase());
                    text.push('\n');
                }
            }
        }
        for r in RULES {
            let hit = expansions(r.from).iter().any(|(phrase, _)| {
                text.lines()
                    .any(|l| find_words(l.trim_end_matches('.'), phrase).is_some())
            });
            assert!(hit, "no generated caption has {:?}", r.from);
        }
    }
}
