//! Envs that return pixels: the observation is the render of the state, ids only on request,
//! and the threaded vector env gives the same frames as stepping each env alone.

use voxel_sim::pixel_env::{ObsConfig, PixelEnv, PixelVecEnv};
use voxel_sim::render::{Camera, Renderer, View};
use voxel_sim::{Action, EnvConfig};

fn config() -> EnvConfig {
    EnvConfig {
        mobs: 6,
        ..EnvConfig::default()
    }
}

fn walk(i: usize) -> Action {
    Action {
        forward: true,
        jump: i % 7 == 0,
        camera: [0.0, if i % 20 < 10 { 4.0 } else { -3.0 }],
        ..Action::noop()
    }
}

#[test]
fn the_observation_is_the_render_of_the_state() {
    let obs = ObsConfig {
        width: 64,
        height: 48,
        ids: true,
    };
    let mut e = PixelEnv::new(5, config(), obs);
    let mut r = Renderer::new(Camera::minerl(64, 48));
    let (mut rgb, mut ids) = (vec![0u8; 64 * 48 * 3], vec![0u32; 64 * 48]);
    let mut frames = std::collections::BTreeSet::new();
    for i in 0..30 {
        let (o, res) = e.step(&walk(i));
        assert!(!res.terminated);
        assert_eq!((o.width, o.height, o.rgb.len()), (64, 48, 64 * 48 * 3));
        let (o_rgb, o_ids) = (o.rgb.to_vec(), o.ids.expect("ids asked for").to_vec());
        r.render(
            &e.env.world,
            &View::of_body(&e.env.player.body),
            &e.env.mobs,
            &mut rgb,
            &mut ids,
        );
        assert_eq!(o_rgb, rgb, "step {i}");
        assert_eq!(o_ids, ids, "step {i}");
        frames.insert(o_rgb);
    }
    assert!(frames.len() > 20, "walking and turning changes the view");
    let (o, info) = e.reset();
    assert_eq!(info.step, 0);
    assert!(o.ids.is_some());

    let no_ids = PixelEnv::new(5, config(), ObsConfig::default());
    assert_eq!(no_ids.obs().ids, None);
    assert_eq!(no_ids.obs().rgb.len(), 224 * 224 * 3);
}

#[test]
fn the_vector_env_matches_single_envs_and_batches_in_order() {
    let obs = ObsConfig {
        width: 48,
        height: 32,
        ids: false,
    };
    let seeds = [1, 2, 3, 4, 5];
    let mut v = PixelVecEnv::new(&seeds, config(), obs, 2);
    let mut single: Vec<PixelEnv> = seeds
        .iter()
        .map(|&s| PixelEnv::new(s, config(), obs))
        .collect();
    for i in 0..25 {
        let acts: Vec<Action> = (0..seeds.len()).map(|k| walk(i + 3 * k)).collect();
        let res = v.step(&acts);
        assert_eq!(res.len(), seeds.len());
        for (k, e) in single.iter_mut().enumerate() {
            let (o, r) = e.step(&acts[k]);
            assert_eq!(r, res[k], "env {k} step {i}");
            assert_eq!(o.rgb, v.obs(k).rgb, "env {k} step {i}");
        }
    }
    let frame = 48 * 32 * 3;
    let mut batch = vec![0u8; frame * seeds.len()];
    v.batch_rgb(&mut batch);
    for (k, chunk) in batch.chunks_exact(frame).enumerate() {
        assert_eq!(chunk, v.obs(k).rgb, "batch slot {k}");
    }
    assert_ne!(
        &batch[..frame],
        &batch[frame..2 * frame],
        "different seeds, different views"
    );
    assert_eq!(v.reset_one(2).step, 0);
}

#[test]
fn reset_seed_gives_a_different_episode_and_the_same_seed_the_same_one() {
    let mut e = PixelEnv::new(1, config(), ObsConfig::default());
    let first = e.obs().rgb.to_vec();
    let (o, info) = e.reset_seed(2);
    assert_eq!(info.step, 0);
    assert_ne!(o.rgb, &first[..], "another world");
    let (o, _) = e.reset_seed(1);
    assert_eq!(o.rgb, &first[..], "back to the first episode");
    assert_eq!(e.env.seed, 1);
}
