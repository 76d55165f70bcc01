//! The trainer's side of a fragment: rebuild the model inputs of its steps and run the
//! policy over it in context-length chunks from the memory stored at its first step,
//! carrying the memory between chunks (Algorithm 1's tBPTT; the caller detaches it).

use super::fragment::{Fragment, FIRST};
use super::memory;
use crate::model::{PolicyInput, PolicyOutput, PolicyState, Rocket2};
use anyhow::{bail, Context, Result};
use export::vpt::{self, agent_to_env, AgentAction};
use rocket_tasks::{GoalRenderer, Task};
use std::collections::HashMap;
use tch::{Device, Kind, Tensor};

/// Goal views (u8 RGB and mask at the training size) by task id, rendered once.
pub struct GoalBank {
    size: usize,
    tasks: HashMap<u64, Task>,
    goals: HashMap<u64, (Vec<u8>, Vec<u8>)>,
    renderer: GoalRenderer,
}

impl GoalBank {
    pub fn new(tasks: &[Task], size: usize) -> Self {
        GoalBank {
            size,
            tasks: tasks.iter().map(|t| (t.id, t.clone())).collect(),
            goals: HashMap::new(),
            renderer: GoalRenderer::new(),
        }
    }

    pub fn goal(&mut self, task_id: u64) -> Result<&(Vec<u8>, Vec<u8>)> {
        if !self.goals.contains_key(&task_id) {
            let task = self
                .tasks
                .get(&task_id)
                .with_context(|| format!("task {task_id} is not in the task store"))?;
            let g = self.renderer.goal(task, self.size, self.size)?;
            self.goals.insert(task_id, (g.rgb, g.mask));
        }
        Ok(&self.goals[&task_id])
    }
}

/// One chunk of B fragments, steps `[t0, t0 + c)`, as model inputs.
pub struct Chunk {
    pub image: Tensor,
    pub obj_id: Tensor,
    pub prev_buttons: Tensor,
    pub prev_camera: Tensor,
    /// (B, c) bool.
    pub first: Tensor,
    /// (B, c) i64 action classes taken.
    pub buttons: Tensor,
    pub camera: Tensor,
    /// (B, c) i64: index into `goal_ids` of each step's goal.
    pub goal_index: Tensor,
    pub goal_ids: Vec<u64>,
}

/// The previous env action of step `t` of `f`: none (noop) at an episode start, the stored
/// one before the fragment, else the fragment's own action at `t − 1`.
fn prev_action(f: &Fragment, t: usize) -> vpt::EnvAction {
    let classes = if f.flags[t] & FIRST != 0 {
        None
    } else if t == 0 {
        f.prev_action
    } else {
        Some([f.buttons[t - 1], f.camera[t - 1]])
    };
    classes.map_or_else(vpt::EnvAction::noop, |[b, c]| {
        agent_to_env(&AgentAction {
            buttons: b as u16,
            camera: c as u8,
        })
    })
}

