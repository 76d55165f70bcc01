//! The PPO terms (MineStudio's `ppotrainer.py` and ROCKET-3's Algorithm 1), on tensors of
//! per-step values with a 0/1 `mask` of the steps that count (padding and dropped steps 0):
//!
//! * policy: `−mean(min(ρ·A, clip(ρ, 1−ε, 1+ε)·A))`, `ρ = exp(clamp(logπ − logπ_old, ±m))`;
//! * value: `0.5·mean((v − R̂)²)` on normalised values and targets;
//! * KL to the frozen reference: `mean(Σ_a π(a)·(log π(a) − log π_ref(a)))`, per head,
//!   summed over the button and camera heads;
//! * entropy: `mean(−Σ_a π(a) log π(a))` over both heads.
//!
//! The log-probability of an action is that of its button class plus that of its camera
//! class: the two heads are sampled independently, as `edge-run` and the rollout workers do.
//! The camera class counts only when the button class turns the camera meta-button on (odd
//! combinations, and the inventory class, whose camera passes through; see `export::vpt`):
//! otherwise the env never sees it, and its log-probability would only add noise to the
//! ratio, as MineStudio's BC loss masks the camera term on null-camera labels.

use export::vpt;
use tch::{Kind, Tensor};

/// Masked mean: Σ(x·mask) / max(Σ mask, 1).
pub fn masked_mean(x: &Tensor, mask: &Tensor) -> Tensor {
    (x * mask).sum(Kind::Float) / mask.sum(Kind::Float).clamp_min(1.0)
}

/// The clipped surrogate loss and the fraction of counted steps whose ratio was clipped.
pub fn policy_loss(
    logp: &Tensor,
    logp_old: &Tensor,
    adv: &Tensor,
    mask: &Tensor,
    clip: f64,
    max_logratio: f64,
) -> (Tensor, Tensor) {
    let ratio = (logp - logp_old).clamp(-max_logratio, max_logratio).exp();
    let unclipped = &ratio * adv;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * adv;
    let loss = -masked_mean(&unclipped.minimum(&clipped), mask);
    let frac = masked_mean(&(&ratio - 1.0).abs().gt(clip).to_kind(Kind::Float), mask);
    (loss, frac)
}

/// `0.5·mean((pred − target)²)`.
pub fn value_loss(pred: &Tensor, target: &Tensor, mask: &Tensor) -> Tensor {
    let d = pred - target;
    masked_mean(&(&d * &d), mask) * 0.5
}

/// Per-step KL(π ‖ π_ref) of one categorical head from log-probabilities (…, K) → (…).
pub fn kl_categorical(logp: &Tensor, ref_logp: &Tensor) -> Tensor {
    (logp.exp() * (logp - ref_logp)).sum_dim_intlist(-1, false, Kind::Float)
}

/// Per-step entropy of one categorical head (…, K) → (…).
pub fn entropy(logp: &Tensor) -> Tensor {
    -(logp.exp() * logp).sum_dim_intlist(-1, false, Kind::Float)
}

/// Whether a button class moves the camera ([`vpt::ButtonChoice::applies_camera`]): then
/// the camera class is part of the action. Out-of-range classes never do.
pub fn camera_used(button_class: i64) -> bool {
    u16::try_from(button_class)
        .ok()
        .and_then(vpt::ButtonChoice::from_index)
        .is_some_and(|c| c.applies_camera())
}

/// [`camera_used`] of every button class, as f32 0/1 (built once).
fn camera_used_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..vpt::BUTTON_CLASSES as i64)
            .map(|c| f32::from(u8::from(camera_used(c))))
            .collect()
    })
}

/// [`camera_used`] on a tensor of button classes → f32 0/1 of the same shape.
pub fn camera_used_mask(buttons: &Tensor) -> Tensor {
    Tensor::from_slice(camera_used_table())
        .to_device(buttons.device())
        .index_select(0, &buttons.reshape([-1]))
        .view_as(buttons)
}

/// The action's log-probability: (…, Kb), (…, Kc), (…) i64 ×2 → (…). The button class's,
/// plus the camera class's where [`camera_used`].
pub fn action_logp(
    buttons_logp: &Tensor,
    camera_logp: &Tensor,
    buttons: &Tensor,
    camera: &Tensor,
) -> Tensor {
    buttons_logp
        .gather(-1, &buttons.unsqueeze(-1), false)
        .squeeze_dim(-1)
        + camera_logp
            .gather(-1, &camera.unsqueeze(-1), false)
            .squeeze_dim(-1)
            * camera_used_mask(buttons).to_kind(camera_logp.kind())
}

