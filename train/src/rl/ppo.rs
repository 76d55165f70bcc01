//! The learner: PPO on fragments (ROCKET-3's Algorithm 1).
//!
//! Per update, on a batch of fragments:
//! 1. **GAE** over chains of consecutive fragments of one env (bootstrapped from the last
//!    fragment's `next_value`), with the behaviour values stored in the fragments.
//! 2. The value normaliser takes the batch's returns; value targets are normalised with it.
//!    Advantages are normalised over the batch.
//! 3. **tBPTT**: minibatches of fragments run in `context`-step chunks from their stored
//!    first-step memory (policy and reference), the memory carried and detached between
//!    chunks; every chunk's loss is backpropagated as it is computed, weighted by its share
//!    of the fragment, and one optimiser step follows per minibatch.
//! 4. **Loss**: PPO clip + `value_coef`·value + `kl_coef`·KL(π_θ ‖ π_ref) − `entropy_coef`·H.
//!    `kl_coef` decays by `kl_decay` per update.
//! 5. **Guards**: a non-finite loss or gradient norm skips the minibatch (no step) and is
//!    counted.
//!
//! Paper settings: the view backbone is frozen (and so shared by π_θ and π_ref), and the
//! aux heads get no loss (frozen too, so weight decay leaves them alone).

use super::fragment::{Fragment, DONE, TRUNCATED};
use super::gae::{gae_fragments, GaeStep};
use super::loss::{
    action_logp, entropy, kl_categorical, masked_mean, policy_loss, stored_logp, value_loss,
};
use super::normalize::EwmaNormalizer;
use super::replay_forward::{
    chunk, chunk_cross, forward_chunk, initial_ref_state, initial_state, GoalBank,
};
use crate::il::adamw::AdamW;
use crate::il::detach;
use crate::model::Rocket2;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tch::{nn, Device, Kind, Tensor};

/// PPO settings (defaults: ROCKET-3 / MineStudio, see docs/TRAINING.md for the small preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    pub gamma: f32,
    pub lambda: f32,
    pub clip: f64,
    pub max_logratio: f64,
    pub value_coef: f64,
    pub kl_coef: f64,
    pub kl_decay: f64,
    pub entropy_coef: f64,
    pub lr: f64,
    pub weight_decay: f64,
    pub grad_clip: f64,
    /// tBPTT chunk length (steps).
    pub context: usize,
    /// Fragments per optimiser step.
    pub minibatch: usize,
    pub epochs: usize,
    pub normalize_advantages: bool,
    pub value_beta: f64,
    /// Freeze the view backbone (the paper's setting).
    pub freeze_view_backbone: bool,
    /// Bootstrap the return at a time-limit end from the value of the final frame (the
    /// "truncation" of infinite-horizon RL). Off by default: a task's success counts only
    /// within its time limit, so a timeout is a terminal failure with return 0. Bootstrapping
    /// it with γ = 0.999 rates a timed-out episode almost like a success (the value of
    /// "eventually, at some point past the limit"), and the advantage signal is lost.
    pub bootstrap_time_limit: bool,
    /// The value head's learning rate is `lr · value_lr_scale`. It starts from zero (the
    /// imitation run never trained it) and reads a latent whose per-frame variation is small
    /// next to its LayerNorm'd constant part, so at the policy's small lr it would take
    /// thousands of steps to explain any variance.
    pub value_lr_scale: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            gamma: 0.999,
            lambda: 0.95,
            clip: 0.2,
            max_logratio: 20.0,
            value_coef: 0.5,
            kl_coef: 0.2,
            kl_decay: 0.9995,
            entropy_coef: 0.0,
            lr: 2e-5,
            weight_decay: 0.04,
            grad_clip: 5.0,
            context: 16,
            minibatch: 8,
            epochs: 1,
            normalize_advantages: true,
            value_beta: 0.99999,
            freeze_view_backbone: true,
            bootstrap_time_limit: false,
            value_lr_scale: 1.0,
        }
    }
}

/// One update's numbers.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    pub iteration: u64,
    pub fragments: usize,
    pub steps: usize,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub kl: f64,
    pub kl_coef: f64,
    pub entropy: f64,
    pub clip_frac: f64,
    pub approx_kl: f64,
    pub explained_variance: f64,
    pub grad_norm: f64,
    /// Minibatches skipped for a non-finite loss or gradient.
    pub skipped: u32,
    pub mean_return_target: f64,
}

