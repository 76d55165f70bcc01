//! Where a tick's time goes, per ONNX operator type (issue 14's "measure first"):
//! `cargo run --release -p runtime --example ort_profile -- MODEL_DIR [TICKS] [THREADS] [OUT_PREFIX]`
//! (defaults 20 ticks, 2 threads, `target/ort-profile/trace`).
//!
//! Loads the exported model with ONNX Runtime's profiler on, runs TICKS ticks (vision + step)
//! on real frames (a generated world, `benches/common/real_frames.rs`) after 3 unprofiled
//! warm-up ticks are discarded from the totals, then reads the Chrome traces ORT wrote and
//! sums each graph's node kernel times by operator type. Prints
//! `ort_profile graph=… op=… ms_per_tick=… share=… nodes=…` lines, largest first, and per graph
//! `ort_profile graph=… kernel_ms_per_tick=… wall_ms_per_tick=…` (wall: the measured run).
use runtime::policy::{EdgeModel, Provider};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[path = "../benches/common/real_frames.rs"]
#[allow(dead_code)] // the room clip
mod real_frames;

/// (op type → (total µs, node names seen)) over events after `skip_runs` model runs.
fn summarize(trace: &std::path::Path, skip_runs: usize) -> BTreeMap<String, (f64, usize)> {
    let text =
        std::fs::read_to_string(trace).unwrap_or_else(|e| panic!("{}: {e}", trace.display()));
    let events: Vec<serde_json::Value> = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{}: not a JSON array of trace events: {e}", trace.display()));
    // Runs are delimited by "model_run" events (cat Session); count them to skip warm-ups.
    let mut runs_seen = 0usize;
    let mut by_op: BTreeMap<String, (f64, std::collections::BTreeSet<String>)> = BTreeMap::new();
    for ev in &events {
        let cat = ev["cat"].as_str().unwrap_or("");
        let name = ev["name"].as_str().unwrap_or("");
        if cat == "Session" && name == "model_run" {
            runs_seen += 1;
            continue;
        }
        // Node events of run k come before its model_run event (it closes the run).
        if cat != "Node" || !name.ends_with("_kernel_time") || runs_seen < skip_runs {
            continue;
        }
        let op = ev["args"]["op_name"].as_str().unwrap_or("?").to_string();
        let dur = ev["dur"].as_f64().unwrap_or(0.0);
        let e = by_op.entry(op).or_default();
        e.0 += dur;
        e.1.insert(name.to_string());
    }
    by_op
        .into_iter()
        .map(|(k, (us, names))| (k, (us, names.len())))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first().map(PathBuf::from) else {
        eprintln!("usage: ort_profile MODEL_DIR [TICKS] [THREADS] [OUT_PREFIX]");
        std::process::exit(2);
    };
    let ticks: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let prefix = args
        .get(3)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/ort-profile/trace"));
    if let Some(parent) = prefix.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    let mut model = EdgeModel::load_with(&dir, threads, Provider::Cpu, Some(&prefix))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let s = model.cfg.image_size();
    let warm = 3;
    let clip = real_frames::sim_clip(s, ticks + warm, 3);
    let mut st = model.new_state().unwrap();
    model
        .begin_episode(&mut st, &clip.goal, &clip.mask, clip.obj_id)
        .unwrap();
    let (mut wall_v, mut wall_s) = (0.0, 0.0);
    for (t, f) in clip.frames.iter().enumerate() {
        let t0 = Instant::now();
        model.vision(&mut st, f).unwrap();
        let t1 = Instant::now();
        model.step(&mut st).unwrap();
        if t >= warm {
            wall_v += (t1 - t0).as_secs_f64();
            wall_s += t1.elapsed().as_secs_f64();
        }
    }
    let traces = model.end_profiling().unwrap();
    for (graph, path) in traces {
        // The goal graph ran once (begin_episode) and is not per tick.
        let (skip, wall) = match graph {
            "vision" => (warm, wall_v),
            "step" => (warm, wall_s),
            _ => continue,
        };
        let by_op = summarize(&path, skip);
        let total: f64 = by_op.values().map(|v| v.0).sum();
        let mut rows: Vec<_> = by_op.into_iter().collect();
        rows.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
        for (op, (us, nodes)) in rows {
            println!(
                "ort_profile graph={graph} op={op} ms_per_tick={:.2} share={:.1}% nodes={nodes}",
                us / 1e3 / ticks as f64,
                100.0 * us / total.max(1e-9)
            );
        }
        println!(
            "ort_profile graph={graph} kernel_ms_per_tick={:.1} wall_ms_per_tick={:.1} trace={}",
            total / 1e3 / ticks as f64,
            wall * 1e3 / ticks as f64,
            path.display()
        );
    }
}