pub fn chunk(frags: &[&Fragment], t0: usize, c: usize, device: Device) -> Result<Chunk> {
    let Some(f0) = frags.first() else {
        bail!("no fragments")
    };
    let s = f0.size;
    let fr = s * s * 3;
    let b = frags.len();
    let (mut image, mut obj, mut first) = (
        Vec::with_capacity(b * c * fr),
        Vec::with_capacity(b * c),
        Vec::with_capacity(b * c),
    );
    let (mut pb, mut pc) = (
        Vec::with_capacity(b * c * 19),
        Vec::with_capacity(b * c * 2),
    );
    let (mut buttons, mut camera, mut gidx) = (
        Vec::with_capacity(b * c),
        Vec::with_capacity(b * c),
        Vec::with_capacity(b * c),
    );
    let mut goal_ids: Vec<u64> = Vec::new();
    for f in frags {
        if f.size != s || f.len() < t0 + c {
            bail!(
                "fragment {}: {} steps at {}², expected at least {} at {s}²",
                f.key.id(),
                f.len(),
                f.size,
                t0 + c
            );
        }
        for t in t0..t0 + c {
            image.extend_from_slice(&f.frames[t * fr..(t + 1) * fr]);
            obj.push(f.obj_id[t]);
            first.push(f.flags[t] & FIRST != 0);
            let p = prev_action(f, t);
            pb.extend_from_slice(&p.binary_values());
            pc.extend_from_slice(&p.camera);
            buttons.push(f.buttons[t]);
            camera.push(f.camera[t]);
            let id = f.task_id[t] as u64;
            let gi = goal_ids.iter().position(|&g| g == id).unwrap_or_else(|| {
                goal_ids.push(id);
                goal_ids.len() - 1
            });
            gidx.push(gi as i64);
        }
    }
    let (bi, ci, si) = (b as i64, c as i64, s as i64);
    let dev = |t: Tensor| t.to_device(device);
    Ok(Chunk {
        image: dev(Tensor::from_slice(&image).view([bi, ci, si, si, 3])),
        obj_id: dev(Tensor::from_slice(&obj).view([bi, ci])),
        prev_buttons: dev(Tensor::from_slice(&pb).view([bi, ci, 19])),
        prev_camera: dev(Tensor::from_slice(&pc).view([bi, ci, 2])),
        first: dev(Tensor::from_slice(&first).view([bi, ci])),
        buttons: dev(Tensor::from_slice(&buttons).view([bi, ci])),
        camera: dev(Tensor::from_slice(&camera).view([bi, ci])),
        goal_index: dev(Tensor::from_slice(&gidx).view([bi, ci])),
        goal_ids,
    })
}

/// Per-step cross tokens (B, c, N, H) of a chunk: each goal encoded once.
pub fn chunk_cross(model: &Rocket2, ch: &Chunk, bank: &mut GoalBank) -> Result<Tensor> {
    let s = bank.size as i64;
    let mut imgs = Vec::new();
    let mut masks = Vec::new();
    for &id in &ch.goal_ids {
        let (rgb, mask) = bank.goal(id)?;
        imgs.extend_from_slice(rgb);
        masks.extend_from_slice(mask);
    }
    let g = ch.goal_ids.len() as i64;
    let device = ch.image.device();
    let cross = model.encode_goal(
        &Tensor::from_slice(&imgs)
            .view([g, s, s, 3])
            .to_device(device),
        &Tensor::from_slice(&masks).view([g, s, s]).to_device(device),
    ); // (G, N, H)
    let (b, c) = (ch.goal_index.size()[0], ch.goal_index.size()[1]);
    let (n, h) = (cross.size()[1], cross.size()[2]);
    Ok(cross
        .index_select(0, &ch.goal_index.reshape([-1]))
        .view([b, c, n, h]))
}

/// The stored first-step policy memories of `frags`, batched.
pub fn initial_state(frags: &[&Fragment], device: Device, kind: Kind) -> Result<PolicyState> {
    stack_first(frags, |f| &f.memory, device, kind)
}

/// The stored first-step reference memories of `frags`, batched; `None` unless every
/// fragment holds one.
pub fn initial_ref_state(
    frags: &[&Fragment],
    device: Device,
    kind: Kind,
) -> Result<Option<PolicyState>> {
    if frags.iter().any(|f| f.ref_memory.is_empty()) {
        return Ok(None);
    }
    stack_first(frags, |f| &f.ref_memory, device, kind).map(Some)
}

fn stack_first(
    frags: &[&Fragment],
    which: fn(&Fragment) -> &Vec<super::fragment::BlockMemory>,
    device: Device,
    kind: Kind,
) -> Result<PolicyState> {
    let Some(f0) = frags.first() else {
        bail!("no fragments")
    };
    let mems: Vec<&[super::fragment::BlockMemory]> =
        frags.iter().map(|f| which(f).as_slice()).collect();
    memory::stack(&mems, f0.mem_shape, device, kind)
}

/// The policy over one chunk from `state` (advanced in place).
pub fn forward_chunk(
    model: &Rocket2,
    ch: &Chunk,
    cross: &Tensor,
    state: &mut PolicyState,
) -> PolicyOutput {
    let input = PolicyInput {
        image: &ch.image,
        obj_id: &ch.obj_id,
        prev_buttons: &ch.prev_buttons,
        prev_camera: &ch.prev_camera,
    };
    model.forward_episodes(&input, cross, &ch.first, state)
}