/// Advantages and returns of each fragment (same order), chained per env. A time-limit end
/// is bootstrapped from `trunc_value` with `bootstrap_time_limit`, and terminal otherwise.
pub fn advantages(
    frags: &[&Fragment],
    gamma: f32,
    lambda: f32,
    bootstrap_time_limit: bool,
) -> Vec<(Vec<f32>, Vec<f32>)> {
    let steps: Vec<Vec<GaeStep>> = frags
        .iter()
        .map(|f| {
            (0..f.len())
                .map(|t| {
                    let timeout = f.flags[t] & TRUNCATED != 0;
                    GaeStep {
                        reward: f.reward[t],
                        value: f.value[t],
                        done: f.flags[t] & DONE != 0 || (timeout && !bootstrap_time_limit),
                        truncated: timeout && bootstrap_time_limit,
                        trunc_value: f.trunc_value[t],
                    }
                })
                .collect()
        })
        .collect();
    let mut by_env: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
    for (i, f) in frags.iter().enumerate() {
        by_env.entry((f.key.worker, f.key.env)).or_default().push(i);
    }
    let mut out = vec![(Vec::new(), Vec::new()); frags.len()];
    for (_, mut idx) in by_env {
        idx.sort_by_key(|&i| frags[i].key.seq);
        // Split into runs of consecutive sequence numbers.
        let mut start = 0;
        for j in 1..=idx.len() {
            if j == idx.len() || frags[idx[j]].key.seq != frags[idx[j - 1]].key.seq + 1 {
                let run = &idx[start..j];
                let parts: Vec<&[GaeStep]> = run.iter().map(|&i| steps[i].as_slice()).collect();
                let boot = frags[*run.last().expect("non-empty")].next_value;
                for (&i, r) in run.iter().zip(gae_fragments(&parts, boot, gamma, lambda)) {
                    out[i] = r;
                }
                start = j;
            }
        }
    }
    out
}

pub struct Learner {
    pub cfg: PpoConfig,
    pub vs: nn::VarStore,
    pub model: Rocket2,
    pub reference: Rocket2,
    _ref_vs: nn::VarStore,
    pub opt: AdamW,
    pub norm: EwmaNormalizer,
    pub kl_coef: f64,
    pub iteration: u64,
    device: Device,
}

impl Learner {
    /// A learner whose policy and frozen reference both start from `vs`'s weights (move the
    /// imitation checkpoint in first); `ref_vs` must hold the same model.
    pub fn new(
        cfg: PpoConfig,
        vs: nn::VarStore,
        model: Rocket2,
        mut ref_vs: nn::VarStore,
        reference: Rocket2,
    ) -> Result<Self> {
        if cfg.context == 0 || cfg.minibatch == 0 || cfg.epochs == 0 {
            bail!("context, minibatch and epochs must be at least 1");
        }
        ref_vs.freeze();
        for (name, mut t) in vs.variables() {
            let frozen = name.starts_with("aux_vis_head")
                || (cfg.freeze_view_backbone && name.starts_with("view_backbone."));
            if frozen {
                let _ = t.requires_grad_(false);
            }
        }
        let mut opt = AdamW::new(&vs, cfg.weight_decay);
        if !(cfg.value_lr_scale.is_finite() && cfg.value_lr_scale > 0.0) {
            bail!(
                "`ppo.value_lr_scale` {}: expected a positive number",
                cfg.value_lr_scale
            );
        }
        opt.scale_lr("value_head.", cfg.value_lr_scale);
        let device = vs.device();
        Ok(Learner {
            norm: EwmaNormalizer::new(cfg.value_beta),
            kl_coef: cfg.kl_coef,
            cfg,
            vs,
            model,
            reference,
            _ref_vs: ref_vs,
            opt,
            iteration: 0,
            device,
        })
    }

