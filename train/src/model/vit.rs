//! timm `VisionTransformer` as ROCKET-2 uses it (`features_only=True`, output of the last
//! block): the frozen DINO ViT-B/16 view backbone and the one-channel ViT-Ti/16 mask backbone.
//!
//! Layout: input (B, C, S, S) float → patch conv (k = s = patch) → (B, N, D) row-major patch
//! tokens → prepend `cls_token`, add `pos_embed` → pre-norm blocks (LayerNorm eps 1e-6, exact
//! erf GELU) → patch tokens of the last block, cls dropped, **no final norm** (timm's
//! features_only pruning removes `norm`/`head`, so those keys do not exist).
//! Parameter names: `<root>.model.{cls_token,pos_embed,patch_embed.proj.*,blocks.N.*}`.

use export::model_config::VitConfig;
use tch::nn::{self, Module};
use tch::Tensor;

const LN_EPS: f64 = 1e-6;

fn linear(p: nn::Path, i: usize, o: usize) -> nn::Linear {
    nn::linear(p, i as i64, o as i64, Default::default())
}

fn layer_norm(p: nn::Path, d: usize, eps: f64) -> nn::LayerNorm {
    nn::layer_norm(
        p,
        vec![d as i64],
        nn::LayerNormConfig {
            eps,
            ..Default::default()
        },
    )
}

#[derive(Debug)]
struct Block {
    norm1: nn::LayerNorm,
    qkv: nn::Linear,
    proj: nn::Linear,
    norm2: nn::LayerNorm,
    fc1: nn::Linear,
    fc2: nn::Linear,
    heads: i64,
}

impl Block {
    fn new(p: nn::Path, c: &VitConfig) -> Self {
        let d = c.embed_dim;
        Self {
            norm1: layer_norm(&p / "norm1", d, LN_EPS),
            qkv: linear(&p / "attn" / "qkv", d, 3 * d),
            proj: linear(&p / "attn" / "proj", d, d),
            norm2: layer_norm(&p / "norm2", d, LN_EPS),
            fc1: linear(&p / "mlp" / "fc1", d, c.mlp_dim),
            fc2: linear(&p / "mlp" / "fc2", c.mlp_dim, d),
            heads: c.num_heads as i64,
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let (b, n, d) = x.size3().unwrap();
        let hd = d / self.heads;
        // qkv rows [0:D] Q, [D:2D] K, [2D:3D] V; heads are contiguous slices of width hd.
        let qkv = self
            .qkv
            .forward(&self.norm1.forward(x))
            .view([b, n, 3, self.heads, hd])
            .permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2)); // (B, heads, N, hd)
        let a = Tensor::scaled_dot_product_attention::<Tensor>(
            &q, &k, &v, None, 0.0, false, None, false,
        );
        let a = a.transpose(1, 2).reshape([b, n, d]);
        let x = x + self.proj.forward(&a);
        let h = self
            .fc2
            .forward(&self.fc1.forward(&self.norm2.forward(&x)).gelu("none"));
        x + h
    }
}

/// A ViT backbone; parameters under `<root>/model`.
#[derive(Debug)]
pub struct Vit {
    patch_embed: nn::Conv2D,
    cls_token: Tensor,
    pos_embed: Tensor,
    blocks: Vec<Block>,
    embed_dim: i64,
}

impl Vit {
    /// `root` is e.g. `vs.root() / "view_backbone"`; `num_patches` = (S / patch)².
    pub fn new(root: nn::Path, c: &VitConfig, num_patches: usize) -> Self {
        let p = root / "model";
        let d = c.embed_dim as i64;
        let conv = nn::ConvConfig {
            stride: c.patch_size as i64,
            ..Default::default()
        };
        Self {
            patch_embed: nn::conv2d(
                &p / "patch_embed" / "proj",
                c.in_chans as i64,
                d,
                c.patch_size as i64,
                conv,
            ),
            // timm's init: N(0, 1e-6) class token, N(0, 0.02) position embedding.
            cls_token: p.var(
                "cls_token",
                &[1, 1, d],
                nn::Init::Randn {
                    mean: 0.0,
                    stdev: 1e-6,
                },
            ),
            pos_embed: p.var(
                "pos_embed",
                &[1, num_patches as i64 + 1, d],
                crate::model::token_init(),
            ),
            blocks: (0..c.depth)
                .map(|i| Block::new(&p / "blocks" / i, c))
                .collect(),
            embed_dim: d,
        }
    }

    /// (B, C, S, S) float → (B, N, D) last-block patch tokens, row-major (token = row·g + col).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let b = x.size()[0];
        let tokens = self.patch_embed.forward(x).flatten(2, 3).transpose(1, 2); // (B, N, D)
        let n = tokens.size()[1];
        let cls = self.cls_token.expand([b, 1, self.embed_dim], true);
        let mut h = Tensor::cat(&[cls, tokens], 1) + &self.pos_embed;
        for blk in &self.blocks {
            h = blk.forward(&h);
        }
        h.narrow(1, 1, n)
    }
}
