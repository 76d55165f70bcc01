//! Renderer A/B timing that survives a noisy machine: `cargo run -p voxel-sim --release
//! --example render_min [-- ENVS PASSES]`. Walks ENVS envs (default 8) for 100 steps at level
//! views (the `pixel_vec_rate` walk), keeps each env's poses, then renders all ENVS × 100
//! views at 224×224 (RGB + ids) round-robin on one thread, PASSES times (default 9), and
//! prints the fastest and the median pass in ms per frame. The fastest pass is the least
//! disturbed by other load, so compare builds by it, alternating the two binaries.
use std::time::Instant;
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::{Action, Env, EnvConfig};

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>());
    let envs = args.next().and_then(Result::ok).unwrap_or(8);
    let passes = args.next().and_then(Result::ok).unwrap_or(9);
    let config = EnvConfig {
        mobs: 12,
        ..EnvConfig::default()
    };
    let mut scenes = Vec::new();
    for k in 0..envs {
        let mut env = Env::new(k as u64, config);
        let mut views = Vec::new();
        for i in 0..100 {
            env.step(&Action {
                forward: true,
                jump: (i + k) % 9 == 0,
                camera: [0.0, if (i / 30 + k) % 2 == 0 { 3.0 } else { -3.0 }],
                ..Action::noop()
            });
            views.push(View::of_body(&env.player.body));
        }
        let r = Renderer::new(Camera::minerl(224, 224));
        scenes.push((env, views, r));
    }
    let (mut rgb, mut ids) = (vec![0u8; 3 * 224 * 224], vec![0u32; 224 * 224]);
    let mut times = Vec::new();
    for pass in 0..=passes {
        let t = Instant::now();
        for i in 0..100 {
            for (env, views, r) in scenes.iter_mut() {
                r.render(&env.world, &views[i], &env.mobs, &mut rgb, &mut ids);
            }
        }
        // Pass 0 builds the meshes and warms the caches.
        if pass > 0 {
            times.push(t.elapsed().as_secs_f64() * 1e3 / (100 * envs) as f64);
        }
    }
    times.sort_by(f64::total_cmp);
    if std::env::var("IDS_ONLY").is_ok() {
        let mut best = f64::INFINITY;
        for _ in 0..passes {
            let t = Instant::now();
            for i in 0..100 {
                for (env, views, r) in scenes.iter_mut() {
                    r.render_ids(&env.world, &views[i], &env.mobs, &[], &mut ids);
                }
            }
            best = best.min(t.elapsed().as_secs_f64() * 1e3 / (100 * envs) as f64);
        }
        println!("render_ids best_ms={best:.4}");
    }
    println!(
        "render_min envs={envs} passes={passes} best_ms={:.4} median_ms={:.4}",
        times[0],
        times[times.len() / 2]
    );
}
