//! Captions in HumanML3D text format: `caption#word/POS word/POS ...#start#end`, one per line.
//! Tokens are lower-case lemmas with Universal POS tags (as HumanML3D's spaCy pass writes
//! them); punctuation is dropped. The tagger is a small dictionary over the generator's own
//! vocabulary (every template word is listed), unknown words fall back to NOUN.

/// A caption of a whole motion (`start_s == end_s == 0`) or of the span `[start_s, end_s)`.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptionLine {
    /// The sentence.
    pub text: String,
    /// Span start, seconds (0 with `end_s` 0 = the whole motion).
    pub start_s: f64,
    /// Span end, seconds.
    pub end_s: f64,
}

impl CaptionLine {
    /// One line of a HumanML3D `texts/NAME.txt` file (no newline).
    pub fn to_line(&self) -> String {
        let toks: Vec<String> = tag(&self.text)
            .into_iter()
            .map(|(w, p)| format!("{w}/{p}"))
            .collect();
        format!(
            "{}#{}#{:.1}#{:.1}",
            self.text,
            toks.join(" "),
            self.start_s,
            self.end_s
        )
    }
}

const VERBS: &[&str] = &[
    "walk",
    "turn",
    "run",
    "jog",
    "jump",
    "leap",
    "hop",
    "squat",
    "sit",
    "stand",
    "pick",
    "bend",
    "crouch",
    "reach",
    "lift",
    "wave",
    "raise",
    "kick",
    "punch",
    "throw",
    "step",
    "take",
    "make",
    "do",
    "perform",
    "box",
    "rotate",
    "spin",
    "face",
    "sway",
    "shift",
    "look",
    "wait",
    "move",
    "change",
    "circle",
    "go",
    "get",
    "put",
    "lower",
    "stretch",
    "hold",
    "stop",
    "shuffle",
    "start",
    "lean",
    "sprint",
    "return",
    "swing",
    "rest",
    "grab",
    "set",
    "bounce",
    "pivot",
    "come",
    "keep",
    "head",
    "strike",
    "fight",
    "idle",
    "begin",
    "continue",
    "proceed",
    "jab",
    "curve",
    // The paraphrase grammar's (`synth::paraphrase`).
    "stroll",
    "pace",
    "advance",
    "retreat",
    "back",
    "reverse",
    "sidestep",
    "strafe",
    "slide",
    "sidle",
    "travel",
    "veer",
    "bear",
    "swerve",
    "steer",
    "arc",
    "swivel",
    "stay",
    "remain",
    "give",
    "say",
    "bring",
    "thrust",
    "hit",
    "land",
    "trot",
    "dash",
    "race",
    "bound",
    "rise",
    "stoop",
    "climb",
    "loop",
    "side-shuffle",
    // The added families' (issue 35); none is a word of the default corpus's captions, whose
    // tags stay as they were ("place", "greeting", "out" are).
    "bow",
    "clap",
    "salute",
    "point",
    "applaud",
    "march",
    "stamp",
    "balance",
    "lunge",
    "sink",
    "sneak",
    "creep",
    "pitch",
    "wind",
    "draw",
    "extend",
    "offer",
    "welcome",
    "shake",
    "toss",
    "hurl",
    "smack",
    "snap",
    "pose",
    "indicate",
    "straighten",
    "drop",
];

/// Third-person and -ing forms of a base verb.
fn forms(v: &str) -> [String; 2] {
    let s = match v {
        "do" => "does".to_string(),
        "go" => "goes".to_string(),
        _ if v.ends_with("sh") || v.ends_with("ch") || v.ends_with('x') || v.ends_with('s') => {
            format!("{v}es")
        }
        _ => format!("{v}s"),
    };
    let ing = match v {
        "run" | "sit" | "step" | "stop" | "get" | "put" | "hop" | "jog" | "set" | "spin"
        | "squat" | "begin" => {
            format!("{v}{}ing", &v[v.len() - 1..])
        }
        _ if v.ends_with('e') && !v.ends_with("ee") => format!("{}ing", &v[..v.len() - 1]),
        _ => format!("{v}ing"),
    };
    [s, ing]
}

