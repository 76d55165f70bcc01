//! AdamW (Loshchilov & Hutter) over a `VarStore`'s trainable variables, written out so its
//! moments can be saved and restored (`--resume`) under the variables' names. tch's
//! optimizers keep them inside libtorch, out of reach.
//!
//! `p ← p − lr·(m̂ / (√v̂ + ε) + λ·p)` with `m̂ = m / (1 − β₁ᵗ)`, `v̂ = v / (1 − β₂ᵗ)`;
//! β = (0.9, 0.999), ε = 1e-8. Decoupled weight decay λ, as PyTorch's `AdamW`.

use anyhow::{bail, Context, Result};
use std::path::Path;
use tch::{nn, Kind, Tensor};

pub struct AdamW {
    params: Vec<(String, Tensor)>,
    /// Per-parameter multiplier of the learning rate (1 unless [`AdamW::scale_lr`] set it).
    lr_scale: Vec<f64>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    t: i64,
    weight_decay: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

impl AdamW {
    pub fn new(vs: &nn::VarStore, weight_decay: f64) -> Self {
        Self::from_params(
            vs.variables()
                .into_iter()
                .filter(|(_, t)| t.requires_grad())
                .collect(),
            weight_decay,
        )
    }

    /// Over the trainable variables of several stores (the model and a training-only head);
    /// their names must be distinct, since the moments are saved under them.
    pub fn new_stores(stores: &[&nn::VarStore], weight_decay: f64) -> Result<Self> {
        let mut params: Vec<(String, Tensor)> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for vs in stores {
            for (name, t) in vs.variables() {
                if !t.requires_grad() {
                    continue;
                }
                if !seen.insert(name.clone()) {
                    bail!("AdamW: variable `{name}` is in two of its stores");
                }
                params.push((name, t));
            }
        }
        Ok(Self::from_params(params, weight_decay))
    }

    fn from_params(mut params: Vec<(String, Tensor)>, weight_decay: f64) -> Self {
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |p: &Tensor| p.zeros_like().to_kind(Kind::Float);
        let m = params.iter().map(|(_, p)| zeros(p)).collect();
        let v = params.iter().map(|(_, p)| zeros(p)).collect();
        AdamW {
            lr_scale: vec![1.0; params.len()],
            params,
            m,
            v,
            t: 0,
            weight_decay,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// Multiplies the learning rate of every parameter whose name starts with `prefix` by
    /// `k`; returns how many parameters matched.
    pub fn scale_lr(&mut self, prefix: &str, k: f64) -> usize {
        let mut n = 0;
        for (i, (name, _)) in self.params.iter().enumerate() {
            if name.starts_with(prefix) {
                self.lr_scale[i] = k;
                n += 1;
            }
        }
        n
    }

    pub fn zero_grad(&mut self) {
        for (_, p) in &mut self.params {
            p.zero_grad();
        }
    }

    /// Scales the gradients so their global L2 norm is at most `max`; returns the norm before.
    pub fn clip_grad_norm(&mut self, max: f64) -> f64 {
        let _g = tch::no_grad_guard();
        let mut sq = 0.0;
        for (_, p) in &self.params {
            let g = p.grad();
            if g.defined() {
                sq += g
                    .to_kind(Kind::Float)
                    .square()
                    .sum(Kind::Float)
                    .double_value(&[]);
            }
        }
        let norm = sq.sqrt();
        if norm > max && norm.is_finite() {
            let k = max / (norm + 1e-6);
            for (_, p) in &self.params {
                let mut g = p.grad();
                if g.defined() {
                    let _ = g.g_mul_scalar_(k);
                }
            }
        }
        norm
    }

    pub fn step(&mut self, lr: f64) {
        let _g = tch::no_grad_guard();
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 - b1.powi(self.t as i32);
        let c2 = 1.0 - b2.powi(self.t as i32);
        for (i, (_, p)) in self.params.iter_mut().enumerate() {
            let g = p.grad();
            if !g.defined() {
                continue;
            }
            let g = g.to_kind(Kind::Float);
            let m = &mut self.m[i];
            let v = &mut self.v[i];
            let _ = m.g_mul_scalar_(b1);
            let _ = m.g_add_(&(&g * (1.0 - b1)));
            let _ = v.g_mul_scalar_(b2);
            let _ = v.g_add_(&(g.square() * (1.0 - b2)));
            let update = (&*m / c1) / ((&*v / c2).sqrt() + self.eps)
                + p.to_kind(Kind::Float) * self.weight_decay;
            let _ = p.g_sub_(&(update * (lr * self.lr_scale[i])).to_kind(p.kind()));
        }
    }

    /// Steps taken.
    pub fn steps(&self) -> i64 {
        self.t
    }

    /// `m.<name>`, `v.<name>` and the step count, as safetensors (temp file + rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut ts: Vec<(String, Tensor)> = Vec::new();
        for (i, (name, _)) in self.params.iter().enumerate() {
            ts.push((format!("m.{name}"), self.m[i].shallow_clone()));
            ts.push((format!("v.{name}"), self.v[i].shallow_clone()));
        }
        ts.push(("t".into(), Tensor::from_slice(&[self.t])));
        let tmp = path.with_extension("tmp");
        Tensor::write_safetensors(&ts, &tmp)
            .with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("renaming into {}", path.display()))
    }

    /// Restores what [`AdamW::save`] wrote; every moment must be there with its shape.
    pub fn load(&mut self, path: &Path, vs: &nn::VarStore) -> Result<()> {
        let device = vs.device();
        let read = Tensor::read_safetensors(path)
            .with_context(|| format!("reading {}", path.display()))?;
        let map: std::collections::HashMap<String, Tensor> = read.into_iter().collect();
        for (i, (name, p)) in self.params.iter().enumerate() {
            for (key, slot) in [
                (format!("m.{name}"), &mut self.m[i]),
                (format!("v.{name}"), &mut self.v[i]),
            ] {
                let t = map
                    .get(&key)
                    .with_context(|| format!("{}: no `{key}`", path.display()))?;
                if t.size() != p.size() {
                    bail!(
                        "{}: `{key}` is {:?}, the model's is {:?}",
                        path.display(),
                        t.size(),
                        p.size()
                    );
                }
                *slot = t.to_device(device).to_kind(Kind::Float);
            }
        }
        self.t = map
            .get("t")
            .with_context(|| format!("{}: no step count `t`", path.display()))?
            .int64_value(&[0]);
        Ok(())
    }
}
