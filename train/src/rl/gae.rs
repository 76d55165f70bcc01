//! Generalised advantage estimation over a chain of consecutive fragments of one env.
//!
//! Step `t` holds the reward of the action taken at `t`, the value `V(s_t)` the behaviour
//! policy predicted (denormalised), and how the episode stood after the action: `done`
//! (terminated: the next value is 0), `truncated` (the time limit: the next value is
//! `trunc_value`, the value of the episode's last observation), or neither (the next value
//! is `V(s_{t+1})`: the next step's value, or `bootstrap` after the chain's last step).
//! The fragments of one env are contiguous, so their steps concatenate into one chain and
//! the recursion runs backwards across fragment boundaries (MineStudio's `gae.py` does the
//! same); only the chain's end needs a bootstrap.
//!
//! `δ_t = r_t + γ·V_next(t) − V(s_t)`, `A_t = δ_t + γλ·(1 − end_t)·A_{t+1}`, `R_t = A_t + V(s_t)`.

/// One step of a chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaeStep {
    pub reward: f32,
    pub value: f32,
    pub done: bool,
    pub truncated: bool,
    /// `V` of the episode's final observation, used when `truncated`.
    pub trunc_value: f32,
}

/// Advantages and value targets (returns) of a chain of steps.
pub fn gae(steps: &[GaeStep], bootstrap: f32, gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
    let n = steps.len();
    let mut adv = vec![0f32; n];
    let mut next_adv = 0f32;
    for t in (0..n).rev() {
        let s = steps[t];
        let next_value = if s.done {
            0.0
        } else if s.truncated {
            s.trunc_value
        } else if t + 1 < n {
            steps[t + 1].value
        } else {
            bootstrap
        };
        let delta = s.reward + gamma * next_value - s.value;
        let carry = if s.done || s.truncated { 0.0 } else { next_adv };
        adv[t] = delta + gamma * lambda * carry;
        next_adv = adv[t];
    }
    let ret = adv.iter().zip(steps).map(|(a, s)| a + s.value).collect();
    (adv, ret)
}

/// [`gae`] over fragments given in order: one result per fragment, computed on their
/// concatenation.
pub fn gae_fragments(
    fragments: &[&[GaeStep]],
    bootstrap: f32,
    gamma: f32,
    lambda: f32,
) -> Vec<(Vec<f32>, Vec<f32>)> {
    let all: Vec<GaeStep> = fragments.iter().flat_map(|f| f.iter().copied()).collect();
    let (adv, ret) = gae(&all, bootstrap, gamma, lambda);
    let mut out = Vec::with_capacity(fragments.len());
    let mut at = 0;
    for f in fragments {
        out.push((
            adv[at..at + f.len()].to_vec(),
            ret[at..at + f.len()].to_vec(),
        ));
        at += f.len();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rocket_rng::Xoshiro256StarStar;

    /// The definition, summed forwards: `A_t = Σ_l (γλ)^l δ_{t+l}` up to and including the
    /// step that ends the episode.
    fn naive(steps: &[GaeStep], bootstrap: f32, gamma: f64, lambda: f64) -> Vec<f64> {
        let n = steps.len();
        let next_value = |t: usize| -> f64 {
            let s = steps[t];
            if s.done {
                0.0
            } else if s.truncated {
                s.trunc_value as f64
            } else if t + 1 < n {
                steps[t + 1].value as f64
            } else {
                bootstrap as f64
            }
        };
        (0..n)
            .map(|t| {
                let mut a = 0.0;
                let mut w = 1.0;
                for (u, &s) in steps.iter().enumerate().take(n).skip(t) {
                    a += w * (s.reward as f64 + gamma * next_value(u) - s.value as f64);
                    if s.done || s.truncated {
                        break;
                    }
                    w *= gamma * lambda;
                }
                a
            })
            .collect()
    }

    fn random_chain(rng: &mut Xoshiro256StarStar, n: usize) -> Vec<GaeStep> {
        (0..n)
            .map(|_| {
                let end = rng.below(20);
                GaeStep {
                    reward: if rng.below(4) == 0 {
                        rng.next_f64() as f32
                    } else {
                        0.0
                    },
                    value: rng.next_f64() as f32 * 2.0 - 1.0,
                    done: end == 0,
                    truncated: end == 1,
                    trunc_value: rng.next_f64() as f32,
                }
            })
            .collect()
    }

    #[test]
    fn gae_equals_the_naive_sum_across_fragment_boundaries() {
        let mut rng = Xoshiro256StarStar::new(11);
        for trial in 0..50 {
            let lens: Vec<usize> = (0..1 + rng.below(4) as usize)
                .map(|_| 1 + rng.below(40) as usize)
                .collect();
            let frags: Vec<Vec<GaeStep>> =
                lens.iter().map(|&n| random_chain(&mut rng, n)).collect();
            let refs: Vec<&[GaeStep]> = frags.iter().map(|f| f.as_slice()).collect();
            let bootstrap = rng.next_f64() as f32;
            for (gamma, lambda) in [(0.999, 0.95), (0.9, 0.5), (1.0, 1.0)] {
                let out = gae_fragments(&refs, bootstrap, gamma, lambda);
                let all: Vec<GaeStep> = frags.concat();
                let want = naive(&all, bootstrap, gamma as f64, lambda as f64);
                let got: Vec<f32> = out.iter().flat_map(|(a, _)| a.iter().copied()).collect();
                assert_eq!(got.len(), want.len());
                for (t, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (*g as f64 - w).abs() < 1e-4,
                        "trial {trial} γ {gamma} λ {lambda} step {t}: {g} vs {w}"
                    );
                }
                let rets: Vec<f32> = out.iter().flat_map(|(_, r)| r.iter().copied()).collect();
                for ((r, a), s) in rets.iter().zip(&got).zip(&all) {
                    assert!((r - (a + s.value)).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn one_step_cases_by_hand() {
        let s = |reward, value, done, truncated| GaeStep {
            reward,
            value,
            done,
            truncated,
            trunc_value: 0.5,
        };
        // Terminated: δ = r − V.
        assert_eq!(
            gae(&[s(1.0, 0.25, true, false)], 9.0, 0.9, 0.95).0,
            vec![0.75]
        );
        // Truncated: δ = r + γ·V(final) − V.
        let (a, _) = gae(&[s(0.0, 0.25, false, true)], 9.0, 0.5, 0.95);
        assert!((a[0] - 0.0).abs() < 1e-7);
        // Open end: bootstraps.
        let (a, r) = gae(&[s(0.0, 1.0, false, false)], 2.0, 0.5, 0.95);
        assert_eq!((a[0], r[0]), (0.0, 1.0));
        // Two steps, the first ends its episode: no credit flows back across it.
        let (a, _) = gae(
            &[s(0.0, 0.0, true, false), s(1.0, 0.0, false, false)],
            0.0,
            1.0,
            1.0,
        );
        assert_eq!(a, vec![0.0, 1.0]);
    }
}
