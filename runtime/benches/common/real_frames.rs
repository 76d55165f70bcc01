//! Real frames for accuracy checks of reduced-precision exports (issue 14: "simulator and room
//! frames, not random noise, which flattens the logits"): a walk through a generated voxel
//! world and a drive through the car's mock room, each with a goal view taken from another
//! viewpoint and the target's exact mask from the renderer's instance ids.
use runtime::camera::MockCamera;
use voxel_sim::pixel_env::{ObsConfig, PixelEnv};
use voxel_sim::render::PixelId;
use voxel_sim::{Action, EnvConfig};

/// A fixed sequence of frames and the goal they are conditioned on.
pub struct Clip {
    pub goal: Vec<u8>,
    pub mask: Vec<u8>,
    pub obj_id: i64,
    pub frames: Vec<Vec<u8>>,
}

/// The quality gate's `steps` frames at `s × s`: half a walk through generated world 3
/// ([`sim_clip`]), half a drive through the car's room ([`room_clip`]).
pub fn gate_clips(s: usize, steps: usize) -> [Clip; 2] {
    [sim_clip(s, steps / 2, 3), room_clip(s, steps - steps / 2)]
}

/// `n` frames (`s × s` RGB) of world `seed` (12 mobs): walking, jumping now and then, turning
/// left and right and looking up and down a little. The goal view is the world from the walk's
/// frame 40, masked on whatever entity (else block) covers the most pixels there.
pub fn sim_clip(s: usize, n: usize, seed: u64) -> Clip {
    let cfg = EnvConfig {
        mobs: 12,
        ..EnvConfig::default()
    };
    let obs = ObsConfig {
        width: s,
        height: s,
        ids: true,
    };
    let mut env = PixelEnv::new(seed, cfg, obs);
    let act = |i: usize| Action {
        forward: i % 50 < 35,
        jump: i % 13 == 0,
        camera: [
            if (i / 20) % 2 == 0 { 1.0 } else { -1.0 },
            if (i / 25) % 2 == 0 { 4.0 } else { -4.0 },
        ],
        ..Action::noop()
    };
    let mut frames = Vec::with_capacity(n);
    let mut goal = None;
    for i in 0..n.max(41) {
        let (o, _) = env.step(&act(i));
        if i == 40 {
            goal = Some((o.rgb.to_vec(), largest_target(o.ids.expect("ids on"))));
        }
        if frames.len() < n {
            frames.push(o.rgb.to_vec());
        }
    }
    let (goal, mask) = goal.expect("frame 40 taken");
    Clip {
        goal,
        mask,
        obj_id: 6,
        frames,
    }
}

/// The mask (0/1) of the entity covering the most pixels, else of the largest single block.
fn largest_target(ids: &[u32]) -> Vec<u8> {
    let mut counts = std::collections::HashMap::<u32, (bool, usize)>::new();
    for &id in ids {
        let entity = matches!(PixelId::decode(id), PixelId::Entity(_));
        if id != 0 {
            counts.entry(id).or_insert((entity, 0)).1 += 1;
        }
    }
    let best = counts
        .iter()
        .max_by_key(|(id, (entity, c))| (*entity, *c, **id))
        .map(|(id, _)| *id)
        .unwrap_or(0);
    ids.iter()
        .map(|&id| u8::from(id == best && id != 0))
        .collect()
}

/// `n` frames (`s × s`) of the car's easy room: a slow arc from the start, the camera level,
/// then tilted down. The goal is the demo goal photo (held up, looking down at the ball) with
/// the ball's exact mask, as `configs/demo` has it.
pub fn room_clip(s: usize, n: usize) -> Clip {
    let mut cam = MockCamera::new(s as u32, s as u32);
    let mut goal = Vec::new();
    let mask = cam
        .render_demo_goal(&mut goal)
        .into_iter()
        .map(u8::from)
        .collect();
    let start = cam.room().start();
    let mut frames = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f32 / n as f32;
        let yaw = start.yaw as f32 + 1.2 * (t * std::f32::consts::TAU).sin();
        let r = 1.5 * t;
        cam.set_pose(
            start.x as f32 + r * yaw.cos(),
            start.y as f32 + r * yaw.sin(),
            yaw,
            if i % 40 < 30 { 0.0 } else { -0.3 },
        );
        let mut rgb = Vec::new();
        cam.render_into(&mut rgb);
        frames.push(rgb);
    }
    Clip {
        goal,
        mask,
        obj_id: 6,
        frames,
    }
}
