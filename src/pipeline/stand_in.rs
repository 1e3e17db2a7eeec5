//! [`StandInGenerator`]: the labelled procedural walk the node uses when no model is configured,
//! with its gait table and forward kinematics on the t2m skeleton.
use super::{Candidate, Control, Goal, MotionSource, Progress, Stage, FPS};
use crate::motion::skeleton::{Skeleton, T2M};
use anyhow::{bail, Result};
use nalgebra::{Rotation3, Vector3};
use ndarray::Array3;

/// NOT the model: a deterministic procedural gait on the t2m skeleton, so the node runs end to end
/// before the MDM sampler is wired in. Text picks a gait by keyword (`run`, `walk`, `backward`,
/// `stand`/`idle`/`wave`); the seed varies stride and phase slightly. The stance foot is pinned to
/// the ground (the root moves by the stance foot's displacement), so it does not skate.
#[derive(Debug, Clone, Default)]
pub struct StandInGenerator {
    /// Sleep per candidate, mimicking a model's latency (parameter `stand_in.delay_s`).
    pub delay: std::time::Duration,
    /// The delay is slept in this many "denoising steps" (parameter `steps`; 0 counts as 1),
    /// each reported and cancellable as a model's are.
    pub steps: u32,
}

/// Stand-in foot pitch, toes down: lifts the ankle ~5 cm above the toe joint, as in HumanML3D.
const TOE_DOWN_RAD: f32 = 0.45;
/// Stand-in arm abduction: keeps the forearms clear of the pelvis.
const ARM_ABDUCTION_RAD: f32 = 0.3;

/// The label the node shows for [`StandInGenerator`].
pub const STAND_IN_GENERATOR: &str = "stand-in generator, no model loaded";

#[derive(Debug, Clone, Copy)]
struct Gait {
    /// Stride frequency, Hz (one left + one right step per cycle).
    freq_hz: f32,
    hip_amp_rad: f32,
    knee_amp_rad: f32,
    arm_amp_rad: f32,
    /// +1 forward, -1 backward, 0 in place.
    direction: f32,
}

fn gait_for(text: &str) -> Gait {
    let t = text.to_lowercase();
    let has = |w: &str| {
        t.split(|c: char| !c.is_alphanumeric())
            .any(|x| x.starts_with(w))
    };
    if has("stand") || has("idle") || has("wave") || has("still") {
        Gait {
            freq_hz: 0.5,
            hip_amp_rad: 0.0,
            knee_amp_rad: 0.0,
            arm_amp_rad: 0.15,
            direction: 0.0,
        }
    } else if has("run") || has("jog") || has("sprint") {
        Gait {
            freq_hz: 1.4,
            hip_amp_rad: 0.6,
            knee_amp_rad: 1.4,
            arm_amp_rad: 0.7,
            direction: 1.0,
        }
    } else {
        let direction = if has("backward") || has("back") {
            -1.0
        } else {
            1.0
        };
        Gait {
            freq_hz: 0.9,
            hip_amp_rad: 0.4,
            knee_amp_rad: 1.0,
            arm_amp_rad: 0.35,
            direction,
        }
    }
}

