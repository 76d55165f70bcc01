//! Placing a candidate's parts: entity kinds and cells, goal camera poses, the start, the
//! inventory. Every draw comes from the task's rng, in a fixed order.

use super::*;

pub(super) fn pick_weighted<T: Copy>(rng: &mut Rng, items: &[(T, f64)]) -> T {
    let total: f64 = items.iter().map(|(_, w)| w).sum();
    let mut x = rng.next_f64() * total;
    for &(t, w) in items {
        if x < w {
            return t;
        }
        x -= w;
    }
    items
        .iter()
        .rev()
        .find(|(_, w)| *w > 0.0)
        .map(|(t, _)| *t)
        .expect("validated: a positive weight")
}

pub(super) fn pick<T: Copy>(rng: &mut Rng, items: &[T]) -> T {
    items[rng.below(items.len() as u64) as usize]
}

/// What to spawn: at least one entity the family can target comes first.
pub(super) fn entity_kinds(family: Family, n: u32, hostile: f64, rng: &mut Rng) -> Vec<EntityKind> {
    let mob = |rng: &mut Rng| {
        if rng.next_f64() < hostile {
            EntityKind::Mob(pick(rng, &MobKind::HOSTILE))
        } else {
            EntityKind::Mob(pick(rng, &MobKind::PASSIVE))
        }
    };
    (0..n)
        .map(|i| match family {
            Family::Approach => {
                if rng.below(2) == 0 {
                    EntityKind::Block(pick(rng, &BLOCKS))
                } else {
                    EntityKind::Mob(pick(rng, &MobKind::PASSIVE))
                }
            }
            Family::Break => EntityKind::Block(pick(rng, &BLOCKS)),
            Family::Interact => {
                if i == 0 || rng.next_f64() < 0.6 {
                    EntityKind::Block(pick(rng, &INTERACTIVE))
                } else {
                    EntityKind::Block(pick(rng, &BLOCKS))
                }
            }
            Family::MeleeHunt | Family::Archery => mob(rng),
        })
        .collect()
}

pub(super) fn entity_at(kind: EntityKind, cell: [i32; 3], rng: &mut Rng) -> Entity {
    match kind {
        EntityKind::Block(block) => Entity::Block { block, pos: cell },
        EntityKind::Mob(mob) => Entity::Mob {
            mob,
            pos: [cell[0] as f64 + 0.5, cell[1] as f64, cell[2] as f64 + 0.5],
            yaw: random_yaw(rng),
            uid: 0,
        },
    }
}

/// Hands out mob uids in record order (as `/summon` does in an emptied env: 1, 2, …).
pub(super) fn number_mobs(entities: &mut [Entity]) {
    let mut next = 1;
    for e in entities {
        if let Entity::Mob { uid, .. } = e {
            *uid = next;
            next += 1;
        }
    }
}

/// Whether a new entity at `cell` keeps clear of the others: its own column, and mobs (up
/// to two blocks wide) not in a neighbouring one.
pub(super) fn clear_of(cell: [i32; 3], kind: EntityKind, others: &[Entity]) -> bool {
    others.iter().all(|o| {
        let c = o.cell();
        let gap = (c[0] - cell[0]).abs().max((c[2] - cell[2]).abs());
        let mob = matches!(kind, EntityKind::Mob(_)) || matches!(o, Entity::Mob { .. });
        gap > mob as i32
    })
}

/// An entity on a free surface cell within `range` of `p0`.
pub(super) fn surface_entity(
    world: &mut World,
    p0: [f64; 3],
    range: f64,
    kind: EntityKind,
    others: &[Entity],
    rng: &mut Rng,
) -> Result<Entity, Reject> {
    for _ in 0..24 {
        let a = rng.range_f64(0.0, std::f64::consts::TAU);
        let r = range * rng.next_f64().sqrt();
        let x = (p0[0] + r * a.cos()).floor() as i32;
        let z = (p0[2] + r * a.sin()).floor() as i32;
        let Some(y) = world.safe_spot(x, z) else {
            continue;
        };
        let cell = [x, y, z];
        if clear_of(cell, kind, others) {
            return Ok(entity_at(kind, cell, rng));
        }
    }
    Err(Reject::EntitySpot)
}

