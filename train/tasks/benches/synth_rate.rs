//! Task synthesis rate on one core — the goal view's id buffer and mask at 640×360 included —
//! then the cost of rendering goal images on demand from the records (RGB + mask, tasks in id
//! order so a site's meshes stay warm): `cargo bench -p rocket-tasks --bench synth_rate [-- COUNT]`.
//! Prints `synth_rate tasks=… seconds=… tasks_per_s_per_core=…`, the rejection counts, and
//! `goal_render size=WxH ms_per_task=…`.
use rocket_tasks::{synthesize, GoalRenderer, SynthConfig};
use std::time::Instant;

fn main() {
    let count: u64 = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let config = SynthConfig {
        seed: 7,
        ..SynthConfig::default()
    };
    let t = Instant::now();
    let (tasks, rej) = synthesize(&config, count, 1, &()).expect("synthesis");
    let dt = t.elapsed().as_secs_f64();
    println!(
        "synth_rate tasks={} seconds={dt:.2} tasks_per_s_per_core={:.0}",
        tasks.len(),
        tasks.len() as f64 / dt
    );
    println!("rejections: {:?} (total {})", rej, rej.total());
    for (w, h) in [(640, 360), (224, 224)] {
        let mut r = GoalRenderer::new();
        let n = tasks.len().min(500);
        let t = Instant::now();
        for task in &tasks[..n] {
            let g = r.goal(task, w, h).expect("goal");
            assert!(g.stats.is_some() || (w, h) != (640, 360));
        }
        println!(
            "goal_render size={w}x{h} ms_per_task={:.2}",
            t.elapsed().as_secs_f64() * 1e3 / n as f64
        );
    }
}