    /// One PPO update on `frags`; the policy version moves to `iteration + 1`.
    pub fn update(&mut self, frags: &[&Fragment], bank: &mut GoalBank) -> Result<UpdateStats> {
        if frags.is_empty() {
            bail!("an update needs fragments");
        }
        let len = frags[0].len();
        if frags.iter().any(|f| f.len() != len) {
            bail!("fragments of different lengths in one update");
        }
        let gae = advantages(
            frags,
            self.cfg.gamma,
            self.cfg.lambda,
            self.cfg.bootstrap_time_limit,
        );
        let rets: Vec<f32> = gae.iter().flat_map(|(_, r)| r.iter().copied()).collect();
        let mut advs: Vec<f32> = gae.iter().flat_map(|(a, _)| a.iter().copied()).collect();
        // Explained variance of the behaviour values against the returns.
        let vals: Vec<f32> = frags.iter().flat_map(|f| f.value.iter().copied()).collect();
        let ev = explained_variance(&vals, &rets);
        if self.cfg.normalize_advantages {
            let n = advs.len() as f64;
            let m = advs.iter().map(|&a| a as f64).sum::<f64>() / n;
            let sd = (advs.iter().map(|&a| (a as f64 - m).powi(2)).sum::<f64>() / n).sqrt();
            for a in &mut advs {
                *a = ((*a as f64 - m) / (sd + 1e-8)) as f32;
            }
        }
        self.norm.update(&rets);
        let targets: Vec<f32> = rets.iter().map(|&r| self.norm.normalize(r)).collect();
        let mut st = UpdateStats {
            iteration: self.iteration,
            fragments: frags.len(),
            steps: frags.len() * len,
            kl_coef: self.kl_coef,
            explained_variance: ev,
            mean_return_target: rets.iter().map(|&r| r as f64).sum::<f64>() / rets.len() as f64,
            ..UpdateStats::default()
        };
        let mut counted = 0.0;
        let order: Vec<usize> = (0..frags.len()).collect();
        for _epoch in 0..self.cfg.epochs {
            for mb in order.chunks(self.cfg.minibatch) {
                let mf: Vec<&Fragment> = mb.iter().map(|&i| frags[i]).collect();
                let per_step = |src: &[f32]| -> Vec<f32> {
                    mb.iter()
                        .flat_map(|&i| src[i * len..(i + 1) * len].iter().copied())
                        .collect()
                };
                let adv_mb = per_step(&advs);
                let tgt_mb = per_step(&targets);
                match self.minibatch(&mf, &adv_mb, &tgt_mb, len, bank)? {
                    Some(m) => {
                        let w = mf.len() as f64;
                        st.policy_loss += m.policy_loss * w;
                        st.value_loss += m.value_loss * w;
                        st.kl += m.kl * w;
                        st.entropy += m.entropy * w;
                        st.clip_frac += m.clip_frac * w;
                        st.approx_kl += m.approx_kl * w;
                        st.grad_norm += m.grad_norm * w;
                        counted += w;
                    }
                    None => st.skipped += 1,
                }
            }
        }
        if counted > 0.0 {
            for x in [
                &mut st.policy_loss,
                &mut st.value_loss,
                &mut st.kl,
                &mut st.entropy,
                &mut st.clip_frac,
                &mut st.approx_kl,
                &mut st.grad_norm,
            ] {
                *x /= counted;
            }
        }
        self.kl_coef *= self.cfg.kl_decay;
        self.iteration += 1;
        Ok(st)
    }

