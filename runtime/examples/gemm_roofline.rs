//! What ONNX Runtime's kernels can do on this CPU at the shapes of a `rocket2-1x` tick, and so
//! the fastest tick they allow (issue 14):
//! `cargo run --release -p runtime --example gemm_roofline -- [PRESET] [THREADS] [REPS]`
//! (defaults `rocket2-1x 2 20`).
//!
//! For each distinct linear layer shape of the tick (the view ViT's qkv/proj/fc1/fc2 on its
//! 197 tokens, the resampler's in_proj/out_proj/FFN on its 401 rows, the recurrent blocks'
//! layers on the step's tokens), a one-node graph is timed twice: as the int8 exports emit it
//! (`com.microsoft.DynamicQuantizeMatMul`, per-channel int8 weights, the activation quantized
//! per call, exactly `Emitter::linear`) and as the f32 exports do (`MatMul` by a constant
//! weight). Each graph runs REPS times after a warm-up; the fastest run counts (the least
//! disturbed on a shared VM). The attention products (QKᵀ and AV, f32 in every export) are timed
//! as a batched `MatMul` at QKᵀ's head shape; AV has the same MACs in another order and is
//! counted at that rate.
//!
//! Prints one `gemm_roofline shape=… int8_gmacs=… f32_gmacs=…` line per shape and a summary
//! `gemm_roofline preset=… threads=… macs_g=… int8_floor_ms=… f32_floor_ms=…`: the tick's MACs
//! (every linear and attention product, counted from the config) divided by the measured rate
//! of its own shape. Everything else a tick does (layer norms, softmax, GELU, copies) is left
//! out, so the floor is below any real tick: a target under it cannot be met by scheduling or
//! graph fusion, only by fewer MACs or faster kernels.
use export::graph::{Emitter, Precision, Weights};
use export::model_config::ModelConfig;
use export::onnx::{DataType, Message};
use ort::value::Tensor;
use std::collections::BTreeMap;
use std::time::Instant;

/// One GEMM shape of the tick: `count` products of (m × k) by (k × n) per tick.
struct Shape {
    what: &'static str,
    m: usize,
    k: usize,
    n: usize,
    count: usize,
    /// Batched heads (attention): `count` is per head group of `heads`.
    heads: usize,
}

impl Shape {
    fn macs(&self) -> f64 {
        (self.m * self.k * self.n * self.heads * self.count) as f64
    }
}

/// Deterministic values in [-1, 1) (xorshift), so runs are repeatable.
fn values(len: usize, seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        })
        .collect()
}

fn encode(e: Emitter, name: &str) -> Vec<u8> {
    e.into_model(name).encode_to_vec()
}

/// `Y = X · Wᵀ` as the exporter emits a linear layer at `precision`.
fn linear_graph(s: &Shape, precision: Precision) -> Vec<u8> {
    let mut w = BTreeMap::new();
    // A PyTorch weight (out, in), scaled like a trained layer's (±1/√in).
    let scale = 1.0 / (s.k as f32).sqrt();
    let data = values(s.n * s.k, 7)
        .into_iter()
        .map(|v| v * scale)
        .collect();
    w.insert("w".to_string(), (vec![s.n, s.k], data));
    let weights = Weights { tensors: w };
    let mut e = Emitter::new(&weights, precision);
    let x = e.input("x", DataType::Float, &[1, s.m as i64, s.k as i64]);
    let y = e.linear(&x, "w", None);
    e.output(&y, "y", DataType::Float, &[1, s.m as i64, s.n as i64]);
    encode(e, "linear")
}

/// `Y = A · B` over `heads` batched heads, both inputs at run time (attention's products).
fn batched_graph(s: &Shape) -> Vec<u8> {
    let weights = Weights {
        tensors: BTreeMap::new(),
    };
    let mut e = Emitter::new(&weights, Precision::F32);
    let h = s.heads as i64;
    let a = e.input("a", DataType::Float, &[1, h, s.m as i64, s.k as i64]);
    let b = e.input("b", DataType::Float, &[1, h, s.k as i64, s.n as i64]);
    let y = e.op("MatMul", &[&a, &b], vec![]);
    e.output(&y, "y", DataType::Float, &[1, h, s.m as i64, s.n as i64]);
    encode(e, "batched")
}

/// Fastest of `reps` runs (after two warm-ups), in seconds.
fn time_graph(model: &[u8], inputs: &[(&str, Vec<usize>)], reps: usize) -> f64 {
    let mut session = runtime::session_from_memory(model).unwrap_or_else(|e| panic!("{e}"));
    let data: Vec<Vec<f32>> = inputs
        .iter()
        .enumerate()
        .map(|(i, (_, dims))| values(dims.iter().product(), 100 + i as u64))
        .collect();
    let mut best = f64::INFINITY;
    for r in 0..reps + 2 {
        // The inputs are built outside the timed call (the runtime binds them once).
        let feed: Vec<(String, ort::value::DynValue)> = inputs
            .iter()
            .zip(&data)
            .map(|((name, dims), d)| {
                let t = Tensor::from_array((dims.clone(), d.clone())).unwrap();
                (name.to_string(), t.into_dyn())
            })
            .collect();
        let t0 = Instant::now();
        let out = session.run(feed).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        drop(out);
        if r >= 2 {
            best = best.min(dt);
        }
    }
    best
}

