//! Greedy-action agreement of one exported model with another on real frames (issue 14's
//! quality gate): `cargo run --release -p runtime --example agreement -- DIR_REF DIR_TEST [STEPS]`
//! (default 200: half a walk through a generated world, half a drive through the car's room;
//! `benches/common/real_frames.rs`). Teacher-forced: both see the same frames, goal and
//! previous action (the reference's greedy one) and keep their own memory. Prints
//! `agreement steps=… buttons=… camera=… both=… both_pct=… logp_max_abs=… logp_mean_abs=…
//! ref_median_margin=… fragile_steps=…` (fragile: steps whose reference top-2 margin is below
//! the largest log-probability error of that step).
use runtime::policy::EdgeModel;
use std::path::PathBuf;

#[path = "../benches/common/agreement.rs"]
mod agreement;
#[path = "../benches/common/real_frames.rs"]
mod real_frames;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(a), Some(b)) = (args.first(), args.get(1)) else {
        eprintln!("usage: agreement DIR_REF DIR_TEST [STEPS]");
        std::process::exit(2);
    };
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let load =
        |d: &String| EdgeModel::load(&PathBuf::from(d), 2).unwrap_or_else(|e| panic!("{d}: {e}"));
    let (r, t) = (load(a), load(b));
    let clips = real_frames::gate_clips(r.cfg.image_size(), steps);
    let g = agreement::compare(&r, &t, &clips);
    println!("agreement ref={a} test={b} {}", g.fields());
}
