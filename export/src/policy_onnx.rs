//! The three ONNX graphs of the ROCKET-2 policy (batch 1, static shapes; see `docs/ONNX.md`):
//!
//! * `vision.onnx`: camera frame u8 (1, S, S, 3) → `obs_tokens` (1, N, H): normalization, the
//!   view ViT, `updim_obs`. Once per step.
//! * `goal.onnx`: goal image u8 (1, S, S, 3) + mask u8 (1, S, S) → `cross_tokens` (1, N, H): the
//!   view ViT, the mask ViT, `updim_cross`. Once per episode.
//! * `step.onnx`: obs tokens, cross tokens, interaction id, previous action and the recurrent
//!   memory → log-probabilities, value, aux head and the new memory: resampler, step tokens,
//!   recurrent blocks (window of `maxlen` tokens), heads. The memory is explicit: per block
//!   `mem_k_i`, `mem_v_i` (1, maxlen, H) f32 and `mem_valid_i` (1, maxlen) bool in,
//!   `new_k_i`, `new_v_i`, `new_valid_i` out (oldest slot first, shifted by n tokens), so the
//!   caller keeps a fixed-size window and the step cost does not grow with the episode.

use crate::graph::{Bias, Emitter, Precision, Prefix, Weights};
use crate::model_config::{
    ModelConfig, VitConfig, AUX_VIS_DIM, BUTTON_CLASSES, CAMERA_CLASSES, REL_BIAS_BASIS,
};
use crate::onnx::{AttributeProto, DataType, ModelProto};
use crate::vpt::BINARY_KEYS;

/// ImageNet mean/std of the view backbone's input (timm's data config of
/// `vit_base_patch16_224.dino`); the one definition (the tch model and the manifest use it).
pub const RGB_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
pub const RGB_STD: [f32; 3] = [0.229, 0.224, 0.225];

fn finish(e: Emitter, name: &str) -> ModelProto {
    e.into_model(name)
}

/// u8 NHWC RGB → normalized float NCHW.
fn preprocess_rgb(e: &mut Emitter, image: &str) -> String {
    let f = e.op(
        "Cast",
        &[image],
        vec![AttributeProto::int("to", DataType::Float as i64)],
    );
    let k = e.const_f32("inv255", &[], &[1.0 / 255.0]);
    let f = e.op("Mul", &[&f, &k], vec![]);
    let mean = e.const_f32("rgb_mean", &[1, 1, 1, 3], &RGB_MEAN);
    let std = e.const_f32("rgb_std", &[1, 1, 1, 3], &RGB_STD);
    let f = e.op("Sub", &[&f, &mean], vec![]);
    let f = e.op("Div", &[&f, &std], vec![]);
    e.transpose(&f, &[0, 3, 1, 2])
}

/// timm ViT (`VisionTransformer`), features_only, last block, cls dropped: NCHW → (1, N, D).
fn vit(e: &mut Emitter, x: &str, vit: &Prefix, c: &VitConfig, num_patches: usize) -> String {
    let p = c.patch_size as i64;
    let d = c.embed_dim as i64;
    let n = num_patches as i64;
    let proj = vit.pp("patch_embed").pp("proj");
    let w = e.weight(&proj.key("weight"));
    let b = e.weight(&proj.key("bias"));
    let conv = e.op(
        "Conv",
        &[x, &w, &b],
        vec![
            AttributeProto::ints("kernel_shape", &[p, p]),
            AttributeProto::ints("strides", &[p, p]),
        ],
    );
    let t = e.reshape(&conv, &[1, d, n]);
    let t = e.transpose(&t, &[0, 2, 1]);
    let cls = e.weight(&vit.key("cls_token"));
    let pos = e.weight(&vit.key("pos_embed"));
    let h = e.concat(&[&cls, &t], 1);
    let mut h = e.op("Add", &[&h, &pos], vec![]);
    let blocks = vit.pp("blocks");
    for i in 0..c.depth {
        h = vit_block(e, &h, &blocks.pp(i), n + 1, d, c.num_heads as i64);
    }
    e.slice(&h, 1, 1, n + 1)
}