/// The tick's GEMMs, counted from the config (see `export::policy_onnx`).
fn tick_shapes(cfg: &ModelConfig) -> Vec<Shape> {
    let v = &cfg.file.view_backbone;
    let t = cfg.num_patches() + 1; // the ViT's tokens, cls included
    let (d, f) = (v.embed_dim, v.mlp_dim);
    let h = cfg.hiddim();
    let np = cfg.num_patches();
    let nv = cfg.num_view_tokens();
    let rows = nv + 2 * np; // the resampler's rows: view cls, obs and cross tokens
    let layers = cfg.num_layers();
    let ffn = cfg.resampler_ffn();
    let n = cfg.tokens_per_step();
    let heads = cfg.num_heads();
    let hd = cfg.head_dim();
    let klen = cfg.maxlen() + n;
    let lin = |what, m, k, n, count| Shape {
        what,
        m,
        k,
        n,
        count,
        heads: 1,
    };
    let att = |what, m, k, n, count, heads| Shape {
        what,
        m,
        k,
        n,
        count,
        heads,
    };
    let vh = v.num_heads;
    let vd = d / vh;
    vec![
        lin("vit.qkv", t, d, 3 * d, v.depth),
        lin("vit.proj", t, d, d, v.depth),
        lin("vit.fc1", t, d, f, v.depth),
        lin("vit.fc2", t, f, d, v.depth),
        lin("vit.patch_embed", np, 3 * v.patch_size * v.patch_size, d, 1),
        lin("updim_obs", np, d, h, 1),
        // Every layer but the last on all rows; the last computes K/V of every row and the
        // rest on the view rows only (docs/BENCHMARKS.md, 2026-12-21).
        lin("resampler.in_proj", rows, h, 3 * h, layers - 1),
        lin("resampler.kv_last", rows, h, 2 * h, 1),
        lin("resampler.out_proj", rows, h, h, layers - 1),
        lin("resampler.ffn1", rows, h, ffn, layers - 1),
        lin("resampler.ffn2", rows, ffn, h, layers - 1),
        lin("resampler.last_rows", nv, h, 2 * h + 2 * ffn, 1),
        lin("recurrent.q/k/v/r/proj", n, h, 5 * h, layers),
        lin("recurrent.mlp", n, h, 2 * cfg.recurrent_mlp(), layers),
        att("vit.attn", t, vd, t, 2 * v.depth, vh),
        att("resampler.attn", rows, hd, rows, 2 * (layers - 1), heads),
        att("resampler.attn_last", nv, hd, rows, 2, heads),
        att("recurrent.attn", n, hd, klen, 2 * layers, heads),
    ]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.first().map(String::as_str).unwrap_or("rocket2-1x");
    let threads: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2);
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let cfg = ModelConfig::preset(preset).unwrap_or_else(|e| panic!("{e}"));
    runtime::ort_env::set_threads(threads);
    let (mut macs, mut int8_s, mut f32_s, mut attn_s) = (0.0, 0.0, 0.0, 0.0);
    for s in tick_shapes(&cfg) {
        let gm = s.macs() / 1e9;
        macs += gm;
        if s.heads > 1 {
            let inputs = [
                ("a", vec![1, s.heads, s.m, s.k]),
                ("b", vec![1, s.heads, s.k, s.n]),
            ];
            let one = time_graph(&batched_graph(&s), &inputs, reps);
            let rate = (s.m * s.k * s.n * s.heads) as f64 / one / 1e9;
            attn_s += one * s.count as f64;
            println!(
                "gemm_roofline shape={} m={} k={} n={} heads={} per_tick={} macs_g={gm:.3} f32_gmacs={rate:.1}",
                s.what, s.m, s.k, s.n, s.heads, s.count
            );
            continue;
        }
        let inputs = [("x", vec![1, s.m, s.k])];
        let q = time_graph(&linear_graph(&s, Precision::Int8), &inputs, reps);
        let f = time_graph(&linear_graph(&s, Precision::F32), &inputs, reps);
        let one = (s.m * s.k * s.n) as f64 / 1e9;
        int8_s += q * s.count as f64;
        f32_s += f * s.count as f64;
        println!(
            "gemm_roofline shape={} m={} k={} n={} per_tick={} macs_g={gm:.3} int8_gmacs={:.1} f32_gmacs={:.1} int8_ms={:.3} f32_ms={:.3}",
            s.what,
            s.m,
            s.k,
            s.n,
            s.count,
            one / q,
            one / f,
            q * 1e3,
            f * 1e3
        );
    }
    println!(
        "gemm_roofline preset={preset} threads={threads} reps={reps} macs_g={macs:.2} int8_floor_ms={:.1} f32_floor_ms={:.1} attention_ms={:.1}",
        (int8_s + attn_s) * 1e3,
        (f32_s + attn_s) * 1e3,
        attn_s * 1e3
    );
}