/// A small deterministic hash (FNV-1a) so the stand-in's variation depends on text and seed only.
fn fnv(text: &str, seed: u64) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325 ^ seed.wrapping_mul(0x9E3779B97F4A7C15);
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Forward kinematics on a skeleton: `local[j]` rotates the bones below joint j.
fn forward_kinematics(skel: &Skeleton, local: &[Rotation3<f32>]) -> Vec<Vector3<f32>> {
    let offsets = skel.offsets_m();
    let n = skel.num_joints();
    let mut pos = vec![Vector3::zeros(); n];
    let mut glob = vec![Rotation3::identity(); n];
    for j in 0..n {
        match skel.parents[j] {
            None => glob[j] = local[j],
            Some(p) => {
                let o = offsets[j];
                pos[j] = pos[p] + glob[p] * Vector3::new(o[0], o[1], o[2]);
                glob[j] = glob[p] * local[j];
            }
        }
    }
    pos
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
    /// The procedural walk of `goal`, candidate `attempt`, without the delay.
    fn walk(&self, goal: &Goal, attempt: u32) -> Result<Candidate> {
        let skel = &T2M;
        let frames = ((goal.duration_s * FPS).round() as usize).max(1);
        let h = fnv(&goal.text, goal.seed.wrapping_add(attempt as u64));
        let jitter = |k: u32| ((h >> (k * 8)) & 0xff) as f32 / 255.0 - 0.5; // [-0.5, 0.5]
        let mut g = gait_for(&goal.text);
        g.freq_hz *= 1.0 + 0.1 * jitter(0);
        g.hip_amp_rad *= 1.0 + 0.1 * jitter(1);
        let phase0 = std::f32::consts::PI * jitter(2);
        let idx = |name: &str| skel.joint_index(name).expect("t2m joint");
        let (lh, rh, lk, rk) = (
            idx("left_hip"),
            idx("right_hip"),
            idx("left_knee"),
            idx("right_knee"),
        );
        let (la, ra) = (idx("left_ankle"), idx("right_ankle"));
        let (ls, rs, le, re) = (
            idx("left_shoulder"),
            idx("right_shoulder"),
            idx("left_elbow"),
            idx("right_elbow"),
        );
        let feet = skel.feet();

        let mut local_frames = Vec::with_capacity(frames);
        let mut left_stance = Vec::with_capacity(frames);
        for f in 0..frames {
            let t = f as f32 / FPS;
            let ph = 2.0 * std::f32::consts::PI * g.freq_hz * t + phase0;
            let mut local = vec![Rotation3::identity(); skel.num_joints()];
            // Hip pitch about +x: negative swings the leg forward (+z). Legs in anti-phase.
            let dir = if g.direction == 0.0 { 1.0 } else { g.direction };
            let (hip_l, hip_r) = (
                -dir * g.hip_amp_rad * ph.sin(),
                dir * g.hip_amp_rad * ph.sin(),
            );
            // Knees flex (shank backwards, +x rotation) during each leg's swing half.
            // A full bump (cube root) so the swing foot leaves the contact band early.
            let (knee_l, knee_r) = (
                g.knee_amp_rad * ph.cos().max(0.0).cbrt(),
                g.knee_amp_rad * (-ph.cos()).max(0.0).cbrt(),
            );
            let rx = |a: f32| Rotation3::from_axis_angle(&Vector3::x_axis(), a);
            local[lh] = rx(hip_l);
            local[rh] = rx(hip_r);
            local[lk] = rx(knee_l);
            local[rk] = rx(knee_r);
            // Ankles keep the feet at a constant pitch (toes down, heel up, as HumanML3D feet sit:
            // the robot's sole then rests on the ground), so the toes clear the ground in swing.
            local[la] = rx(TOE_DOWN_RAD - (hip_l + knee_l));
            local[ra] = rx(TOE_DOWN_RAD - (hip_r + knee_r));
            // Arms swing opposite to the legs, held slightly away from the hips; elbows slightly
            // bent. Arms hang down (-y).
            let rz = |a: f32| Rotation3::from_axis_angle(&Vector3::z_axis(), a);
            local[ls] = rz(ARM_ABDUCTION_RAD) * rx(dir * g.arm_amp_rad * ph.sin());
            local[rs] = rz(-ARM_ABDUCTION_RAD) * rx(-dir * g.arm_amp_rad * ph.sin());
            local[le] = Rotation3::from_axis_angle(&Vector3::x_axis(), -0.3);
            local[re] = Rotation3::from_axis_angle(&Vector3::x_axis(), -0.3);
            local_frames.push(forward_kinematics(skel, &local));
            // Left leg is in stance while the right one swings (right knee flexing).
            left_stance.push(ph.cos() <= 0.0);
        }

        // Place on the ground: the lowest foot joint at y = 0; the root advances by the stance
        // foot's backward motion so the stance foot stays put (no skating by construction).
        let mut joints = Array3::<f32>::zeros((frames, skel.num_joints(), 3));
        let mut root_z = 0.0f32;
        for f in 0..frames {
            let p = &local_frames[f];
            let min_y = feet.iter().map(|&j| p[j].y).fold(f32::INFINITY, f32::min);
            if f > 0 {
                let prev = &local_frames[f - 1];
                let stance = if left_stance[f] { feet[0] } else { feet[2] };
                root_z += prev[stance].z - p[stance].z;
            }
            for j in 0..skel.num_joints() {
                joints[[f, j, 0]] = p[j].x;
                joints[[f, j, 1]] = p[j].y - min_y;
                joints[[f, j, 2]] = p[j].z + root_z;
            }
        }
        if joints.iter().any(|v| !v.is_finite()) {
            bail!(
                "stand-in generator produced non-finite joints for {:?}",
                goal.text
            );
        }
        Ok(Candidate {
            joints_m: joints,
            skeleton: skel,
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
