//! A/B timing of two exported model directories on a noisy machine:
//! `cargo run --release -p runtime --example step_ab -- DIR_A DIR_B [ROUNDS] [THREADS]`.
//!
//! Both models are loaded in one process and fed the same frames; each round runs 5 ticks
//! (vision + step) of A, then 5 of B, so both see the same background load. Prints, per
//! model, the fastest and the median vision and step times in ms (the fastest is the least
//! disturbed) and the greedy-action agreement of B with A over every tick, as
//! `step_ab model=A|B vision_best_ms=… vision_median_ms=… step_best_ms=… step_median_ms=…`.
use export::vpt;
use runtime::policy::EdgeModel;
use std::path::PathBuf;
use std::time::Instant;

#[path = "../benches/common/frame.rs"]
mod frame;
use frame::frame;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(a), Some(b)) = (args.first(), args.get(1)) else {
        eprintln!("usage: step_ab DIR_A DIR_B [ROUNDS] [THREADS]");
        std::process::exit(2);
    };
    let rounds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(12);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2);
    let models: Vec<EdgeModel> = [a, b]
        .iter()
        .map(|d| EdgeModel::load(&PathBuf::from(d), threads).unwrap_or_else(|e| panic!("{d}: {e}")))
        .collect();
    let cfg = &models[0].cfg;
    let s = cfg.image_size();
    let goal = frame(s * s * 3, 999_999);
    let mask: Vec<u8> = (0..s * s)
        .map(|i| u8::from((i % s) > s / 3 && (i % s) < s / 2 && (i / s) > s / 3))
        .collect();
    let mut states: Vec<_> = models
        .iter()
        .map(|m| {
            let mut st = m.new_state().unwrap();
            m.begin_episode(&mut st, &goal, &mask, 6).unwrap();
            st
        })
        .collect();
    let mut times = [[Vec::new(), Vec::new()], [Vec::new(), Vec::new()]];
    let mut actions: [Vec<vpt::AgentAction>; 2] = [Vec::new(), Vec::new()];
    for round in 0..rounds {
        for k in 0..2 {
            for i in 0..5 {
                let t = round * 5 + i;
                let f = frame(s * s * 3, t);
                let t0 = Instant::now();
                models[k].vision(&mut states[k], &f).unwrap();
                let t1 = Instant::now();
                let out = models[k].step(&mut states[k]).unwrap();
                let t2 = Instant::now();
                let act = vpt::greedy(out.buttons_logp, out.camera_logp);
                // Both models see the same previous action (A's), so B's inputs equal A's.
                let prev = if k == 0 {
                    act
                } else {
                    actions[0][actions[1].len()]
                };
                actions[k].push(act);
                let env = vpt::agent_to_env(&prev);
                states[k].set_prev_action(&env.binary_values(), env.camera);
                if round > 0 {
                    times[k][0].push((t1 - t0).as_secs_f64() * 1e3);
                    times[k][1].push((t2 - t1).as_secs_f64() * 1e3);
                }
            }
        }
    }
    let stat = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 2])
    };
    for (k, name) in ["A", "B"].iter().enumerate() {
        let (vb, vm) = stat(&mut times[k][0]);
        let (sb, sm) = stat(&mut times[k][1]);
        println!(
            "step_ab model={name} dir={} vision_best_ms={vb:.1} vision_median_ms={vm:.1} step_best_ms={sb:.1} step_median_ms={sm:.1}",
            [a, b][k]
        );
    }
    let same = actions[0]
        .iter()
        .zip(&actions[1])
        .filter(|(x, y)| x == y)
        .count();
    println!("step_ab greedy_agreement={same}/{}", actions[0].len());
}