fn lemma_verb(w: &str) -> Option<&'static str> {
    for &v in VERBS {
        if w == v {
            return Some(v);
        }
        let [s, ing] = forms(v);
        if w == s || w == ing {
            return Some(v);
        }
    }
    match w {
        "took" | "taken" => Some("take"),
        "threw" => Some("throw"),
        "sat" => Some("sit"),
        "hitting" => Some("hit"),
        "stood" => Some("stand"),
        "stretched" => Some("stretch"),
        "made" => Some("make"),
        "folded" => Some("fold"),
        "balanced" => Some("balance"),
        "crouched" => Some("crouch"),
        "raised" => Some("raise"),
        _ => None,
    }
}

fn plural_noun(w: &str) -> Option<&'static str> {
    const NOUNS: &[&str] = &[
        "person",
        "man",
        "woman",
        "human",
        "figure",
        "step",
        "circle",
        "chair",
        "seat",
        "object",
        "floor",
        "ground",
        "hand",
        "arm",
        "leg",
        "foot",
        "knee",
        "time",
        "degree",
        "squat",
        "punch",
        "kick",
        "jump",
        "obstacle",
        "box",
        "line",
        "direction",
        "head",
        "pace",
        "weight",
        "place",
        "side",
        "combination",
        "air",
        "way",
        "arc",
        "curve",
        "item",
        "thing",
        "stride",
        "body",
        "position",
        "speed",
        "hello",
        "goodbye",
        "row",
        "spot",
        "lap",
        "front",
        "height",
        "motion",
        "bar",
        "hip",
        "hurdle",
        "loop",
        "left",
        "right",
        "fist",
        "shoulder",
        "moment",
        "greeting",
        "waist",
        "chest",
        "forehead",
        "brow",
        "finger",
        "distance",
        "handshake",
        "ball",
        "baseball",
        "applause",
        "round",
        "attention",
        "elbow",
        "lunge",
        "palm",
        "bow",
        "clap",
        "salute",
        "gesture",
        "top",
    ];
    if NOUNS.contains(&w) {
        return NOUNS.iter().find(|n| **n == w).copied();
    }
    match w {
        "feet" => Some("foot"),
        "men" => Some("man"),
        "women" => Some("woman"),
        "people" => Some("person"),
        _ => {
            let stem = w
                .strip_suffix("es")
                .filter(|s| NOUNS.contains(s))
                .or(w.strip_suffix('s'));
            stem.and_then(|s| NOUNS.iter().find(|n| **n == s).copied())
        }
    }
}

