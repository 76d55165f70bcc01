//! A privileged "cheat" controller: it teleports next to the target (again whenever a mob
//! target has wandered off), faces it with camera actions, and performs the family's action
//! through the ordinary action interface — hold attack on the block, press use on it, click
//! attack on the mob, or draw the bow fully and release. It proves that every family is
//! solvable and that the success detector fires; it is not a policy (the scripted expert
//! that walks is a separate controller).

use crate::env::{TaskEnv, TaskStep};
use crate::synth::look_at;
use crate::task::{Family, Target};
use voxel_sim::physics::{raycast, EYE_HEIGHT};
use voxel_sim::Action;

/// Where to aim at the target now (a block's centre, a mob at `mob_height` of its height)
/// and, for blocks, its cell; `None` for a mob target that is gone.
pub(crate) fn target_at(env: &TaskEnv, mob_height: f64) -> Option<([f64; 3], Option<[i32; 3]>)> {
    let task = env.task()?;
    match task.target {
        Target::Block { block, pos } => {
            let (lo, hi) = block.bounds_at(pos[0], pos[1], pos[2]);
            Some(([0, 1, 2].map(|i| (lo[i] + hi[i]) / 2.0), Some(pos)))
        }
        Target::Mob { uid, .. } => {
            let m = env.env().mob(uid)?;
            let p = m.body.pos;
            Some(([p[0], p[1] + m.body.height * mob_height, p[2]], None))
        }
    }
}

/// The upper body: from a standing eye the line to it clears small bumps in the ground
/// that hide a low mob's centre.
fn target_now(env: &TaskEnv) -> Option<([f64; 3], Option<[i32; 3]>)> {
    target_at(env, 0.8)
}

/// Stand distance rings for the family, tried in order.
fn stand_rings(f: Family) -> &'static [(i32, i32)] {
    match f {
        Family::Archery => &[(4, 7), (2, 3), (8, 10)],
        _ => &[(1, 3), (4, 5)],
    }
}

/// Teleports to the nearest standable spot in the first of the family's rings around the
/// target that has one from which the straight line to the target is clear; returns
/// whether one was found.
fn teleport_near(env: &mut TaskEnv) -> bool {
    let Some(family) = env.task().map(|t| t.family) else {
        return false;
    };
    stand_rings(family)
        .iter()
        .any(|&(lo, hi)| teleport_in_ring(env, lo, hi))
}

fn teleport_in_ring(env: &mut TaskEnv, lo: i32, hi: i32) -> bool {
    let Some((c, cell)) = target_now(env) else {
        return false;
    };
    let (tx, tz) = (c[0].floor() as i32, c[2].floor() as i32);
    let mut best: Option<(f64, [f64; 3])> = None;
    for dz in -hi..=hi {
        for dx in -hi..=hi {
            let r = dx.abs().max(dz.abs());
            if r < lo {
                continue;
            }
            let (x, z) = (tx + dx, tz + dz);
            let world = &mut env.env_mut().world;
            let Some(y) = world.safe_spot(x, z) else {
                continue;
            };
            if (y as f64 - c[1]).abs() > 2.5 {
                continue;
            }
            let feet = [x as f64 + 0.5, y as f64, z as f64 + 0.5];
            let eye = [feet[0], feet[1] + EYE_HEIGHT, feet[2]];
            let d = [c[0] - eye[0], c[1] - eye[1], c[2] - eye[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let hit = raycast(world, eye, d, len, |b| b.is_targetable());
            let clear = match (cell, hit) {
                (Some(target), Some(h)) => h.pos == target,
                (Some(_), None) => false,
                (None, h) => h.is_none(),
            };
            if !clear {
                continue;
            }
            let score = (r * r) as f64 + (y as f64 - c[1]).abs();
            if best.is_none_or(|(s, _)| score < s) {
                best = Some((score, feet));
            }
        }
    }
    let Some((_, feet)) = best else {
        return false;
    };
    let eye = [feet[0], feet[1] + EYE_HEIGHT, feet[2]];
    let (yaw, pitch) = look_at(eye, c);
    env.env_mut()
        .teleport(feet[0], feet[1], feet[2], yaw, pitch)
}

/// The camera action (`[pitch, yaw]` degrees, yaw wrapped) that turns the player to look at
/// `p` in one step.
pub fn face(env: &TaskEnv, p: [f64; 3]) -> [f32; 2] {
    let b = &env.env().player.body;
    let eye = env.env().player.eye();
    let (yaw, pitch) = look_at(eye, p);
    let dyaw = (yaw - b.yaw + 180.0).rem_euclid(360.0) - 180.0;
    [(pitch - b.pitch) as f32, dyaw as f32]
}

/// Runs the cheat controller on the env's current task (already reset) until the episode
/// ends; returns the last step.
pub fn run(env: &mut TaskEnv) -> Option<TaskStep> {
    let family = env.task()?.family;
    let mut last = None;
    let mut placed = false;
    let mut t: u32 = 0;
    while !env.done() {
        let Some((c, _)) = target_now(env) else {
            // A mob target that died another way: nothing left to do but wait out the clock.
            last = Some(env.step(&Action::noop()).1);
            continue;
        };
        let eye = env.env().player.eye();
        let dist = ((c[0] - eye[0]).powi(2) + (c[2] - eye[2]).powi(2)).sqrt();
        let far = match family {
            Family::Archery => dist > 9.0,
            Family::MeleeHunt => dist > 5.0,
            _ => false,
        };
        if !placed || far {
            placed = teleport_near(env) || placed;
        }
        // Aim a little above the centre for arrows: they fall about 0.05·t² blocks over t
        // ticks, ~0.02 at 5 blocks for a full draw (3 blocks/tick).
        let aim = if family == Family::Archery {
            [c[0], c[1] + 0.02 * dist, c[2]]
        } else {
            c
        };
        let camera = face(env, aim);
        let a = match family {
            Family::Approach => Action {
                camera,
                ..Action::noop()
            },
            Family::Break => Action {
                attack: true,
                camera,
                ..Action::noop()
            },
            Family::Interact => Action {
                use_: t % 2 == 0,
                camera,
                ..Action::noop()
            },
            Family::MeleeHunt => Action {
                attack: t % 2 == 0,
                forward: dist > 2.5,
                camera,
                ..Action::noop()
            },
            Family::Archery => Action {
                // A full draw is 20 ticks; release on the 26th.
                use_: t % 26 != 25,
                camera,
                ..Action::noop()
            },
        };
        last = Some(env.step(&a).1);
        t += 1;
    }
    last
}