/// An entity on a cell the goal camera sees: a ray through a random pixel of the central
/// 80% of the frame meets the top face of a solid ground block with two free cells above.
pub(super) fn visible_entity(
    world: &mut World,
    pose: &PoseRecord,
    kind: EntityKind,
    others: &[Entity],
    rng: &mut Rng,
) -> Result<Entity, Reject> {
    let camera = Camera::minerl(GOAL_REF_SIZE.0, GOAL_REF_SIZE.1);
    let view = pose.view();
    let (r, u, f) = view.basis();
    let (th, tv) = camera.tan_half();
    for _ in 0..24 {
        let nx = rng.range_f64(-0.8, 0.8);
        let ny = rng.range_f64(-0.8, 0.8);
        let dir = [0, 1, 2].map(|i| f[i] + nx * th * r[i] + ny * tv * u[i]);
        let Some(hit) = raycast(world, view.eye, dir, 24.0, |b| b != Block::Air) else {
            continue;
        };
        if hit.normal != [0, 1, 0] {
            continue;
        }
        let ground = world.get(hit.pos[0], hit.pos[1], hit.pos[2]);
        if !ground.is_solid() || matches!(ground, Block::Leaves | Block::Cactus) {
            continue;
        }
        let cell = [hit.pos[0], hit.pos[1] + 1, hit.pos[2]];
        if world.get(cell[0], cell[1] + 1, cell[2]) != Block::Air {
            continue;
        }
        let d = horizontal_distance(view.eye, [cell[0] as f64 + 0.5, 0.0, cell[2] as f64 + 0.5]);
        if d < 2.0 || !clear_of(cell, kind, others) {
            continue;
        }
        return Ok(entity_at(kind, cell, rng));
    }
    Err(Reject::EntitySpot)
}

/// Whether a camera's eye at `eye` is in open air (not in a block, leaves or water).
pub(super) fn eye_free(world: &mut World, eye: [f64; 3]) -> bool {
    let c = eye.map(|v| v.floor() as i32);
    world.get(c[0], c[1], c[2]) == Block::Air
}

/// Feet of a bird's-eye camera: its eye a drawn height above `over`, offset sideways, in
/// open air.
pub(super) fn birds_eye_feet(
    world: &mut World,
    over: [f64; 3],
    v: &ViewRanges,
    rng: &mut Rng,
) -> Result<[f64; 3], Reject> {
    let h = rng.range_f64(v.birds_height[0], v.birds_height[1]);
    let ox = rng.range_f64(-v.birds_offset, v.birds_offset);
    let oz = rng.range_f64(-v.birds_offset, v.birds_offset);
    let feet = [
        q_pos(over[0] + ox),
        q_pos(over[1] + h - EYE_HEIGHT),
        q_pos(over[2] + oz),
    ];
    if !eye_free(world, [feet[0], feet[1] + EYE_HEIGHT, feet[2]]) {
        return Err(Reject::GoalSpot);
    }
    Ok(feet)
}

/// Feet of an eye-level camera: a standable spot at a drawn distance in `[lo, hi)` and a
/// random direction from `around`.
pub(super) fn eye_level_feet(
    world: &mut World,
    around: [f64; 3],
    lo: f64,
    hi: f64,
    rng: &mut Rng,
) -> Result<[f64; 3], Reject> {
    let a = rng.range_f64(0.0, std::f64::consts::TAU);
    let r = rng.range_f64(lo, hi);
    let x = (around[0] + r * a.cos()).floor() as i32;
    let z = (around[2] + r * a.sin()).floor() as i32;
    let y = world.safe_spot(x, z).ok_or(Reject::GoalSpot)?;
    Ok([x as f64 + 0.5, y as f64, z as f64 + 0.5])
}

/// A goal pose aimed at `aim` (with jitter): eye level on a standable spot around it, or a
/// bird's eye above it.
pub(super) fn aimed_pose(
    world: &mut World,
    aim: [f64; 3],
    birds_eye: bool,
    v: &ViewRanges,
    rng: &mut Rng,
) -> Result<PoseRecord, Reject> {
    let pos = if birds_eye {
        birds_eye_feet(world, aim, v, rng)?
    } else {
        eye_level_feet(world, aim, v.eye_distance[0], v.eye_distance[1], rng)?
    };
    let (yaw, pitch) = look_at([pos[0], pos[1] + EYE_HEIGHT, pos[2]], aim);
    Ok(PoseRecord {
        pos,
        yaw: q_yaw(yaw + rng.range_f64(-v.yaw_jitter, v.yaw_jitter)),
        pitch: q_pitch(pitch + rng.range_f64(-v.pitch_jitter, v.pitch_jitter)),
    })
}

