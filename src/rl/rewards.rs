//! Frame-wise physical rewards (paper, Sec. 4.3, Eqs. 4-7), computed on the joints of sampled
//! actions. Each term is `exp(-||violation||_2)`, so a clean frame scores 1 per term.
//!
//! Where the paper is ambiguous the choice is documented at the term.
use crate::motion::skeleton::Skeleton;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

// The paper's thresholds, shared with the metrics: contact below 5 cm, clipping under 5 cm.
use crate::eval::physical::{CLIP_DISTANCE_M, CONTACT_HEIGHT_M};

/// Where contact labels `f_S` come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ContactSource {
    /// Foot joint height below [`CONTACT_HEIGHT_M`] (default).
    #[default]
    Height,
    /// The action's own foot-contact channels (the last 4 features) above 0.5.
    Predicted,
}

/// Weights and thresholds of the total reward `R_i = sum_k w_k R_k^i`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    pub sliding_weight: f64,
    pub floating_weight: f64,
    pub penetration_weight: f64,
    pub clipping_weight: f64,
    /// Ground height `h_ground`, metres.
    pub ground_height_m: f64,
    pub contact_height_m: f64,
    pub clip_distance_m: f64,
    pub contact_source: ContactSource,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            sliding_weight: 1.0,
            floating_weight: 1.0,
            penetration_weight: 1.0,
            clipping_weight: 1.0,
            ground_height_m: 0.0,
            contact_height_m: CONTACT_HEIGHT_M,
            clip_distance_m: CLIP_DISTANCE_M,
            contact_source: ContactSource::Height,
        }
    }
}

/// The four reward terms and their weighted sum, each `[B, T]`, zero on padded frames.
#[derive(Debug)]
pub struct RewardParts {
    pub sliding: Tensor,
    pub floating: Tensor,
    pub penetration: Tensor,
    pub clipping: Tensor,
    pub total: Tensor,
}

impl RewardParts {
    /// Mean of each term over valid frames: (sliding, floating, penetration, clipping, total).
    pub fn means(&self, mask: &Tensor) -> [f64; 5] {
        let m = mask.to_kind(Kind::Float);
        let n = m.sum(Kind::Float).double_value(&[]).max(1.0);
        [
            &self.sliding,
            &self.floating,
            &self.penetration,
            &self.clipping,
            &self.total,
        ]
        .map(|r| (r * &m).sum(Kind::Float).double_value(&[]) / n)
    }
}

