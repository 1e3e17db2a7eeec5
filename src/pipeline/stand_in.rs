//! [`StandInGenerator`]: the labelled procedural source the node uses when no model is
//! configured: the generator's own motions (`crate::synth`), the family picked by keyword.
use super::{Candidate, Control, Goal, MotionSource, Progress, Stage, FPS};
use crate::motion::skeleton::T2M;
use crate::synth::families::{Family, MAX_FRAMES};
use crate::synth::family_motion;
use anyhow::{bail, Result};
use rand::SeedableRng;

/// NOT the model: a motion of the procedural generator (`crate::synth`, the corpus's own
/// families, clean by its bars), so the node runs end to end before a model is configured. Text
/// picks the family by keyword (`run`/`jog`/`sprint`, `backward`/`back`, `stand`/`idle`/`still`,
/// `wave`, else a walk); text, seed and attempt seed its draws.
#[derive(Debug, Clone, Default)]
pub struct StandInGenerator {
    /// Sleep per candidate, mimicking a model's latency (parameter `stand_in.delay_s`).
    pub delay: std::time::Duration,
    /// The delay is slept in this many "denoising steps" (parameter `steps`; 0 counts as 1),
    /// each reported and cancellable as a model's are.
    pub steps: u32,
}

/// The label the node shows for [`StandInGenerator`].
pub const STAND_IN_GENERATOR: &str = "stand-in generator, no model loaded";

/// The family a goal's text names by keyword.
fn family_for(text: &str) -> Family {
    let t = text.to_lowercase();
    let has = |w: &str| {
        t.split(|c: char| !c.is_alphanumeric())
            .any(|x| x.starts_with(w))
    };
    if has("wave") {
        Family::Wave
    } else if has("stand") || has("idle") || has("still") {
        Family::Idle
    } else if has("run") || has("jog") || has("sprint") {
        Family::Run
    } else if has("backward") || has("back") {
        Family::WalkBackward
    } else {
        Family::Walk
    }
}

/// A small deterministic hash (FNV-1a) so the stand-in's draws depend on text and seed only.
fn fnv(text: &str, seed: u64) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325 ^ seed.wrapping_mul(0x9E3779B97F4A7C15);
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

impl MotionSource for StandInGenerator {
    fn name(&self) -> String {
        STAND_IN_GENERATOR.to_string()
    }
    fn device(&self) -> String {
        "none (procedural)".to_string()
    }

    fn generate(&mut self, goal: &Goal, attempt: u32) -> Result<Candidate> {
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        self.walk(goal, attempt)
    }

    fn generate_batch(
        &mut self,
        goal: &Goal,
        count: u32,
        control: &mut Control<'_>,
    ) -> Vec<Result<Candidate>> {
        let steps = self.steps.max(1);
        let step_delay = self.delay / steps;
        let mut out = Vec::new();
        for candidate in 0..count {
            for step in 1..=steps {
                if !step_delay.is_zero() {
                    std::thread::sleep(step_delay);
                }
                let p = Progress {
                    stage: Stage::Sampling,
                    candidate,
                    num_candidates: count,
                    step,
                    total_steps: steps,
                };
                if control.report(p).is_break() {
                    return out;
                }
            }
            out.push(self.walk(goal, candidate));
        }
        out
    }
}

impl StandInGenerator {
    /// The motion of `goal`, candidate `attempt`, without the delay.
    fn walk(&self, goal: &Goal, attempt: u32) -> Result<Candidate> {
        let frames = ((goal.duration_s * FPS).round() as usize).clamp(1, MAX_FRAMES);
        let seed = fnv(&goal.text, goal.seed.wrapping_add(attempt as u64));
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let joints = family_motion(family_for(&goal.text), frames, &mut rng);
        if joints.iter().any(|v| !v.is_finite()) {
            bail!(
                "stand-in generator produced non-finite joints for {:?}",
                goal.text
            );
        }
        Ok(Candidate {
            joints_m: joints,
            skeleton: &T2M,
            fps: FPS,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::goal;
    use super::*;

    #[test]
    fn stand_in_walk_is_deterministic_grounded_and_moves_forward() {
        let mut g = StandInGenerator::default();
        let a = g.generate(&goal("a person walks forward", 4.0), 0).unwrap();
        let b = g.generate(&goal("a person walks forward", 4.0), 0).unwrap();
        assert_eq!(a.joints_m, b.joints_m);
        assert_eq!(a.joints_m.dim(), (80, 22, 3));
        let c = g.generate(&goal("a person walks forward", 4.0), 1).unwrap();
        assert_ne!(a.joints_m, c.joints_m, "attempt must change the motion");
        // Pelvis moves forward (+z) by a plausible walking distance.
        let dz = a.joints_m[[79, 0, 2]] - a.joints_m[[0, 0, 2]];
        assert!(dz > 1.0 && dz < 8.0, "walked {dz} m");
        let back = g.generate(&goal("walk backward", 4.0), 0).unwrap();
        assert!(back.joints_m[[79, 0, 2]] - back.joints_m[[0, 0, 2]] < -1.0);
    }
}
