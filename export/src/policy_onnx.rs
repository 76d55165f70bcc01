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

use crate::graph::{Emitter, Precision, Weights};
use crate::model_config::{
    ModelConfig, VitConfig, AUX_VIS_DIM, BUTTON_CLASSES, CAMERA_CLASSES, PREV_ACTION_MODULES,
    REL_BIAS_BASIS,
};
use crate::onnx::{self, AttributeProto, DataType, GraphBuilder, ModelProto, OperatorSetIdProto};

/// ImageNet mean/std of the view backbone's input (timm's data config of
/// `vit_base_patch16_224.dino`); the one definition (the tch model and the manifest use it).
pub const RGB_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
pub const RGB_STD: [f32; 3] = [0.229, 0.224, 0.225];

fn finish(e: Emitter, name: &str) -> ModelProto {
    let ms = e.uses_ms_domain;
    let mut graph = GraphBuilder::new(name).build();
    graph.node = e.nodes;
    graph.initializer = e.initializers;
    graph.input = e.inputs;
    graph.output = e.outputs;
    let mut m = onnx::model(graph, onnx::DEFAULT_OPSET);
    if ms {
        m.opset_import.push(OperatorSetIdProto {
            domain: "com.microsoft".into(),
            version: 1,
        });
    }
    m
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

/// timm ViT, features_only, last block, cls dropped: NCHW → (1, N, D).
fn vit(e: &mut Emitter, x: &str, root: &str, c: &VitConfig, num_patches: usize) -> String {
    let p = c.patch_size as i64;
    let d = c.embed_dim as i64;
    let n = num_patches as i64;
    let w = e.weight(&format!("{root}.patch_embed.proj.weight"));
    let b = e.weight(&format!("{root}.patch_embed.proj.bias"));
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
    let cls = e.weight(&format!("{root}.cls_token"));
    let pos = e.weight(&format!("{root}.pos_embed"));
    let h = e.concat(&[&cls, &t], 1);
    let mut h = e.op("Add", &[&h, &pos], vec![]);
    for i in 0..c.depth {
        let k = format!("{root}.blocks.{i}");
        let y = e.layer_norm(&h, &format!("{k}.norm1"), 1e-6);
        let qkv = e.linear(
            &y,
            &format!("{k}.attn.qkv.weight"),
            Some(&format!("{k}.attn.qkv.bias")),
        );
        let a = e.mhsa_fused(&qkv, n + 1, d, c.num_heads as i64);
        let a = e.linear(
            &a,
            &format!("{k}.attn.proj.weight"),
            Some(&format!("{k}.attn.proj.bias")),
        );
        h = e.op("Add", &[&h, &a], vec![]);
        let y = e.layer_norm(&h, &format!("{k}.norm2"), 1e-6);
        let f = e.linear(
            &y,
            &format!("{k}.mlp.fc1.weight"),
            Some(&format!("{k}.mlp.fc1.bias")),
        );
        let f = e.gelu(&f);
        let f = e.linear(
            &f,
            &format!("{k}.mlp.fc2.weight"),
            Some(&format!("{k}.mlp.fc2.bias")),
        );
        h = e.op("Add", &[&h, &f], vec![]);
    }
    e.slice(&h, 1, 1, n + 1)
}

/// A 1×1 conv without bias (`updim_*`, weight (H, Cin, 1, 1)) on tokens (1, N, Cin).
fn updim(e: &mut Emitter, x: &str, key: &str, weights: &Weights) -> String {
    let (shape, _) = weights.get(key);
    let (out, inp) = (shape[0], shape[1]);
    // The checkpoint layout (H, Cin, 1, 1) is a (H, Cin) linear weight; reshape in the graph.
    let w = e.weight(key);
    let w2 = e.reshape(&w, &[out as i64, inp as i64]);
    let wt = e.transpose(&w2, &[1, 0]);
    e.op("MatMul", &[x, &wt], vec![])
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
        "view_backbone.model",
        &cfg.file.view_backbone,
        cfg.num_patches(),
    );
    let t = updim(&mut e, &f, "updim_obs.weight", weights);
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
        "view_backbone.model",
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
        "mask_backbone.model",
        &cfg.file.mask_backbone,
        cfg.num_patches(),
    );
    let cat = e.concat(&[&g, &mf], 2);
    let t = updim(&mut e, &cat, "updim_cross.weight", weights);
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

