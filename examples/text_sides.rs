//! How far apart does the pooled MiniLM embedding put captions that differ only in their side?
//! Prints, for caption pairs that swap left/right (and pairs that only paraphrase), the cosine
//! similarity and the norm of the difference, against the spread between unrelated captions; and
//! the per-token features (`minilm-tokens`): the lowest cosine between same-slot tokens, i.e. how
//! far apart the side words themselves stay. `cargo run --release --example text_sides`
use reindiffuse::text::bert::TOKEN_SLOTS;
use reindiffuse::text::load_encoder;

fn main() -> anyhow::Result<()> {
    let enc = load_encoder("minilm", tch::Device::Cpu)?;
    let tok = load_encoder("minilm-tokens", tch::Device::Cpu)?;
    let pairs: &[(&str, &str, &str)] = &[
        (
            "side",
            "a man waves with his left hand",
            "a man waves with his right hand",
        ),
        (
            "side",
            "a person kicks with the left leg",
            "a person kicks with the right leg",
        ),
        (
            "side",
            "someone punches with the left fist",
            "someone punches with the right fist",
        ),
        (
            "side",
            "a person walks forward and turns left",
            "a person walks forward and turns right",
        ),
        (
            "side",
            "a person side steps to the left",
            "a person side steps to the right",
        ),
        (
            "side",
            "a man walks in a clockwise circle",
            "a man walks in a counterclockwise circle",
        ),
        (
            "paraphrase",
            "a man waves with his left hand",
            "the person raises the left arm and waves",
        ),
        (
            "paraphrase",
            "a person kicks with the left leg",
            "someone kicks using his left foot",
        ),
        (
            "paraphrase",
            "a person walks forward",
            "someone strolls ahead",
        ),
        (
            "family",
            "a man waves with his left hand",
            "a person kicks with the left leg",
        ),
        (
            "family",
            "a person walks forward",
            "a person jumps in place",
        ),
        ("family", "a person walks forward", "a person runs forward"),
    ];
    println!("| kind | a | b | pooled cosine | pooled ‖a−b‖ | lowest token cosine |\n|---|---|---|---|---|---|");
    for (kind, a, b) in pairs {
        let e = enc.encode(&[a, b])?;
        let (ea, eb) = (e.get(0), e.get(1));
        let cos = (&ea * &eb).sum(tch::Kind::Float).double_value(&[])
            / (ea.norm().double_value(&[]) * eb.norm().double_value(&[]));
        let d = (&ea - &eb).norm().double_value(&[]);
        // Unit tokens (or zero padding): the slot-wise dot product is the cosine where both are real.
        let t = tok.encode(&[a, b])?.view([2, TOKEN_SLOTS, -1]);
        let (ta, tb) = (t.get(0), t.get(1));
        let both = (ta.abs().sum_dim_intlist(-1, false, tch::Kind::Float)
            * tb.abs().sum_dim_intlist(-1, false, tch::Kind::Float))
        .gt(0.0);
        let dots = (&ta * &tb)
            .sum_dim_intlist(-1, false, tch::Kind::Float)
            .masked_select(&both);
        let low = dots.min().double_value(&[]);
        println!("| {kind} | {a} | {b} | {cos:.3} | {d:.3} | {low:.3} |");
    }
    Ok(())
}
