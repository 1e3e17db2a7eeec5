//! Beta schedules and timestep respacing (MDM `diffusion/gaussian_diffusion.py`
//! `get_named_beta_schedule`/`betas_for_alpha_bar`, `diffusion/respace.py` `space_timesteps`).
use std::collections::BTreeSet;

/// Largest beta of the cosine schedule (`max_beta=0.999` in `betas_for_alpha_bar`).
pub const MAX_BETA: f64 = 0.999;

/// Cosine schedule of Nichol & Dhariwal: `alpha_bar(t) = cos((t + 0.008) / 1.008 * pi/2)^2`,
/// `beta_i = min(1 - alpha_bar((i+1)/T) / alpha_bar(i/T), 0.999)`.
pub fn cosine_betas(num_steps: usize) -> Vec<f64> {
    let alpha_bar = |t: f64| {
        ((t + 0.008) / 1.008 * std::f64::consts::PI / 2.0)
            .cos()
            .powi(2)
    };
    (0..num_steps)
        .map(|i| {
            let t1 = i as f64 / num_steps as f64;
            let t2 = (i + 1) as f64 / num_steps as f64;
            (1.0 - alpha_bar(t2) / alpha_bar(t1)).min(MAX_BETA)
        })
        .collect()
}

/// Python's `round()` on floats: halves go to the even neighbour.
fn round_half_even(x: f64) -> i64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 && (r as i64) % 2 != 0 {
        (r - x.signum()) as i64
    } else {
        r as i64
    }
}

/// Timesteps of a `num_steps` process kept by `section_counts` (`"50"`, `"10,15,20"` or `"ddimN"`),
/// exactly as `respace.space_timesteps`.
pub fn space_timesteps(num_steps: usize, section_counts: &str) -> anyhow::Result<BTreeSet<usize>> {
    if let Some(n) = section_counts.strip_prefix("ddim") {
        let desired: usize = n
            .parse()
            .map_err(|_| anyhow::anyhow!("bad ddim step count {n:?}"))?;
        for i in 1..num_steps {
            if (0..num_steps).step_by(i).count() == desired {
                return Ok((0..num_steps).step_by(i).collect());
            }
        }
        anyhow::bail!(
            "cannot create exactly {desired} steps out of {num_steps} with an integer stride"
        );
    }
    let counts: Vec<usize> = section_counts
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| anyhow::anyhow!("bad section count {s:?}"))
        })
        .collect::<anyhow::Result<_>>()?;
    anyhow::ensure!(!counts.is_empty(), "no section counts");
    let size_per = num_steps / counts.len();
    let extra = num_steps % counts.len();
    let mut start = 0usize;
    let mut all = BTreeSet::new();
    for (i, &count) in counts.iter().enumerate() {
        let size = size_per + usize::from(i < extra);
        anyhow::ensure!(
            size >= count,
            "cannot divide section of {size} steps into {count}"
        );
        let stride = if count <= 1 {
            1.0
        } else {
            (size - 1) as f64 / (count - 1) as f64
        };
        let mut cur = 0.0f64;
        for _ in 0..count {
            all.insert(start + round_half_even(cur) as usize);
            cur += stride;
        }
        start += size;
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_rounding() {
        assert_eq!(round_half_even(0.5), 0);
        assert_eq!(round_half_even(1.5), 2);
        assert_eq!(round_half_even(2.5), 2);
        assert_eq!(round_half_even(2.6), 3);
    }

    #[test]
    fn spacing_matches_respace_examples() {
        // From the respace docstring: 300 steps, sections [10, 15, 20].
        let s = space_timesteps(300, "10,15,20").unwrap();
        assert_eq!(s.len(), 45);
        assert!(s.contains(&0) && s.contains(&99) && s.contains(&100) && s.contains(&299));
        let s = space_timesteps(1000, "50").unwrap();
        assert_eq!(s.len(), 50);
        assert_eq!(*s.iter().next_back().unwrap(), 999);
        assert_eq!(
            space_timesteps(100, "ddim10").unwrap(),
            (0..100).step_by(10).collect()
        );
        assert!(space_timesteps(10, "20").is_err());
        assert!(space_timesteps(10, "x").is_err());
    }

    #[test]
    fn cosine_is_increasing_and_clipped() {
        let b = cosine_betas(1000);
        assert!(b.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(*b.last().unwrap(), MAX_BETA);
        assert!(b[0] > 0.0 && b[0] < 1e-4);
    }
}
