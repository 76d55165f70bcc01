//! Task synthesis rate on one core, goal render and mask at 640×360 included:
//! `cargo bench -p rocket-tasks --bench synth_rate [-- COUNT]`. Prints
//! `synth_rate tasks=… seconds=… tasks_per_s_per_core=…` and the rejection counts.
use rocket_tasks::{synthesize, SynthConfig};
use std::time::Instant;

fn main() {
    let count: u64 = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let mut config = SynthConfig {
        seed: 7,
        ..SynthConfig::default()
    };
    if let Some(n) = std::env::var("TPS").ok().and_then(|v| v.parse().ok()) {
        config.tasks_per_site = n;
    }
    let t = Instant::now();
    let (tasks, rej) = synthesize(&config, count, 1, &()).expect("synthesis");
    let dt = t.elapsed().as_secs_f64();
    println!(
        "synth_rate tasks={} seconds={dt:.2} tasks_per_s_per_core={:.0}",
        tasks.len(),
        tasks.len() as f64 / dt
    );
    println!("rejections: {:?} (total {})", rej, rej.total());
}
