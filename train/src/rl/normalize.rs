//! The value head's EWMA normaliser (VPT's `NormalizeEwma`, β 0.99999 in ROCKET-3): the
//! value head predicts normalised returns; the normaliser tracks the returns' debiased
//! exponential moving mean and mean square, and values are denormalised before GAE.

use serde::{Deserialize, Serialize};

/// The running statistics. Serialised into RL checkpoints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EwmaNormalizer {
    pub beta: f64,
    /// Floor of the variance (VPT: 1e-2), so early tiny batches do not blow values up.
    pub min_var: f64,
    pub mean: f64,
    pub mean_sq: f64,
    /// Σ of the weights so far (the debiasing term: 1 − β^n for n updates).
    pub debias: f64,
}

impl EwmaNormalizer {
    pub fn new(beta: f64) -> Self {
        EwmaNormalizer {
            beta,
            min_var: 1e-2,
            mean: 0.0,
            mean_sq: 0.0,
            debias: 0.0,
        }
    }

    /// The debiased mean and variance (0 and 1 before any update).
    pub fn stats(&self) -> (f64, f64) {
        if self.debias <= 0.0 {
            return (0.0, 1.0);
        }
        let m = self.mean / self.debias;
        let sq = self.mean_sq / self.debias;
        (m, (sq - m * m).max(self.min_var))
    }

    /// One update from a batch of returns (its mean and mean square, weight 1 − β).
    pub fn update(&mut self, xs: &[f32]) {
        if xs.is_empty() {
            return;
        }
        let n = xs.len() as f64;
        let m = xs.iter().map(|&x| x as f64).sum::<f64>() / n;
        let sq = xs.iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>() / n;
        let w = 1.0 - self.beta;
        self.mean = self.beta * self.mean + w * m;
        self.mean_sq = self.beta * self.mean_sq + w * sq;
        self.debias = self.beta * self.debias + w;
    }

    pub fn normalize(&self, x: f32) -> f32 {
        let (m, v) = self.stats();
        ((x as f64 - m) / v.sqrt()) as f32
    }

    pub fn denormalize(&self, x: f32) -> f32 {
        let (m, v) = self.stats();
        (x as f64 * v.sqrt() + m) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debiased_statistics_and_round_trip() {
        let mut n = EwmaNormalizer::new(0.99999);
        assert_eq!(n.stats(), (0.0, 1.0));
        assert_eq!(n.normalize(3.0), 3.0);
        // One update: the debiased mean is the batch mean, whatever β.
        n.update(&[1.0, 3.0]);
        let (m, v) = n.stats();
        assert!((m - 2.0).abs() < 1e-9 && (v - 1.0).abs() < 1e-6, "{m} {v}");
        // Second batch: weights (1−β)β and (1−β), normalised by their sum.
        n.update(&[10.0]);
        let (b, w) = (0.99999f64, 1.0 - 0.99999f64);
        let want_m = (b * w * 2.0 + w * 10.0) / (b * w + w);
        let want_sq = (b * w * 5.0 + w * 100.0) / (b * w + w);
        let (m, v) = n.stats();
        assert!((m - want_m).abs() < 1e-6, "{m} {want_m}");
        assert!((v - (want_sq - want_m * want_m)).abs() < 1e-4);
        for x in [-3.0f32, 0.0, 0.5, 7.0] {
            assert!((n.denormalize(n.normalize(x)) - x).abs() < 1e-5);
        }
        // A constant stream: the variance floor holds.
        let mut c = EwmaNormalizer::new(0.9);
        for _ in 0..10 {
            c.update(&[4.0, 4.0]);
        }
        assert!((c.stats().1 - 1e-2).abs() < 1e-9);
    }
}