/// Frame rewards of joint sequences `joints` `[B, T, J, 3]` (metres, y up).
///
/// `contacts` `[B, T, 4]` are the action's foot-contact channels (order `skel.feet()`), used
/// when `cfg.contact_source` is `Predicted`. `mask` `[B, T]` marks valid frames.
pub fn frame_rewards(
    joints: &Tensor,
    contacts: Option<&Tensor>,
    mask: &Tensor,
    skel: &Skeleton,
    cfg: &RewardConfig,
) -> RewardParts {
    let _guard = tch::no_grad_guard();
    let joints = joints.to_kind(Kind::Float);
    let mask = mask.to_kind(Kind::Float);
    let (b, t) = (joints.size()[0], joints.size()[1]);
    let device = joints.device();
    let y = joints.select(-1, 1);

    // Sliding (Eq. 4): foot displacement between frames i-1 and i, kept only where the foot is in
    // contact in both frames; norm over the four foot joints. Frame 0 has no predecessor: reward 1.
    let feet = Tensor::from_slice(&skel.feet().map(|i| i as i64)).to(device);
    let foot_pos = joints.index_select(2, &feet); // [B, T, 4, 3]
    let contact = match (cfg.contact_source, contacts) {
        (ContactSource::Predicted, Some(c)) => c.to_kind(Kind::Float).gt(0.5),
        _ => foot_pos.select(-1, 1).lt(cfg.contact_height_m),
    }
    .to_kind(Kind::Float); // [B, T, 4]
    let both = contact.narrow(1, 1, t - 1) * contact.narrow(1, 0, t - 1);
    let disp = (foot_pos.narrow(1, 1, t - 1) - foot_pos.narrow(1, 0, t - 1)) * both.unsqueeze(-1);
    let slide_norm = Tensor::cat(
        &[
            Tensor::zeros([b, 1], (Kind::Float, device)),
            disp.square()
                .sum_dim_intlist([-1, -2].as_slice(), false, Kind::Float)
                .sqrt(),
        ],
        1,
    );
    let sliding = (-slide_norm).exp();

    // Floating (Eq. 5) and penetration (Eq. 6) on the lowest joint height of the frame.
    let lowest = y.amin(-1, false) - cfg.ground_height_m; // [B, T]
    let floating = (-lowest.clamp_min(0.0)).exp();
    let penetration = (-(-&lowest).clamp_min(0.0)).exp();

    // Foot clipping (Eq. 7). Read literally, exp(-||(lf - rf) f_C||) is largest when the feet
    // overlap completely; we penalise the overlap instead, exp(-max(0, d_clip - ||lf - rf||)),
    // which is 1 at the threshold and decreases as the feet move into each other.
    let (lf, rf) = (skel.left_foot[1] as i64, skel.right_foot[1] as i64);
    let dist = (joints.select(2, lf) - joints.select(2, rf))
        .square()
        .sum_dim_intlist(-1, false, Kind::Float)
        .sqrt();
    let clipping = (-(cfg.clip_distance_m - dist).clamp_min(0.0)).exp();

    let sliding = sliding * &mask;
    let floating = floating * &mask;
    let penetration = penetration * &mask;
    let clipping = clipping * &mask;
    let total = &sliding * cfg.sliding_weight
        + &floating * cfg.floating_weight
        + &penetration * cfg.penetration_weight
        + &clipping * cfg.clipping_weight;
    RewardParts {
        sliding,
        floating,
        penetration,
        clipping,
        total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::T2M;

    /// A standing t2m-like pose: every joint at height `base + j*0.08`, feet joints on the floor,
    /// feet 30 cm apart; `[1, T, 22, 3]` with the same pose in every frame.
    fn standing(frames: i64) -> Tensor {
        let mut v = vec![0f32; 22 * 3];
        for j in 0..22 {
            v[j * 3] = if j % 2 == 1 { 0.15 } else { -0.15 };
            v[j * 3 + 1] = 0.2 + 0.06 * j as f32;
        }
        for &f in &T2M.feet() {
            v[f * 3 + 1] = 0.0;
        }
        Tensor::from_slice(&v)
            .view([1, 1, 22, 3])
            .repeat([1, frames, 1, 1])
    }

    fn rewards(j: &Tensor) -> RewardParts {
        let mask = Tensor::ones([1, j.size()[1]], (Kind::Float, tch::Device::Cpu));
        frame_rewards(j, None, &mask, &T2M, &RewardConfig::default())
    }

    fn at(t: &Tensor, i: i64) -> f64 {
        t.double_value(&[0, i])
    }

    #[test]
    fn a_clean_standing_pose_scores_one_per_term() {
        let r = rewards(&standing(5));
        for i in 0..5 {
            assert!((at(&r.total, i) - 4.0).abs() < 1e-6, "{}", r.total);
        }
    }

    #[test]
    fn a_sliding_foot_is_penalised_by_its_displacement() {
        let j = standing(4);
        // Left toe (10) slides 2 cm along x per frame while on the ground.
        let shift = Tensor::from_slice(&[0.0f32, 0.02, 0.04, 0.06]);
        let _ = j.select(2, 10).select(-1, 0).g_add_(&shift.view([1, 4]));
        let r = rewards(&j);
        assert!((at(&r.sliding, 0) - 1.0).abs() < 1e-6);
        for i in 1..4 {
            assert!(
                (at(&r.sliding, i) - (-0.02f64).exp()).abs() < 1e-5,
                "{}",
                r.sliding
            );
        }
        // A foot in the air moving the same way does not count.
        let _ = j.select(2, 10).select(-1, 1).fill_(0.2);
        assert!((at(&rewards(&j).sliding, 2) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn floating_and_penetration_follow_the_lowest_joint() {
        let up = standing(2) + Tensor::from_slice(&[0.0f32, 0.1, 0.0]);
        let r = rewards(&up);
        assert!((at(&r.floating, 0) - (-0.1f64).exp()).abs() < 1e-5);
        assert!((at(&r.penetration, 0) - 1.0).abs() < 1e-6);
        let down = standing(2) - Tensor::from_slice(&[0.0f32, 0.03, 0.0]);
        let r = rewards(&down);
        assert!(
            (at(&r.penetration, 1) - (-0.03f64).exp()).abs() < 1e-5,
            "{}",
            r.penetration
        );
        assert!((at(&r.floating, 1) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn clipping_grows_with_the_overlap_of_the_feet() {
        let j = standing(1);
        let close = j.copy();
        // Right toe 1 cm from the left toe, then exactly on it.
        let l = j.select(2, 10);
        let _ = close
            .select(2, 11)
            .copy_(&(&l + Tensor::from_slice(&[0.01f32, 0.0, 0.0])));
        let on = j.copy();
        let _ = on.select(2, 11).copy_(&l);
        let (c_close, c_on) = (
            at(&rewards(&close).clipping, 0),
            at(&rewards(&on).clipping, 0),
        );
        assert!((c_close - (-0.04f64).exp()).abs() < 1e-5, "{c_close}");
        assert!((c_on - (-0.05f64).exp()).abs() < 1e-5 && c_on < c_close);
        assert!((at(&rewards(&j).clipping, 0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn padded_frames_score_zero_and_predicted_contacts_gate_sliding() {
        let j = standing(3);
        let _ = j
            .select(2, 7)
            .select(-1, 2)
            .g_add_(&Tensor::from_slice(&[0.0f32, 0.1, 0.2]).view([1, 3]));
        let mask = Tensor::from_slice(&[1.0f32, 1.0, 0.0]).view([1, 3]);
        let cfg = RewardConfig {
            contact_source: ContactSource::Predicted,
            ..Default::default()
        };
        let none = Tensor::zeros([1, 3, 4], (Kind::Float, tch::Device::Cpu));
        let r = frame_rewards(&j, Some(&none), &mask, &T2M, &cfg);
        assert_eq!(at(&r.total, 2), 0.0);
        assert!(
            (at(&r.sliding, 1) - 1.0).abs() < 1e-6,
            "no predicted contact, no sliding"
        );
        let all = Tensor::ones([1, 3, 4], (Kind::Float, tch::Device::Cpu));
        let r = frame_rewards(&j, Some(&all), &mask, &T2M, &cfg);
        assert!((at(&r.sliding, 1) - (-0.1f64).exp()).abs() < 1e-5);
    }
}