/// timm `Block`: pre-norm attention and MLP, each residual, over `tokens` tokens of width `d`.
fn vit_block(e: &mut Emitter, h: &str, blk: &Prefix, tokens: i64, d: i64, heads: i64) -> String {
    let y = e.layer_norm(h, &blk.pp("norm1"), 1e-6);
    let attn = blk.pp("attn");
    let qkv = e.linear_module(&y, &attn.pp("qkv"), Bias::Yes);
    let a = e.mhsa_fused(&qkv, tokens, d, heads);
    let a = e.linear_module(&a, &attn.pp("proj"), Bias::Yes);
    let h = e.op("Add", &[h, &a], vec![]);
    let y = e.layer_norm(&h, &blk.pp("norm2"), 1e-6);
    let mlp = blk.pp("mlp");
    let f = e.linear_module(&y, &mlp.pp("fc1"), Bias::Yes);
    let f = e.gelu(&f);
    let f = e.linear_module(&f, &mlp.pp("fc2"), Bias::Yes);
    e.op("Add", &[&h, &f], vec![])
}

/// A 1×1 conv without bias (`updim_*`, weight (H, Cin, 1, 1)) on tokens (1, N, Cin).
fn updim(e: &mut Emitter, x: &str, module: &Prefix, weights: &Weights) -> String {
    let key = module.key("weight");
    let (shape, _) = weights.get(&key);
    let (out, inp) = (shape[0], shape[1]);
    // The checkpoint layout (H, Cin, 1, 1) is a (H, Cin) linear weight; reshape in the graph.
    let w = e.weight(&key);
    let w2 = e.reshape(&w, &[out as i64, inp as i64]);
    let wt = e.transpose(&w2, &[1, 0]);
    e.op("MatMul", &[x, &wt], vec![])
}

fn view_backbone() -> Prefix {
    Prefix::new("view_backbone").pp("model")
}

/// `vision.onnx`.
pub fn vision_graph(
    cfg: &ModelConfig,
    weights: &Weights,
    precision: Precision,
) -> (ModelProto, Vec<String>) {
    let mut e = Emitter::new(weights, precision);
    let s = cfg.image_size() as i64;
    let image = e.input("image", DataType::Uint8, &[1, s, s, 3]);
    let x = preprocess_rgb(&mut e, &image);
    let f = vit(
        &mut e,
        &x,
        &view_backbone(),
        &cfg.file.view_backbone,
        cfg.num_patches(),
    );
    let t = updim(&mut e, &f, &Prefix::new("updim_obs"), weights);
    e.output(
        &t,
        "obs_tokens",
        DataType::Float,
        &[1, cfg.num_patches() as i64, cfg.hiddim() as i64],
    );
    let keys = e.weight_keys();
    (finish(e, "rocket2_vision"), keys)
}

/// `goal.onnx`.
pub fn goal_graph(
    cfg: &ModelConfig,
    weights: &Weights,
    precision: Precision,
) -> (ModelProto, Vec<String>) {
    let mut e = Emitter::new(weights, precision);
    let s = cfg.image_size() as i64;
    let image = e.input("goal_image", DataType::Uint8, &[1, s, s, 3]);
    let mask = e.input("goal_mask", DataType::Uint8, &[1, s, s]);
    let x = preprocess_rgb(&mut e, &image);
    let g = vit(
        &mut e,
        &x,
        &view_backbone(),
        &cfg.file.view_backbone,
        cfg.num_patches(),
    );
    // The mask enters raw (0/1), one channel, no normalization.
    let m = e.op(
        "Cast",
        &[&mask],
        vec![AttributeProto::int("to", DataType::Float as i64)],
    );
    let m = e.reshape(&m, &[1, 1, s, s]);
    let mf = vit(
        &mut e,
        &m,
        &Prefix::new("mask_backbone").pp("model"),
        &cfg.file.mask_backbone,
        cfg.num_patches(),
    );
    let cat = e.concat(&[&g, &mf], 2);
    let t = updim(&mut e, &cat, &Prefix::new("updim_cross"), weights);
    e.output(
        &t,
        "cross_tokens",
        DataType::Float,
        &[1, cfg.num_patches() as i64, cfg.hiddim() as i64],
    );
    let keys = e.weight_keys();
    (finish(e, "rocket2_goal"), keys)
}

