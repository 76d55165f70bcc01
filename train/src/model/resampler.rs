//! The view resampler: PyTorch `nn.TransformerEncoder` of default post-norm
//! `TransformerEncoderLayer`s (ReLU, FFN 2·H, LayerNorm eps 1e-5, dropout inactive in eval).
//! Input `[view_cls_tokens (nv) | observation patches | goal patches]`, no positional
//! embedding; the first nv outputs are the step's view tokens.
//! Parameter names: `view_resampler.layers.N.{self_attn.in_proj_weight, self_attn.in_proj_bias,
//! self_attn.out_proj.*, linear1.*, linear2.*, norm1.*, norm2.*}`.

use tch::nn::{self, Module};
use tch::Tensor;

const LN_EPS: f64 = 1e-5;

#[derive(Debug)]
struct Layer {
    in_proj_weight: Tensor,
    in_proj_bias: Tensor,
    out_proj: nn::Linear,
    linear1: nn::Linear,
    linear2: nn::Linear,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    heads: i64,
}

impl Layer {
    fn new(p: nn::Path, h: i64, heads: i64, ffn: i64) -> Self {
        let sa = &p / "self_attn";
        let ln = || nn::LayerNormConfig {
            eps: LN_EPS,
            ..Default::default()
        };
        Self {
            // `nn.MultiheadAttention`'s own init: Xavier-uniform over the (3H, H) matrix,
            // zero bias. A zero weight here would cut the patch tokens off from every
            // gradient.
            in_proj_weight: sa.var("in_proj_weight", &[3 * h, h], {
                let b = (6.0 / (4 * h) as f64).sqrt();
                nn::Init::Uniform { lo: -b, up: b }
            }),
            in_proj_bias: sa.zeros("in_proj_bias", &[3 * h]),
            out_proj: nn::linear(&sa / "out_proj", h, h, Default::default()),
            linear1: nn::linear(&p / "linear1", h, ffn, Default::default()),
            linear2: nn::linear(&p / "linear2", ffn, h, Default::default()),
            norm1: nn::layer_norm(&p / "norm1", vec![h], ln()),
            norm2: nn::layer_norm(&p / "norm2", vec![h], ln()),
            heads,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let (b, n, h) = x.size3().unwrap();
        let hd = h / self.heads;
        let qkv = x.linear(&self.in_proj_weight, Some(&self.in_proj_bias));
        let qkv = qkv.view([b, n, 3, self.heads, hd]).permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
        let a = Tensor::scaled_dot_product_attention::<Tensor>(
            &q, &k, &v, None, 0.0, false, None, false,
        );
        let a = self.out_proj.forward(&a.transpose(1, 2).reshape([b, n, h]));
        let x = self.norm1.forward(&(x + a));
        let f = self.linear2.forward(&self.linear1.forward(&x).relu());
        self.norm2.forward(&(x + f))
    }
}

#[derive(Debug)]
pub struct Resampler {
    layers: Vec<Layer>,
}

impl Resampler {
    pub fn new(p: nn::Path, h: usize, heads: usize, ffn: usize, num_layers: usize) -> Self {
        let layers = (0..num_layers)
            .map(|i| Layer::new(&p / "layers" / i, h as i64, heads as i64, ffn as i64))
            .collect();
        Self { layers }
    }

    /// (B, L, H) → (B, L, H).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for l in &self.layers {
            h = l.forward(&h);
        }
        h
    }
}