/// `step.onnx`.
pub fn step_graph(
    cfg: &ModelConfig,
    weights: &Weights,
    precision: Precision,
) -> (ModelProto, Vec<String>) {
    let mut e = Emitter::new(weights, precision);
    let h = cfg.hiddim() as i64;
    let np = cfg.num_patches() as i64;
    let nv = cfg.num_view_tokens() as i64;
    let n = cfg.tokens_per_step() as i64;
    let maxlen = cfg.maxlen() as i64;
    let heads = cfg.num_heads() as i64;
    let d = h / heads;
    let cols = maxlen + n;

    let obs = e.input("obs_tokens", DataType::Float, &[1, np, h]);
    let cross = e.input("cross_tokens", DataType::Float, &[1, np, h]);
    let obj_id = e.input("obj_id", DataType::Int64, &[1]);
    let (prev_buttons, prev_camera) = if cfg.use_prev_action() {
        (
            Some(e.input(
                "prev_buttons",
                DataType::Int64,
                &[1, PREV_ACTION_MODULES.len() as i64],
            )),
            Some(e.input("prev_camera", DataType::Float, &[1, 2])),
        )
    } else {
        (None, None)
    };
    let mut mem = Vec::new();
    for i in 0..cfg.num_layers() {
        let (ins, _) = memory_names(i);
        let k = e.input(&ins[0], DataType::Float, &[1, maxlen, h]);
        let v = e.input(&ins[1], DataType::Float, &[1, maxlen, h]);
        let m = e.input(&ins[2], DataType::Bool, &[1, maxlen]);
        mem.push((k, v, m));
    }

    // View resampler over [view_cls_tokens | obs | cross].
    let cls = e.weight("view_cls_tokens");
    let mut x = e.concat(&[&cls, &obs, &cross], 1);
    let l = nv + 2 * np;
    for i in 0..cfg.num_layers() {
        let k = format!("view_resampler.layers.{i}");
        let qkv = e.linear(
            &x,
            &format!("{k}.self_attn.in_proj_weight"),
            Some(&format!("{k}.self_attn.in_proj_bias")),
        );
        let a = e.mhsa_fused(&qkv, l, h, heads);
        let a = e.linear(
            &a,
            &format!("{k}.self_attn.out_proj.weight"),
            Some(&format!("{k}.self_attn.out_proj.bias")),
        );
        let r = e.op("Add", &[&x, &a], vec![]);
        x = e.layer_norm(&r, &format!("{k}.norm1"), 1e-5);
        let f = e.linear(
            &x,
            &format!("{k}.linear1.weight"),
            Some(&format!("{k}.linear1.bias")),
        );
        let f = e.op("Relu", &[&f], vec![]);
        let f = e.linear(
            &f,
            &format!("{k}.linear2.weight"),
            Some(&format!("{k}.linear2.bias")),
        );
        let r = e.op("Add", &[&x, &f], vec![]);
        x = e.layer_norm(&r, &format!("{k}.norm2"), 1e-5);
    }
    let view = e.slice(&x, 1, 0, nv);

    // Step tokens: [v0 .. v(nv-1), interaction[obj_id + 1], prev action].
    let one = e.const_i64("one_i64", &[], &[1]);
    let row = e.op("Add", &[&obj_id, &one], vec![]);
    let table = e.weight("interaction.weight");
    let cond = e.op(
        "Gather",
        &[&table, &row],
        vec![AttributeProto::int("axis", 0)],
    ); // (1, H)
    let cond = e.reshape(&cond, &[1, 1, h]);
    let mut parts = vec![view, cond];
    if let (Some(pb), Some(pc)) = (&prev_buttons, &prev_camera) {
        let mut act = e.linear(
            pc,
            "action_embedding_layer.camera_layer.weight",
            Some("action_embedding_layer.camera_layer.bias"),
        );
        for (k, name) in PREV_ACTION_MODULES.iter().enumerate() {
            let b = e.select(pb, 1, k as i64); // (1,)
            let t = e.weight(&format!(
                "action_embedding_layer.binary_layers.act_{name}.weight"
            ));
            let emb = e.op("Gather", &[&t, &b], vec![AttributeProto::int("axis", 0)]);
            act = e.op("Add", &[&act, &emb], vec![]);
        }
        parts.push(e.reshape(&act, &[1, 1, h]));
    }
    let refs: Vec<&str> = parts.iter().map(String::as_str).collect();
    let mut x = e.concat(&refs, 1); // (1, n, H)

    // Constants shared by all blocks: distance index and band for queries 0..n, columns 0..cols.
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
    let heads_shape = e.const_i64("rel_index_shape", &[4], &[1, heads, n, cols]);
    let index = e.op("Expand", &[&index, &heads_shape], vec![]);
    let band = e.const_bool("band", &[1, 1, n, cols], &band);
    let ones = e.const_bool("chunk_valid", &[1, n], &vec![true; n as usize]);
    let zero = e.const_f32("zero", &[], &[0.0]);
    let neg = e.const_f32("neg_1e9", &[], &[-1e9]);
    let inv_d = e.const_f32("inv_d", &[], &[1.0 / d as f32]);
    let mut new_mem = Vec::new();

    for (i, (mk, mv, mm)) in mem.iter().enumerate() {
        let k = format!("recurrent.blocks.{i}");
        let o = format!("{k}.r.orc_block");
        let y = e.layer_norm(&x, &format!("{k}.pre_r_ln"), 1e-5);
        let q = e.linear(
            &y,
            &format!("{o}.q_layer.weight"),
            Some(&format!("{o}.q_layer.bias")),
        );
        let kk = e.linear(&y, &format!("{o}.k_layer.weight"), None);
        let vv = e.linear(&y, &format!("{o}.v_layer.weight"), None);
        let r = e.linear(
            &y,
            &format!("{o}.r_layer.weight"),
            Some(&format!("{o}.r_layer.bias")),
        );
        let kc = e.concat(&[mk, &kk], 1);
        let vc = e.concat(&[mv, &vv], 1);
        let valid = e.concat(&[mm, &ones], 1);
        let qh = e.reshape(&q, &[1, n, heads, d]);
        let qh = e.transpose(&qh, &[0, 2, 1, 3]);
        let kh = e.reshape(&kc, &[1, cols, heads, d]);
        let kh = e.transpose(&kh, &[0, 2, 3, 1]);
        let vh = e.reshape(&vc, &[1, cols, heads, d]);
        let vh = e.transpose(&vh, &[0, 2, 1, 3]);
        let logits = e.op("MatMul", &[&qh, &kh], vec![]);
        let logits = e.op("Mul", &[&logits, &inv_d], vec![]); // 1/d, not 1/sqrt(d)
        let rh = e.reshape(&r, &[1, n, heads, REL_BIAS_BASIS as i64]);
        let rh = e.transpose(&rh, &[0, 2, 1, 3]);
        let b_nd = e.weight(&format!("{o}.b_nd"));
        let rb = e.op("MatMul", &[&rh, &b_nd], vec![]); // (1, heads, n, maxlen) by distance
        let bias = e.op(
            "GatherElements",
            &[&rb, &index],
            vec![AttributeProto::int("axis", 3)],
        );
        let vu = e.reshape(&valid, &[1, 1, 1, cols]);
        let allowed = e.op("And", &[&band, &vu], vec![]);
        let penalty = e.op("Where", &[&allowed, &zero, &neg], vec![]);
        let s = e.op("Add", &[&logits, &bias], vec![]);
        let s = e.op("Add", &[&s, &penalty], vec![]);
        let attn = e.op("Softmax", &[&s], vec![AttributeProto::int("axis", -1)]);
        let a = e.op("MatMul", &[&attn, &vh], vec![]);
        let a = e.transpose(&a, &[0, 2, 1, 3]);
        let a = e.reshape(&a, &[1, n, h]);
        let a = e.linear(
            &a,
            &format!("{o}.proj_layer.weight"),
            Some(&format!("{o}.proj_layer.bias")),
        );
        let z = e.op("Add", &[&y, &a], vec![]); // residual on the normalized input (reference)
        let m = e.layer_norm(&z, &format!("{k}.mlp0.norm"), 1e-5);
        let m = e.linear(&m, &format!("{k}.mlp0.layer.weight"), None);
        let m = e.op("Relu", &[&m], vec![]);
        let m = e.linear(
            &m,
            &format!("{k}.mlp1.layer.weight"),
            Some(&format!("{k}.mlp1.layer.bias")),
        );
        x = e.op("Add", &[&z, &m], vec![]);
        let nk = e.slice(&kc, 1, n, cols);
        let nvv = e.slice(&vc, 1, n, cols);
        let nm = e.slice(&valid, 1, n, cols);
        new_mem.push((nk, nvv, nm));
    }

    // Heads.
    let z = e.op("Relu", &[&x], vec![]);
    let z = e.layer_norm(&z, "lastlayer.norm", 1e-5);
    let z = e.linear(&z, "lastlayer.layer.weight", None);
    let z = e.op("Relu", &[&z], vec![]);
    let z = e.layer_norm(&z, "final_ln", 1e-5);
    let pi = e.select(&z, 1, n - 1);
    let aux = e.select(&z, 1, nv - 1);
    let bl = e.linear(
        &pi,
        "pi_head.buttons.linear_layer.weight",
        Some("pi_head.buttons.linear_layer.bias"),
    );
    let bl = e.op("LogSoftmax", &[&bl], vec![AttributeProto::int("axis", -1)]);
    let cl = e.linear(
        &pi,
        "pi_head.camera.linear_layer.weight",
        Some("pi_head.camera.linear_layer.bias"),
    );
    let cl = e.op("LogSoftmax", &[&cl], vec![AttributeProto::int("axis", -1)]);
    let v = e.linear(
        &pi,
        "value_head.linear.weight",
        Some("value_head.linear.bias"),
    );
    let v = e.reshape(&v, &[1]);
    let av = e.linear(&aux, "aux_vis_head.weight", Some("aux_vis_head.bias"));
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