/// Names of the memory tensors of block `i`: (k, v, valid) inputs and outputs.
pub fn memory_names(i: usize) -> ([String; 3], [String; 3]) {
    (
        [
            format!("mem_k_{i}"),
            format!("mem_v_{i}"),
            format!("mem_valid_{i}"),
        ],
        [
            format!("new_k_{i}"),
            format!("new_v_{i}"),
            format!("new_valid_{i}"),
        ],
    )
}

/// The step graph's sizes, from the config.
struct StepDims {
    h: i64,
    np: i64,
    nv: i64,
    /// Tokens per step.
    n: i64,
    maxlen: i64,
    heads: i64,
}

impl StepDims {
    fn new(cfg: &ModelConfig) -> Self {
        Self {
            h: cfg.hiddim() as i64,
            np: cfg.num_patches() as i64,
            nv: cfg.num_view_tokens() as i64,
            n: cfg.tokens_per_step() as i64,
            maxlen: cfg.maxlen() as i64,
            heads: cfg.num_heads() as i64,
        }
    }

    /// Key columns of a block's attention: the memory window, then this step's tokens.
    fn cols(&self) -> i64 {
        self.maxlen + self.n
    }
}

/// `step.onnx`.
pub fn step_graph(
    cfg: &ModelConfig,
    weights: &Weights,
    precision: Precision,
) -> (ModelProto, Vec<String>) {
    let mut e = Emitter::new(weights, precision);
    let dm = StepDims::new(cfg);
    let (h, np, maxlen) = (dm.h, dm.np, dm.maxlen);

    let obs = e.input("obs_tokens", DataType::Float, &[1, np, h]);
    let cross = e.input("cross_tokens", DataType::Float, &[1, np, h]);
    let obj_id = e.input("obj_id", DataType::Int64, &[1]);
    let prev = cfg.use_prev_action().then(|| {
        (
            e.input(
                "prev_buttons",
                DataType::Int64,
                &[1, BINARY_KEYS.len() as i64],
            ),
            e.input("prev_camera", DataType::Float, &[1, 2]),
        )
    });
    let mut mem = Vec::new();
    for i in 0..cfg.num_layers() {
        let (ins, _) = memory_names(i);
        let k = e.input(&ins[0], DataType::Float, &[1, maxlen, h]);
        let v = e.input(&ins[1], DataType::Float, &[1, maxlen, h]);
        let m = e.input(&ins[2], DataType::Bool, &[1, maxlen]);
        mem.push((k, v, m));
    }

    // View resampler over [view_cls_tokens | obs | cross].
    let root = Prefix::root();
    let cls = e.weight(&root.key("view_cls_tokens"));
    let mut x = e.concat(&[&cls, &obs, &cross], 1);
    let layers = root.pp("view_resampler").pp("layers");
    let l = dm.nv + 2 * np;
    for i in 0..cfg.num_layers() {
        // Only the nv view rows leave the resampler: the last layer computes just those
        // (its keys and values still come from all l tokens).
        let rows = if i + 1 == cfg.num_layers() { dm.nv } else { l };
        x = resampler_layer(&mut e, &x, &layers.pp(i), l, rows, &dm);
    }
    let view = x;

    // Step tokens: [v0 .. v(nv-1), interaction[obj_id + 1], prev action].
    let one = e.const_i64("one_i64", &[], &[1]);
    let row = e.op("Add", &[&obj_id, &one], vec![]);
    let table = e.weight(&root.pp("interaction").key("weight"));
    let cond = e.op(
        "Gather",
        &[&table, &row],
        vec![AttributeProto::int("axis", 0)],
    ); // (1, H)
    let cond = e.reshape(&cond, &[1, 1, h]);
    let mut parts = vec![view, cond];
    if let Some((pb, pc)) = &prev {
        let act = action_embedding(&mut e, pb, pc, &root.pp("action_embedding_layer"));
        parts.push(e.reshape(&act, &[1, 1, h]));
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let mut x = e.concat(&refs, 1); // (1, n, H)

    let consts = AttentionConsts::new(&mut e, &dm);
    let blocks = root.pp("recurrent").pp("blocks");
    let mut new_mem = Vec::new();
    for (i, m) in mem.iter().enumerate() {
        let (y, nm) = recurrent_block(&mut e, &x, m, &blocks.pp(i), &consts, &dm);
        x = y;
        new_mem.push(nm);
    }

    heads(&mut e, &x, &root, &dm);
    // Memory outputs after the heads, in block order (the order of `package::graph_io`).
    for (i, (nk, nvv, nm)) in new_mem.iter().enumerate() {
        let (_, outs) = memory_names(i);
        e.output(nk, &outs[0], DataType::Float, &[1, maxlen, h]);
        e.output(nvv, &outs[1], DataType::Float, &[1, maxlen, h]);
        e.output(nm, &outs[2], DataType::Bool, &[1, maxlen]);
    }
    let keys = e.weight_keys();
    (finish(e, "rocket2_step"), keys)
}

/// `nn.TransformerEncoderLayer` (post-norm, ReLU) over `l` tokens: `view_resampler.layers.i`,
/// returning the outputs of the first `rows` tokens (all `l` for every layer but the last).
/// Past the attention every op is per token, so the dropped rows are never computed.
fn resampler_layer(
    e: &mut Emitter,
    x: &str,
    layer: &Prefix,
    l: i64,
    rows: i64,
    dm: &StepDims,
) -> String {
    let attn = layer.pp("self_attn");
    // `nn.MultiheadAttention` keeps its packed input projection as two bare parameters.
    let qkv = e.linear(
        x,
        &attn.key("in_proj_weight"),
        Some(&attn.key("in_proj_bias")),
    );
    let a = e.mhsa_fused_rows(&qkv, l, dm.h, dm.heads, rows);
    let a = e.linear_module(&a, &attn.pp("out_proj"), Bias::Yes);
    let x = if rows < l {
        e.slice(x, 1, 0, rows)
    } else {
        x.to_string()
    };
    let r = e.op("Add", &[&x, &a], vec![]);
    let x = e.layer_norm(&r, &layer.pp("norm1"), 1e-5);
    let f = e.linear_module(&x, &layer.pp("linear1"), Bias::Yes);
    let f = e.op("Relu", &[&f], vec![]);
    let f = e.linear_module(&f, &layer.pp("linear2"), Bias::Yes);
    let r = e.op("Add", &[&x, &f], vec![]);
    e.layer_norm(&r, &layer.pp("norm2"), 1e-5)
}

/// ROCKET-2's `ActionEmbedding` of the previous env action: a linear layer on the camera
/// `[pitch, yaw]` plus one `Embedding(2, H)` per button of [`BINARY_KEYS`] → (1, H).
fn action_embedding(e: &mut Emitter, buttons: &str, camera: &str, module: &Prefix) -> String {
    let mut act = e.linear_module(camera, &module.pp("camera_layer"), Bias::Yes);
    let binary = module.pp("binary_layers");
    for (k, button) in BINARY_KEYS.iter().enumerate() {
        let b = e.select(buttons, 1, k as i64); // (1,)
        let t = e.weight(
            &binary
                .pp(format_args!("act_{}", button.module_suffix()))
                .key("weight"),
        );
        let emb = e.op("Gather", &[&t, &b], vec![AttributeProto::int("axis", 0)]);
        act = e.op("Add", &[&act, &emb], vec![]);
    }
    act
}

/// Constants every recurrent block shares: the relative-distance index and the causal band
/// for queries 0..n and columns 0..cols, the all-valid mask of this step's tokens, scalars.
struct AttentionConsts {
    index: String,
    band: String,
    chunk_valid: String,
    zero: String,
    neg: String,
    inv_d: String,
}

impl AttentionConsts {
    fn new(e: &mut Emitter, dm: &StepDims) -> Self {
        let (n, cols, maxlen) = (dm.n, dm.cols(), dm.maxlen);
        let mut index = Vec::with_capacity((n * cols) as usize);
        let mut band = Vec::with_capacity((n * cols) as usize);
        for i in 0..n {
            for j in 0..cols {
                let dist = maxlen + i - j;
                band.push((0..maxlen).contains(&dist));
                index.push(dist.clamp(0, maxlen - 1));
            }
        }
        let index = e.const_i64("rel_index", &[1, 1, n, cols], &index);
        let heads_shape = e.const_i64("rel_index_shape", &[4], &[1, dm.heads, n, cols]);
        let index = e.op("Expand", &[&index, &heads_shape], vec![]);
        Self {
            index,
            band: e.const_bool("band", &[1, 1, n, cols], &band),
            chunk_valid: e.const_bool("chunk_valid", &[1, n], &vec![true; n as usize]),
            zero: e.const_f32("zero", &[], &[0.0]),
            neg: e.const_f32("neg_1e9", &[], &[-1e9]),
            inv_d: e.const_f32("inv_d", &[], &[1.0 / (dm.h / dm.heads) as f32]),
        }
    }
}

/// One Transformer-XL block (`recurrent.blocks.i`): the relative-position attention over the
/// memory window and this step (`r.orc_block`), then the two-layer MLP. Returns the block's
/// output and its new memory (K, V, valid), shifted by this step's tokens.
fn recurrent_block(
    e: &mut Emitter,
    x: &str,
    (mk, mv, mm): &(String, String, String),
    block: &Prefix,
    c: &AttentionConsts,
    dm: &StepDims,
) -> (String, (String, String, String)) {
    let (n, h, heads, cols) = (dm.n, dm.h, dm.heads, dm.cols());
    let d = h / heads;
    let o = block.pp("r").pp("orc_block");
    let y = e.layer_norm(x, &block.pp("pre_r_ln"), 1e-5);
    let q = e.linear_module(&y, &o.pp("q_layer"), Bias::Yes);
    let kk = e.linear_module(&y, &o.pp("k_layer"), Bias::No);
    let vv = e.linear_module(&y, &o.pp("v_layer"), Bias::No);
    let r = e.linear_module(&y, &o.pp("r_layer"), Bias::Yes);
    let kc = e.concat(&[mk, &kk], 1);
    let vc = e.concat(&[mv, &vv], 1);
    let valid = e.concat(&[mm, &c.chunk_valid], 1);
    let qh = e.reshape(&q, &[1, n, heads, d]);
    let qh = e.transpose(&qh, &[0, 2, 1, 3]);
    let kh = e.reshape(&kc, &[1, cols, heads, d]);
    let kh = e.transpose(&kh, &[0, 2, 3, 1]);
    let vh = e.reshape(&vc, &[1, cols, heads, d]);
    let vh = e.transpose(&vh, &[0, 2, 1, 3]);
    let logits = e.op("MatMul", &[&qh, &kh], vec![]);
    let logits = e.op("Mul", &[&logits, &c.inv_d], vec![]); // 1/d, not 1/sqrt(d)
    let rh = e.reshape(&r, &[1, n, heads, REL_BIAS_BASIS as i64]);
    let rh = e.transpose(&rh, &[0, 2, 1, 3]);
    let b_nd = e.weight(&o.key("b_nd"));
    let rb = e.op("MatMul", &[&rh, &b_nd], vec![]); // (1, heads, n, maxlen) by distance
    let bias = e.op(
        "GatherElements",
        &[&rb, &c.index],
        vec![AttributeProto::int("axis", 3)],
    );
    let vu = e.reshape(&valid, &[1, 1, 1, cols]);
    let allowed = e.op("And", &[&c.band, &vu], vec![]);
    let penalty = e.op("Where", &[&allowed, &c.zero, &c.neg], vec![]);
    let s = e.op("Add", &[&logits, &bias], vec![]);
    let s = e.op("Add", &[&s, &penalty], vec![]);
    let attn = e.op("Softmax", &[&s], vec![AttributeProto::int("axis", -1)]);
    let a = e.op("MatMul", &[&attn, &vh], vec![]);
    let a = e.transpose(&a, &[0, 2, 1, 3]);
    let a = e.reshape(&a, &[1, n, h]);
    let a = e.linear_module(&a, &o.pp("proj_layer"), Bias::Yes);
    let z = e.op("Add", &[&y, &a], vec![]); // residual on the normalized input (reference)
    let m = e.layer_norm(&z, &block.pp("mlp0").pp("norm"), 1e-5);
    let m = e.linear_module(&m, &block.pp("mlp0").pp("layer"), Bias::No);
    let m = e.op("Relu", &[&m], vec![]);
    let m = e.linear_module(&m, &block.pp("mlp1").pp("layer"), Bias::Yes);
    let out = e.op("Add", &[&z, &m], vec![]);
    let nk = e.slice(&kc, 1, n, cols);
    let nvv = e.slice(&vc, 1, n, cols);
    let nm = e.slice(&valid, 1, n, cols);
    (out, (nk, nvv, nm))
}

/// `lastlayer`, `final_ln` and the heads: the policy (`pi_head`, on the last token), the value
/// (`value_head`) and the auxiliary visibility head (`aux_vis_head`, on the last view token).
fn heads(e: &mut Emitter, x: &str, root: &Prefix, dm: &StepDims) {
    let last = root.pp("lastlayer");
    let z = e.op("Relu", &[x], vec![]);
    let z = e.layer_norm(&z, &last.pp("norm"), 1e-5);
    let z = e.linear_module(&z, &last.pp("layer"), Bias::No);
    let z = e.op("Relu", &[&z], vec![]);
    let z = e.layer_norm(&z, &root.pp("final_ln"), 1e-5);
    let pi = e.select(&z, 1, dm.n - 1);
    let aux = e.select(&z, 1, dm.nv - 1);
    let pi_head = root.pp("pi_head");
    let logp = |e: &mut Emitter, head: &str| {
        let l = e.linear_module(&pi, &pi_head.pp(head).pp("linear_layer"), Bias::Yes);
        e.op("LogSoftmax", &[&l], vec![AttributeProto::int("axis", -1)])
    };
    let bl = logp(e, "buttons");
    let cl = logp(e, "camera");
    let v = e.linear_module(&pi, &root.pp("value_head").pp("linear"), Bias::Yes);
    let v = e.reshape(&v, &[1]);
    let av = e.linear_module(&aux, &root.pp("aux_vis_head"), Bias::Yes);
    e.output(
        &bl,
        "buttons_logp",
        DataType::Float,
        &[1, BUTTON_CLASSES as i64],
    );
    e.output(
        &cl,
        "camera_logp",
        DataType::Float,
        &[1, CAMERA_CLASSES as i64],
    );
    e.output(&v, "vpred", DataType::Float, &[1]);
    e.output(&av, "aux_vis", DataType::Float, &[1, AUX_VIS_DIM as i64]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three graphs together reference every checkpoint key the forward pass reads, under
    /// its checkpoint name, in every precision; only the training-time tensors stay out.
    #[test]
    fn graphs_reference_exactly_the_inference_keys() {
        let cfg = ModelConfig::preset("rocket2-cpu-small").unwrap();
        let weights = Weights::r2fix(&cfg);
        let not_at_inference = [
            "dropout_embedding",
            "value_head.normalizer.running_mean",
            "value_head.normalizer.running_mean_sq",
            "value_head.normalizer.debiasing_term",
        ];
        let want: Vec<String> = cfg
            .state_dict_spec()
            .into_iter()
            .map(|(k, _)| k)
            .filter(|k| !not_at_inference.contains(&k.as_str()))
            .collect();
        let mut want = want;
        want.sort();
        for p in [Precision::F32, Precision::F16, Precision::Int8] {
            let mut got: Vec<String> = [vision_graph, goal_graph, step_graph]
                .iter()
                .flat_map(|build| {
                    let (model, keys) = build(&cfg, &weights, p);
                    let names: std::collections::HashSet<String> = model
                        .graph
                        .unwrap()
                        .initializer
                        .into_iter()
                        .map(|t| t.name)
                        .collect();
                    for k in &keys {
                        assert!(names.contains(k), "{p:?}: key {k} is not an initializer");
                    }
                    keys
                })
                .collect();
            got.sort();
            got.dedup();
            assert_eq!(got, want, "{p:?}");
        }
    }
}