/// Tag a sentence: `(lemma, UPOS)` per word, punctuation dropped.
pub fn tag(text: &str) -> Vec<(String, &'static str)> {
    let words: Vec<String> = text
        .split(|c: char| c.is_whitespace() || c == ',' || c == '.' || c == ';' || c == '!')
        .filter(|w| !w.is_empty())
        .map(|w| {
            w.trim_matches(|c: char| !c.is_alphanumeric() && c != '-')
                .to_lowercase()
        })
        .filter(|w| !w.is_empty())
        .collect();
    let mut out: Vec<(String, &'static str)> = Vec::with_capacity(words.len());
    for (i, w) in words.iter().enumerate() {
        let next = words.get(i + 1).map(|s| s.as_str()).unwrap_or("");
        let prev = if i > 0 { words[i - 1].as_str() } else { "" };
        let p: (&str, &'static str) = match w.as_str() {
            "a" | "an" | "the" | "his" | "her" | "their" | "its" | "each" | "another" | "some"
            | "this" | "that" => (w, "DET"),
            "someone" | "they" | "themselves" | "it" | "something" | "himself" | "herself"
            | "he" | "she" => (w, "PRON"),
            "is" | "are" | "was" => ("be", "AUX"),
            "and" | "or" | "but" => (w, "CCONJ"),
            "while" | "as" => (w, "SCONJ"),
            "in" | "on" | "to" | "with" | "over" | "at" | "into" | "from" | "toward"
            | "towards" | "of" | "above" | "along" | "behind" | "across" | "by" | "like"
            | "onto" | "for" | "after" | "before" => (w, "ADP"),
            "forward" | "forwards" | "backward" | "backwards" | "slowly" | "quickly"
            | "briskly" | "then" | "again" | "up" | "down" | "around" | "ahead" | "back"
            | "sideways" | "twice" | "once" | "still" | "slightly" | "steadily" | "leisurely"
            | "carefully" | "first" | "finally" | "repeatedly" | "gently" | "rapidly" | "fast"
            | "casually" | "away" | "high" | "briefly" | "continuously" | "off" | "together"
            | "quick" | "here" | "lightly" | "thrice" | "afterwards" | "very" | "hello"
            | "overhand" | "overhead" | "akimbo" | "deeply" | "politely" | "respectfully"
            | "quietly" | "anywhere" => (w, "ADV"),
            "counterclockwise" | "clockwise" => {
                if plural_noun(next).is_some() {
                    (w, "ADJ")
                } else {
                    (w, "ADV")
                }
            }
            "left" | "right" => {
                if plural_noun(next).is_some() && next != "left" && next != "right" {
                    (w, "ADJ")
                } else {
                    (w, "NOUN")
                }
            }
            "slow" | "normal" | "straight" | "low" | "light" | "broad" | "full" | "deep"
            | "other" | "small" | "big" | "short" | "long" | "large" | "relaxed" | "steady"
            | "brisk" | "several" | "few" | "half" | "front" | "single" | "consecutive"
            | "opposite" | "new" | "alternating" | "tall" | "same" | "both" | "upright"
            | "standing" | "seated" | "idle" | "shallow" | "military" | "formal" | "index"
            | "many" => {
                if *w == "front" && (prev == "in" || prev == "the") {
                    (w, "NOUN")
                } else {
                    (w, "ADJ")
                }
            }
            "one" | "two" | "three" | "four" | "five" | "six" | "seven" | "eight" | "nine"
            | "ten" | "ninety" | "forty-five" | "hundred" | "eighty" | "sixty" => (w, "NUM"),
            _ if w.chars().all(|c| c.is_ascii_digit()) => (w, "NUM"),
            _ => {
                if let Some(v) = lemma_verb(w) {
                    // "a kick", "the jump", "two steps", "a clockwise circle": nouns after
                    // determiners, numbers and adjectives.
                    let prev_tag = out.last().map(|(_, t): &(String, &str)| *t).unwrap_or("");
                    let nominal = matches!(prev_tag, "DET" | "NUM" | "ADJ")
                        || (prev == "counterclockwise" || prev == "clockwise");
                    if nominal && plural_noun(w).is_some() {
                        (plural_noun(w).unwrap(), "NOUN")
                    } else {
                        (v, "VERB")
                    }
                } else if let Some(n) = plural_noun(w) {
                    (n, "NOUN")
                } else {
                    (w, "NOUN")
                }
            }
        };
        out.push((p.0.to_string(), p.1));
    }
    out
}

/// Number words for small counts.
pub fn number_word(n: usize) -> &'static str {
    [
        "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ]
    .get(n)
    .copied()
    .unwrap_or("several")
}

/// "once", "twice", "three times", ...
pub fn times_word(n: usize) -> String {
    match n {
        1 => "once".into(),
        2 => "twice".into(),
        _ => format!("{} times", number_word(n)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_like_humanml3d() {
        let line = CaptionLine {
            text: "A man walks forward slowly and then turns to the left.".into(),
            start_s: 0.0,
            end_s: 0.0,
        };
        assert_eq!(
            line.to_line(),
            "A man walks forward slowly and then turns to the left.#a/DET man/NOUN walk/VERB \
             forward/ADV slowly/ADV and/CCONJ then/ADV turn/VERB to/ADP the/DET left/NOUN#0.0#0.0"
        );
        let t = tag("someone kicks with his right leg twice");
        assert_eq!(t[0], ("someone".to_string(), "PRON"));
        assert_eq!(t[1], ("kick".to_string(), "VERB"));
        assert_eq!(t[4], ("right".to_string(), "ADJ"));
        assert_eq!(t[5], ("leg".to_string(), "NOUN"));
        let t = tag("the person is running and takes two steps");
        assert_eq!(t[2], ("be".to_string(), "AUX"));
        assert_eq!(t[3], ("run".to_string(), "VERB"));
        assert_eq!(t[7], ("step".to_string(), "NOUN"));
    }
}
