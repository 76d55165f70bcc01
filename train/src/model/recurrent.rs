//! The recurrent stack: MineStudio `ResidualRecurrentBlocks` with `recurrence_type =
//! "transformer"` (VPT `MaskedAttention` + `SelfAttentionLayer`), Transformer-XL style with a
//! K/V memory of `maxlen` tokens.
//!
//! Per block on a chunk X of L tokens (B, L, H):
//! ```text
//!  Y = LN_pre_r_ln(X)                 Q = Y Wq^T + bq   K = Y Wk^T   V = Y Wv^T   R = Y Wr^T + br
//!  Kc = [K_mem | K]  Vc = [V_mem | V]  valid = [mask_mem | 1…1]            (maxlen + L columns)
//!  query i sits at column c = maxlen + i; key j is allowed iff c − maxlen < j ≤ c and valid[j]
//!  logit_h(i, j) = Q_h[i]·Kc_h[j] / d  +  Σ_m R[i, 10h + m] · b_nd[m, c − j]  − 1e9·¬allowed
//!  Z = Y + proj(softmax(logit) Vc)    # the residual is added to the *normalized* Y (reference)
//!  X' = Z + mlp1(relu(mlp0(LN_mlp0(Z))))
//!  new memory = last maxlen columns of Kc, Vc, valid (oldest first)
//! ```
//! The window counts tokens, not steps: token k of step s sees the previous maxlen − 1 tokens.
//!
//! ```text
//!   columns:  | memory (maxlen, oldest → newest) | chunk (L) |
//!   query i:            [ c−maxlen+1 ............. c ]        (c = maxlen + i)
//! ```

use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

const LN_EPS: f64 = 1e-5;
const REL_BASIS: i64 = 10;

/// One block's memory: K, V (B, maxlen, H) and validity (B, maxlen) bool, oldest slot first.
#[derive(Debug)]
pub struct BlockState {
    pub k: Tensor,
    pub v: Tensor,
    pub valid: Tensor,
}

impl BlockState {
    pub fn zeros(batch: i64, maxlen: i64, h: i64, device: Device, kind: Kind) -> Self {
        Self {
            k: Tensor::zeros([batch, maxlen, h], (kind, device)),
            v: Tensor::zeros([batch, maxlen, h], (kind, device)),
            valid: Tensor::zeros([batch, maxlen], (Kind::Bool, device)),
        }
    }
}

#[derive(Debug)]
pub struct RecurrentBlock {
    pre_r_ln: nn::LayerNorm,
    q_layer: nn::Linear,
    k_layer: nn::Linear,
    v_layer: nn::Linear,
    proj_layer: nn::Linear,
    r_layer: nn::Linear,
    b_nd: Tensor,
    mlp0_norm: nn::LayerNorm,
    mlp0: nn::Linear,
    mlp1: nn::Linear,
    heads: i64,
    maxlen: i64,
}

impl RecurrentBlock {
    pub fn new(p: nn::Path, h: usize, heads: usize, maxlen: usize, mlp: usize) -> Self {
        let (h, heads, maxlen, mlp) = (h as i64, heads as i64, maxlen as i64, mlp as i64);
        let o = &p / "r" / "orc_block";
        let ln = || nn::LayerNormConfig {
            eps: LN_EPS,
            ..Default::default()
        };
        let nobias = nn::LinearConfig {
            bias: false,
            ..Default::default()
        };
        Self {
            pre_r_ln: nn::layer_norm(&p / "pre_r_ln", vec![h], ln()),
            q_layer: nn::linear(&o / "q_layer", h, h, Default::default()),
            k_layer: nn::linear(&o / "k_layer", h, h, nobias),
            v_layer: nn::linear(&o / "v_layer", h, h, nobias),
            proj_layer: nn::linear(&o / "proj_layer", h, h, Default::default()),
            r_layer: nn::linear(&o / "r_layer", h, REL_BASIS * heads, Default::default()),
            b_nd: o.zeros("b_nd", &[REL_BASIS, maxlen]),
            mlp0_norm: nn::layer_norm(&p / "mlp0" / "norm", vec![h], ln()),
            mlp0: nn::linear(&p / "mlp0" / "layer", h, mlp, nobias),
            mlp1: nn::linear(&p / "mlp1" / "layer", mlp, h, Default::default()),
            heads,
            maxlen,
        }
    }