/// The same from stored per-head log-probabilities (the behaviour policy's).
pub fn stored_logp(button_class: i64, button_logp: f32, camera_logp: f32) -> f32 {
    if camera_used(button_class) {
        button_logp + camera_logp
    } else {
        button_logp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f64]) -> Tensor {
        Tensor::from_slice(v).to_kind(Kind::Float)
    }

    fn close(a: &Tensor, b: f64) {
        let a = a.double_value(&[]);
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }

    #[test]
    fn ppo_terms_equal_hand_computed_values() {
        // Ratios 1.25 and 0.5; advantages +1 and −1; ε 0.2:
        //   step 0: min(1.25, 1.2)·1 = 1.2 (clipped); step 1: min(−0.5, −0.8) = −0.8 (clipped);
        //   step 2 is masked out. Loss = −(1.2 − 0.8)/2 = −0.2, clip fraction 1.
        let logp = t(&[0.5f64.ln(), 0.2f64.ln(), 0.9f64.ln()]);
        let old = t(&[0.4f64.ln(), 0.4f64.ln(), 0.1f64.ln()]);
        let adv = t(&[1.0, -1.0, 5.0]);
        let mask = t(&[1.0, 1.0, 0.0]);
        let (loss, frac) = policy_loss(&logp, &old, &adv, &mask, 0.2, 50.0);
        close(&loss, -0.2);
        close(&frac, 1.0);
        // Inside the trust region nothing clips: ratio 1.1 and 0.9 → −(1.1 − 0.9)/2.
        let (loss, frac) = policy_loss(
            &t(&[1.1f64.ln(), 0.9f64.ln()]),
            &t(&[0.0, 0.0]),
            &t(&[1.0, -1.0]),
            &t(&[1.0, 1.0]),
            0.2,
            50.0,
        );
        close(&loss, -0.1);
        close(&frac, 0.0);
        // The log-ratio clamp: a ratio of e^100 counts as e^2 before clipping (then 1.2).
        let (loss, _) = policy_loss(&t(&[0.0]), &t(&[-100.0]), &t(&[-1.0]), &t(&[1.0]), 0.2, 2.0);
        close(&loss, 2f64.exp());
        // Value: 0.5·((1−0)² + (0−2)²)/2 = 1.25.
        close(
            &value_loss(&t(&[1.0, 0.0]), &t(&[0.0, 2.0]), &t(&[1.0, 1.0])),
            1.25,
        );
        // KL([½, ½] ‖ [¼, ¾]) = ½ ln 2 + ½ ln ⅔; KL(p ‖ p) = 0; entropy of [½, ½] = ln 2.
        let p = t(&[0.5, 0.5]).log().view([1, 2]);
        let q = t(&[0.25, 0.75]).log().view([1, 2]);
        close(
            &kl_categorical(&p, &q).squeeze(),
            0.5 * 2f64.ln() + 0.5 * (2.0f64 / 3.0).ln(),
        );
        close(&kl_categorical(&p, &p).squeeze(), 0.0);
        close(&entropy(&p).squeeze(), 2f64.ln());
        // Joint log-probability: button class 1 (0.7) and camera class 0 (0.4).
        let lb = t(&[0.3, 0.7]).log().view([1, 2]);
        let lc = t(&[0.4, 0.6]).log().view([1, 2]);
        let l = action_logp(
            &lb,
            &lc,
            &Tensor::from_slice(&[1i64]),
            &Tensor::from_slice(&[0i64]),
        );
        close(&l.squeeze(), 0.28f64.ln());
        assert!((stored_logp(1, 0.7f32.ln(), 0.4f32.ln()) as f64 - 0.28f64.ln()).abs() < 1e-6);
        // Button class 2 (jump, camera meta off): the camera class does not count.
        let lb = Tensor::full([1, 3], (1.0f64 / 3.0).ln(), (Kind::Float, tch::Device::Cpu));
        let l = action_logp(
            &lb,
            &lc,
            &Tensor::from_slice(&[2i64]),
            &Tensor::from_slice(&[0i64]),
        );
        close(&l.squeeze(), (1.0f64 / 3.0).ln());
        assert_eq!(stored_logp(2, -1.0, -2.0), -1.0);
        // The inventory class passes its camera through.
        assert!(camera_used(8640) && camera_used(3) && !camera_used(0) && !camera_used(8638));
        // The tensor mask agrees with the scalar rule on every class.
        let all = Tensor::arange(8641, (Kind::Int64, tch::Device::Cpu)).view([1, 8641]);
        let mask = Vec::<f32>::try_from(camera_used_mask(&all).reshape([-1])).unwrap();
        assert!((0..8641).all(|c| (mask[c as usize] == 1.0) == camera_used(c)));
        assert_eq!(
            mask.iter().sum::<f32>(),
            4321.0,
            "4320 meta-on combinations + inventory"
        );
    }
}