    /// One optimiser step on a minibatch; `None` when a guard skipped it.
    fn minibatch(
        &mut self,
        mf: &[&Fragment],
        adv: &[f32],
        tgt: &[f32],
        len: usize,
        bank: &mut GoalBank,
    ) -> Result<Option<UpdateStats>> {
        let b = mf.len();
        let kind = Kind::Float;
        let mut state = initial_state(mf, self.device, kind)?;
        let mut ref_state = initial_ref_state(mf, self.device, kind)?;
        self.opt.zero_grad();
        let mut m = UpdateStats::default();
        let mut t0 = 0;
        while t0 < len {
            let c = self.cfg.context.min(len - t0);
            let ch = chunk(mf, t0, c, self.device)?;
            let cross = chunk_cross(&self.model, &ch, bank)?;
            let o = forward_chunk(&self.model, &ch, &cross, &mut state);
            let pick = |src: &[f32]| -> Tensor {
                let v: Vec<f32> = (0..b)
                    .flat_map(|i| src[i * len + t0..i * len + t0 + c].iter().copied())
                    .collect();
                Tensor::from_slice(&v)
                    .view([b as i64, c as i64])
                    .to_device(self.device)
            };
            let adv_t = pick(adv);
            let tgt_t = pick(tgt);
            let old: Vec<f32> = mf
                .iter()
                .flat_map(|f| {
                    (t0..t0 + c)
                        .map(move |t| stored_logp(f.buttons[t], f.logp[2 * t], f.logp[2 * t + 1]))
                })
                .collect();
            let old = Tensor::from_slice(&old)
                .view([b as i64, c as i64])
                .to_device(self.device);
            let mask = Tensor::ones([b as i64, c as i64], (kind, self.device));
            let logp = action_logp(&o.buttons_logp, &o.camera_logp, &ch.buttons, &ch.camera);
            let (pl, cf) = policy_loss(
                &logp,
                &old,
                &adv_t,
                &mask,
                self.cfg.clip,
                self.cfg.max_logratio,
            );
            let vl = value_loss(&o.vpred.to_kind(kind), &tgt_t, &mask);
            let ent = masked_mean(&(entropy(&o.buttons_logp) + entropy(&o.camera_logp)), &mask);
            let kl = match ref_state.as_mut() {
                Some(rs) => {
                    let ro = tch::no_grad(|| {
                        let rc = chunk_cross(&self.reference, &ch, bank)?;
                        anyhow::Ok(forward_chunk(&self.reference, &ch, &rc, rs))
                    })?;
                    masked_mean(
                        &(kl_categorical(&o.buttons_logp, &ro.buttons_logp)
                            + kl_categorical(&o.camera_logp, &ro.camera_logp)),
                        &mask,
                    )
                }
                None => Tensor::zeros([], (kind, self.device)),
            };
            let loss = (&pl + &vl * self.cfg.value_coef + &kl * self.kl_coef
                - &ent * self.cfg.entropy_coef)
                * (c as f64 / len as f64);
            let lv = loss.double_value(&[]);
            if !lv.is_finite() {
                self.opt.zero_grad();
                return Ok(None);
            }
            loss.backward();
            let w = c as f64 / len as f64;
            m.policy_loss += pl.double_value(&[]) * w;
            m.value_loss += vl.double_value(&[]) * w;
            m.kl += kl.double_value(&[]) * w;
            m.entropy += ent.double_value(&[]) * w;
            m.clip_frac += cf.double_value(&[]) * w;
            // The k3 estimator of KL(π_old ‖ π_θ) on the taken actions.
            let lr = (&logp - &old).detach();
            m.approx_kl += masked_mean(&(lr.exp() - 1.0 - &lr), &mask).double_value(&[]) * w;
            detach(&mut state);
            if let Some(rs) = ref_state.as_mut() {
                detach(rs);
            }
            t0 += c;
        }
        let gn = self.opt.clip_grad_norm(self.cfg.grad_clip);
        if !gn.is_finite() {
            self.opt.zero_grad();
            return Ok(None);
        }
        m.grad_norm = gn;
        self.opt.step(self.cfg.lr);
        Ok(Some(m))
    }
}

/// `1 − Var(R − V) / Var(R)` (0 when the returns do not vary).
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let n = returns.len().max(1) as f64;
    let mean = |x: &mut dyn Iterator<Item = f64>| x.sum::<f64>() / n;
    let mr = mean(&mut returns.iter().map(|&r| r as f64));
    let var_r = mean(&mut returns.iter().map(|&r| (r as f64 - mr).powi(2)));
    let d: Vec<f64> = returns
        .iter()
        .zip(values)
        .map(|(&r, &v)| (r - v) as f64)
        .collect();
    let md = d.iter().sum::<f64>() / n;
    let var_d = d.iter().map(|x| (x - md).powi(2)).sum::<f64>() / n;
    if var_r < 1e-12 {
        0.0
    } else {
        1.0 - var_d / var_r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::fragment::{tests::random_fragment, FragmentKey, FIRST};
    use rocket_rng::Xoshiro256StarStar;

    #[test]
    fn a_timeout_is_terminal_unless_bootstrapped() {
        let key = FragmentKey {
            worker: 0,
            env: 0,
            seq: 0,
        };
        let mut f = random_fragment(key, 0, 3, &mut Xoshiro256StarStar::new(1));
        f.reward = vec![0.0; 3];
        f.value = vec![0.0; 3];
        f.flags = vec![FIRST, 0, TRUNCATED];
        f.trunc_value = vec![0.0, 0.0, 5.0];
        f.next_value = 7.0; // the next episode's first frame: never part of this return
        let (_, ret) = &advantages(&[&f], 1.0, 1.0, false)[0];
        assert_eq!(ret, &vec![0.0; 3], "a timeout is a failure: return 0");
        let (adv, ret) = &advantages(&[&f], 1.0, 1.0, true)[0];
        assert_eq!(
            ret,
            &vec![5.0; 3],
            "bootstrapped from the final frame's value"
        );
        assert_eq!(adv, &vec![5.0; 3]);
    }
}