    /// X (B, L, H) with the block's memory → X' (B, L, H); the memory is advanced in place.
    pub fn forward(&self, x: &Tensor, state: &mut BlockState) -> Tensor {
        self.forward_seg(x, state, None)
    }

    /// As [`RecurrentBlock::forward`], with episode boundaries inside the chunk: `seg`
    /// (B, L) i64 numbers each token's episode, 0 for the episode the memory belongs to and
    /// counting up at every episode start. A token attends only to columns of its own
    /// episode, and the memory left behind keeps only the chunk's last episode. Exactly a
    /// step-by-step run that resets the memory at each episode start.
    pub fn forward_seg(&self, x: &Tensor, state: &mut BlockState, seg: Option<&Tensor>) -> Tensor {
        let (b, l, h) = x.size3().unwrap();
        let (heads, maxlen) = (self.heads, self.maxlen);
        let d = h / heads;
        let device = x.device();
        let y = self.pre_r_ln.forward(x);
        let q = self.q_layer.forward(&y);
        let k = self.k_layer.forward(&y);
        let v = self.v_layer.forward(&y);
        let r = self.r_layer.forward(&y); // (B, L, 10·heads)

        let kc = Tensor::cat(&[&state.k, &k], 1); // (B, maxlen+L, H)
        let vc = Tensor::cat(&[&state.v, &v], 1);
        let valid = Tensor::cat(
            &[
                state.valid.shallow_clone(),
                Tensor::ones([b, l], (Kind::Bool, device)),
            ],
            1,
        );
        let cols = maxlen + l;

        let split = |t: &Tensor, n: i64| t.view([b, n, heads, d]).transpose(1, 2); // (B, heads, n, d)
        let (qh, kh, vh) = (split(&q, l), split(&kc, cols), split(&vc, cols));
        let logits = qh.matmul(&kh.transpose(-2, -1)) / (d as f64); // 1/d (muP factor), (B, heads, L, cols)

        // Relative-position bias by distance: (B, heads, L, 10) @ (10, maxlen) → (B, heads, L, maxlen).
        let rb = r
            .view([b, l, heads, REL_BASIS])
            .transpose(1, 2)
            .matmul(&self.b_nd);
        // dist(i, j) = maxlen + i − j; allowed band 0 ≤ dist < maxlen.
        let i = Tensor::arange(l, (Kind::Int64, device)).unsqueeze(1);
        let j = Tensor::arange(cols, (Kind::Int64, device)).unsqueeze(0);
        let dist = (i + maxlen) - j; // (L, cols)
        let band = dist.ge(0).logical_and(&dist.lt(maxlen));
        let index = dist.clamp(0, maxlen - 1).expand([b, heads, l, cols], false);
        let bias = rb.gather(3, &index, false);
        let mut allowed = band.unsqueeze(0).logical_and(&valid.unsqueeze(1)); // (B, L, cols)
        let seg_cols = seg.map(|sg| {
            let sg = sg.to_device(device);
            let cols = Tensor::cat(
                &[
                    Tensor::zeros([b, maxlen], (Kind::Int64, device)),
                    sg.shallow_clone(),
                ],
                1,
            );
            allowed = allowed.logical_and(&sg.unsqueeze(2).eq_tensor(&cols.unsqueeze(1)));
            (cols, sg.select(1, l - 1))
        });
        let allowed = allowed.unsqueeze(1); // (B, 1, L, cols)
        let penalty = allowed.logical_not().to_kind(x.kind()) * -1e9;
        let attn = (logits + bias + penalty).softmax(-1, x.kind());
        let a = attn.matmul(&vh).transpose(1, 2).reshape([b, l, h]);

        let z = &y + self.proj_layer.forward(&a);
        let out = &z
            + self
                .mlp1
                .forward(&self.mlp0.forward(&self.mlp0_norm.forward(&z)).relu());

        state.k = kc.narrow(1, l, maxlen);
        state.v = vc.narrow(1, l, maxlen);
        state.valid = valid.narrow(1, l, maxlen);
        if let Some((cols, last)) = seg_cols {
            // Columns of earlier episodes are no memory of the last one.
            let same = cols.narrow(1, l, maxlen).eq_tensor(&last.unsqueeze(1));
            state.valid = state.valid.logical_and(&same);
        }
        out
    }
}