/// A goal pose near `p0` looking at the ground, before any entity exists (entities then go
/// where it looks).
pub(super) fn free_pose(
    world: &mut World,
    p0: [f64; 3],
    birds_eye: bool,
    v: &ViewRanges,
    rng: &mut Rng,
) -> Result<PoseRecord, Reject> {
    let yaw = rng.range_f64(-180.0, 180.0);
    let (pos, pitch) = if birds_eye {
        (
            birds_eye_feet(world, p0, v, rng)?,
            rng.range_f64(50.0, 85.0),
        )
    } else {
        (
            eye_level_feet(world, p0, 0.0, v.eye_distance[0], rng)?,
            rng.range_f64(15.0, 45.0),
        )
    };
    Ok(PoseRecord {
        pos,
        yaw: q_yaw(yaw),
        pitch: q_pitch(pitch),
    })
}

/// `spreadplayers` around the target within the difficulty's distance (its square and its
/// safety rule, [`World::safe_spot`]), redrawn until the horizontal distance to the target
/// lies in the band; not on an entity's column.
pub(super) fn start_spot(
    world: &mut World,
    target: [f64; 3],
    difficulty: Difficulty,
    entities: &[Entity],
    rng: &mut Rng,
) -> Result<([f64; 3], f64), Reject> {
    let d = difficulty.spread();
    for _ in 0..200 {
        let x = rng.range_f64(target[0] - d, target[0] + d).floor() as i32;
        let z = rng.range_f64(target[2] - d, target[2] + d).floor() as i32;
        let pos = [x as f64 + 0.5, 0.0, z as f64 + 0.5];
        let dist = horizontal_distance(pos, target);
        if !difficulty.in_band(dist) {
            continue;
        }
        if entities.iter().any(|e| {
            let c = e.cell();
            c[0] == x && c[2] == z
        }) {
            continue;
        }
        let Some(y) = world.safe_spot(x, z) else {
            continue;
        };
        return Ok(([pos[0], y as f64, pos[2]], dist));
    }
    Err(Reject::Start)
}

/// Random filler items (blocks, food, materials, tools).
pub(super) const FILLER: [Item; 12] = [
    Item::Block(Block::Dirt),
    Item::Block(Block::Cobblestone),
    Item::Block(Block::Planks),
    Item::Block(Block::Torch),
    Item::Stick,
    Item::Coal,
    Item::Beef,
    Item::Porkchop,
    Item::Bone,
    Item::Tool(ToolKind::Shovel, Tier::Stone),
    Item::Tool(ToolKind::Axe, Tier::Wood),
    Item::Tool(ToolKind::Pickaxe, Tier::Wood),
];

/// The family's prerequisites, selected in the hotbar, plus 0–3 random items; returns the
/// slots and the selected hotbar slot.
pub(super) fn inventory(family: Family, target: &Entity, rng: &mut Rng) -> (Vec<SlotRecord>, u8) {
    let mut need: Vec<(Item, u32)> = Vec::new();
    match (family, target) {
        (Family::Archery, _) => {
            need.push((Item::Bow, 1));
            need.push((Item::Arrow, 64));
        }
        (Family::MeleeHunt, _) => {
            need.push((
                Item::Tool(ToolKind::Sword, pick(rng, &crate::names::TIERS)),
                1,
            ));
        }
        (Family::Break, Entity::Block { block, .. }) => {
            if let Some(tool) = block.preferred_tool() {
                let tiers: Vec<Tier> = crate::names::TIERS
                    .into_iter()
                    .filter(|t| t.level() >= block.props().min_level)
                    .collect();
                need.push((Item::Tool(tool, pick(rng, &tiers)), 1));
            }
        }
        _ => {}
    }
    let mut free_hotbar: Vec<u8> = (0..HOTBAR_SLOTS as u8).collect();
    let mut slots = Vec::new();
    let take = |rng: &mut Rng, pool: &mut Vec<u8>| {
        let i = rng.below(pool.len() as u64) as usize;
        pool.swap_remove(i)
    };
    for &(item, count) in &need {
        let slot = take(rng, &mut free_hotbar);
        slots.push(SlotRecord { slot, item, count });
    }
    let selected = match slots.first() {
        Some(s) => s.slot,
        None => rng.below(HOTBAR_SLOTS as u64) as u8,
    };
    let mut free: Vec<u8> = free_hotbar
        .into_iter()
        .chain(HOTBAR_SLOTS as u8..SLOTS as u8)
        .collect();
    for _ in 0..rng.below(4) {
        let item = pick(rng, &FILLER);
        let count = if item.max_stack() == 1 {
            1
        } else {
            1 + rng.below(item.max_stack() as u64) as u32
        };
        let slot = take(rng, &mut free);
        slots.push(SlotRecord { slot, item, count });
    }
    slots.sort_by_key(|s| s.slot);
    (slots, selected)
}
