//! Minecraft player movement at 20 ticks/s (Java Edition 1.13+ `LivingEntity.travel` and
//! `Entity.move`, as described on the Minecraft Wiki "Movement" / "Entity" pages and in
//! well-known decompiled-source write-ups).
//!
//! Per tick, with `slip` = slipperiness of the block under the feet (0.6 for ordinary blocks):
//!
//! ```text
//! input  : forward/strafe ∈ {-1,0,1}, × 0.3 when sneaking, then × 0.98
//! accel  : on ground  speed · 0.21600002 / slip³   (speed 0.1, × 1.3 sprinting; = speed at slip 0.6)
//!          in air     0.02 (0.026 sprinting)
//! jump   : vy = 0.42 on the ground (+0.2 forward when sprinting)
//! move   : v += accel · rotate(input, yaw); swept collision y, then x, then z
//! drag   : vy = (vy − 0.08) · 0.98 ;  vx, vz ×= 0.91 · slip on ground, 0.91 in air
//! ```
//!
//! The ground terminal speed is `a / (1 − 0.546)`: 0.098/0.454 = 0.21586 blocks/tick = 4.317
//! blocks/s walking, ×1.3 → 5.612 sprinting, ×0.3 → 1.295 sneaking. A standing jump peaks at
//! 1.2522 blocks. (The brief quotes `0.21600002/(0.6·0.91)³`; that mixes the 1.8 constant
//! `0.16277136 = 0.546³` with the 1.13 one `0.21600002 = 0.6³` and would give 5.7 blocks/s,
//! so the 1.13 form is used.)
//!
//! Conventions: position is the centre of the bottom face of the box. Yaw in degrees, 0 faces
//! +z (south), increasing clockwise seen from above (90 faces −x, west); pitch in degrees,
//! positive looks down, clamped to ±90.
//!
//! Liquids use the 1.8 rules (see [`LIQUID_ACCEL`]); sneaking on the ground backs off from
//! edges like 1.16 `maybeBackOffFromEdge`. Not modelled: 1.13 sprint-swimming, auto step-up,
//! ladders, fall damage, the sneaking eye height.

use crate::world::World;

pub const TICKS_PER_SECOND: u32 = 20;
pub const PLAYER_WIDTH: f64 = 0.6;
pub const PLAYER_HEIGHT: f64 = 1.8;
pub const EYE_HEIGHT: f64 = 1.62;
pub const WALK_SPEED: f64 = 0.1;
pub const SPRINT_MULTIPLIER: f64 = 1.3;
pub const SNEAK_MULTIPLIER: f64 = 0.3;
pub const INPUT_SCALE: f64 = 0.98;
pub const GROUND_FRICTION_CONSTANT: f64 = 0.216_000_02;
pub const AIR_ACCEL: f64 = 0.02;
pub const SPRINT_AIR_ACCEL: f64 = 0.026;
pub const AIR_DRAG: f64 = 0.91;
pub const GRAVITY: f64 = 0.08;
pub const VERTICAL_DRAG: f64 = 0.98;
pub const JUMP_VELOCITY: f64 = 0.42;
pub const SPRINT_JUMP_BOOST: f64 = 0.2;
/// In a liquid (1.8 `EntityLivingBase.moveEntityWithHeading`): accel 0.02, drag 0.8 (water)
/// or 0.5 (lava) on all axes, gravity 0.02; jump adds 0.04 per tick instead of jumping.
pub const LIQUID_ACCEL: f64 = 0.02;
pub const WATER_DRAG: f64 = 0.8;
pub const LAVA_DRAG: f64 = 0.5;
pub const LIQUID_GRAVITY: f64 = 0.02;
pub const LIQUID_SWIM_UP: f64 = 0.04;
/// Velocities below this are zeroed at the start of a tick (1.13+ `aiStep`).
pub const MIN_VELOCITY: f64 = 0.003;
/// Slack for float drift when testing contact between boxes.
const EPS: f64 = 1e-7;

/// Axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub fn block(x: i32, y: i32, z: i32) -> Aabb {
        let (x, y, z) = (x as f64, y as f64, z as f64);
        Aabb {
            min: [x, y, z],
            max: [x + 1.0, y + 1.0, z + 1.0],
        }
    }
    /// Box of width `w` and height `h` standing at `pos`.
    pub fn standing(pos: [f64; 3], w: f64, h: f64) -> Aabb {
        let r = w / 2.0;
        Aabb {
            min: [pos[0] - r, pos[1], pos[2] - r],
            max: [pos[0] + r, pos[1] + h, pos[2] + r],
        }
    }
    pub fn intersects(&self, o: &Aabb) -> bool {
        (0..3).all(|a| self.max[a] > o.min[a] + EPS && self.min[a] < o.max[a] - EPS)
    }
    fn shifted(mut self, axis: usize, d: f64) -> Aabb {
        self.min[axis] += d;
        self.max[axis] += d;
        self
    }
    /// Clips a move of `d` along `axis` so that `self` does not enter `o`.
    fn clip(&self, o: &Aabb, axis: usize, d: f64) -> f64 {
        let overlap_others = (0..3)
            .filter(|&a| a != axis)
            .all(|a| self.max[a] > o.min[a] + EPS && self.min[a] < o.max[a] - EPS);
        if !overlap_others {
            return d;
        }
        if d > 0.0 && self.max[axis] <= o.min[axis] + EPS {
            d.min(o.min[axis] - self.max[axis]).max(0.0)
        } else if d < 0.0 && self.min[axis] >= o.max[axis] - EPS {
            d.max(o.max[axis] - self.min[axis]).min(0.0)
        } else {
            d
        }
    }
}

/// A moving box with Minecraft's velocity state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub yaw: f64,
    pub pitch: f64,
    pub on_ground: bool,
    pub width: f64,
    pub height: f64,
    /// Movement-speed attribute (player 0.1; Minecraft mobs 0.2–0.25, scaled by their AI).
    pub speed: f64,
}

impl Body {
    pub fn player(pos: [f64; 3]) -> Body {
        Body {
            pos,
            vel: [0.0; 3],
            yaw: 0.0,
            pitch: 0.0,
            on_ground: false,
            width: PLAYER_WIDTH,
            height: PLAYER_HEIGHT,
            speed: WALK_SPEED,
        }
    }
    pub fn aabb(&self) -> Aabb {
        Aabb::standing(self.pos, self.width, self.height)
    }
    /// Unit look vector: yaw 0 → +z, yaw 90 → −x, pitch 90 → −y.
    pub fn look_dir(&self) -> [f64; 3] {
        let (y, p) = (self.yaw.to_radians(), self.pitch.to_radians());
        [-y.sin() * p.cos(), -p.sin(), y.cos() * p.cos()]
    }
    /// Adds camera deltas; pitch is clamped to ±90, yaw wrapped to [-180, 180).
    pub fn turn(&mut self, pitch_delta: f64, yaw_delta: f64) {
        self.pitch = (self.pitch + pitch_delta).clamp(-90.0, 90.0);
        self.yaw = (self.yaw + yaw_delta + 180.0).rem_euclid(360.0) - 180.0;
    }
}

/// Movement keys for one tick, in Minecraft's `(forward, strafe)` form: strafe +1 is left.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoveInput {
    pub forward: f64,
    pub strafe: f64,
    pub jump: bool,
    pub sprint: bool,
    pub sneak: bool,
}

/// Moves `body` by `d` with per-axis swept collision against solid blocks: y first, then
/// the larger of x and z (Minecraft 1.16 `Entity.collideBoundingBox`: z before x when
/// |dx| < |dz|). Sets `on_ground` and zeroes the velocity on blocked axes. Returns which
/// axes were hit. A move is limited to [`MAX_MOVE`] blocks per axis (NaN counts as 0).
pub fn move_and_collide(world: &mut World, body: &mut Body, d: [f64; 3]) -> [bool; 3] {
    let d = d.map(|v| {
        if v.is_nan() {
            0.0
        } else {
            v.clamp(-MAX_MOVE, MAX_MOVE)
        }
    });
    let bb = body.aabb();
    let cell = |v: f64| v.floor().clamp(-(1 << 30) as f64, (1 << 30) as f64) as i32;
    let lo = [0, 1, 2].map(|a| cell(bb.min[a] + d[a].min(0.0)) - 1);
    let hi = [0, 1, 2].map(|a| cell(bb.max[a] + d[a].max(0.0)) + 1);
    // The solid cells around the swept box, in a per-thread scratch list (no allocation
    // once it has grown to the largest neighbourhood seen).
    thread_local! {
        static BOXES: std::cell::RefCell<Vec<Aabb>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    BOXES.with_borrow_mut(|boxes| {
        boxes.clear();
        for y in lo[1]..=hi[1] {
            for z in lo[2]..=hi[2] {
                for x in lo[0]..=hi[0] {
                    if world.get(x, y, z).is_solid() {
                        boxes.push(Aabb::block(x, y, z));
                    }
                }
            }
        }
        collide_with(body, bb, d, boxes)
    })
}

/// The swept moves of [`move_and_collide`] against `boxes`.
fn collide_with(body: &mut Body, mut bb: Aabb, d: [f64; 3], boxes: &[Aabb]) -> [bool; 3] {
    let order = if d[0].abs() < d[2].abs() {
        [1usize, 2, 0]
    } else {
        [1usize, 0, 2]
    };
    let mut hit = [false; 3];
    for axis in order {
        let mut m = d[axis];
        for b in boxes {
            m = bb.clip(b, axis, m);
        }
        hit[axis] = m != d[axis];
        bb = bb.shifted(axis, m);
    }
    body.pos = [
        (bb.min[0] + bb.max[0]) / 2.0,
        bb.min[1],
        (bb.min[2] + bb.max[2]) / 2.0,
    ];
    body.on_ground = hit[1] && d[1] < 0.0;
    for (v, h) in body.vel.iter_mut().zip(hit) {
        if h || !v.is_finite() {
            *v = 0.0;
        }
    }
    hit
}

/// The longest ray [`raycast`] walks, blocks (a longer or non-finite reach finds nothing).
pub const MAX_RAY: f64 = 4096.0;
/// The largest move per axis per tick, blocks (far above terminal falling speed, 3.92).
pub const MAX_MOVE: f64 = 64.0;

/// One 50 ms tick of player movement.
pub fn tick(world: &mut World, body: &mut Body, input: &MoveInput) {
    for v in &mut body.vel {
        if v.abs() < MIN_VELOCITY {
            *v = 0.0;
        }
    }
    let sneak = if input.sneak { SNEAK_MULTIPLIER } else { 1.0 };
    let forward = input.forward * sneak * INPUT_SCALE;
    let strafe = input.strafe * sneak * INPUT_SCALE;
    let sprinting = input.sprint && input.forward > 0.0 && !input.sneak;
    let yaw = body.yaw.to_radians();
    let (sin, cos) = yaw.sin_cos();
    let liquid = liquid_drag(world, &body.aabb());

    if input.jump && liquid.is_some() {
        body.vel[1] += LIQUID_SWIM_UP;
    } else if input.jump && body.on_ground {
        body.vel[1] = JUMP_VELOCITY;
        if sprinting {
            body.vel[0] -= sin * SPRINT_JUMP_BOOST;
            body.vel[2] += cos * SPRINT_JUMP_BOOST;
        }
    }

    let below = world.get(
        body.pos[0].floor() as i32,
        (body.pos[1] - 0.5).floor() as i32,
        body.pos[2].floor() as i32,
    );
    let slip = below.slipperiness();
    let accel = if liquid.is_some() {
        LIQUID_ACCEL
    } else if body.on_ground {
        let speed = body.speed * if sprinting { SPRINT_MULTIPLIER } else { 1.0 };
        speed * (GROUND_FRICTION_CONSTANT / (slip * slip * slip))
    } else if sprinting {
        SPRINT_AIR_ACCEL
    } else {
        AIR_ACCEL
    };

    // moveRelative: normalise only inputs longer than 1 (diagonals), then rotate by yaw.
    let len2 = forward * forward + strafe * strafe;
    if len2 >= 1e-7 {
        let k = accel / len2.sqrt().max(1.0);
        let (f, s) = (forward * k, strafe * k);
        body.vel[0] += s * cos - f * sin;
        body.vel[2] += f * cos + s * sin;
    }

    let mut d = body.vel;
    if input.sneak && body.on_ground {
        back_off_from_edge(world, &body.aabb(), &mut d);
    }
    let hit = move_and_collide(world, body, d);

    if let Some(drag) = liquid {
        body.vel = body.vel.map(|v| v * drag);
        body.vel[1] -= LIQUID_GRAVITY;
        // Climb out over a ledge when swimming into it (1.8 `isOffsetPositionInLiquid`): the
        // intended move, lifted by 0.6, would be free.
        let bb = body.aabb();
        let lifted = Aabb {
            min: [bb.min[0] + d[0], bb.min[1] + 0.6, bb.min[2] + d[2]],
            max: [bb.max[0] + d[0], bb.max[1] + 0.6, bb.max[2] + d[2]],
        };
        if (hit[0] || hit[2]) && !collides(world, &lifted) {
            body.vel[1] = 0.3;
        }
    } else {
        let hdrag = if body.on_ground {
            slip * AIR_DRAG
        } else {
            AIR_DRAG
        };
        body.vel[1] = (body.vel[1] - GRAVITY) * VERTICAL_DRAG;
        body.vel[0] *= hdrag;
        body.vel[2] *= hdrag;
    }
}

/// Whether any solid block box intersects `bb`.
pub fn collides(world: &mut World, bb: &Aabb) -> bool {
    let lo = [0, 1, 2].map(|a| (bb.min[a] + EPS).floor() as i32);
    let hi = [0, 1, 2].map(|a| (bb.max[a] - EPS).floor() as i32);
    for y in lo[1]..=hi[1] {
        for z in lo[2]..=hi[2] {
            for x in lo[0]..=hi[0] {
                if world.get(x, y, z).is_solid() {
                    return true;
                }
            }
        }
    }
    false
}

/// The drag of the liquid the box is in (water 0.8, lava 0.5), if any.
fn liquid_drag(world: &mut World, bb: &Aabb) -> Option<f64> {
    // Minecraft deflates the box by 0.001 before the test so resting on a surface is "out".
    let lo = [0, 1, 2].map(|a| (bb.min[a] + 0.001).floor() as i32);
    let hi = [0, 1, 2].map(|a| (bb.max[a] - 0.001).floor() as i32);
    let mut drag = None;
    for y in lo[1]..=hi[1] {
        for z in lo[2]..=hi[2] {
            for x in lo[0]..=hi[0] {
                match world.get(x, y, z) {
                    crate::block::Block::Water => return Some(WATER_DRAG),
                    crate::block::Block::Lava => drag = Some(LAVA_DRAG),
                    _ => {}
                }
            }
        }
    }
    drag
}

/// Sneaking keeps the player on the block edge (1.16 `Entity.maybeBackOffFromEdge`): the
/// horizontal move shrinks in 0.05 steps while the moved box, dropped by the step height 0.6,
/// would stand on nothing.
fn back_off_from_edge(world: &mut World, bb: &Aabb, d: &mut [f64; 3]) {
    const STEP: f64 = 0.05;
    const DROP: f64 = 0.6;
    let shrink = |v: &mut f64| {
        if v.abs() < STEP {
            *v = 0.0;
        } else {
            *v -= STEP * v.signum();
        }
    };
    let mut free = |dx: f64, dz: f64| {
        let moved = Aabb {
            min: [bb.min[0] + dx, bb.min[1] - DROP, bb.min[2] + dz],
            max: [bb.max[0] + dx, bb.max[1] - DROP, bb.max[2] + dz],
        };
        !collides(world, &moved)
    };
    while d[0] != 0.0 && free(d[0], 0.0) {
        shrink(&mut d[0]);
    }
    while d[2] != 0.0 && free(0.0, d[2]) {
        shrink(&mut d[2]);
    }
    while d[0] != 0.0 && d[2] != 0.0 && free(d[0], d[2]) {
        shrink(&mut d[0]);
        shrink(&mut d[2]);
    }
}

/// A voxel hit by [`raycast`]: the cell and the face normal it was entered through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Hit {
    pub pos: [i32; 3],
    /// Outward normal of the entered face; zero if the ray started inside the block.
    pub normal: [i32; 3],
}

/// Voxel DDA (Amanatides & Woo 1987) from `origin` along `dir` up to `reach` blocks; returns
/// the first cell whose block satisfies `stop`.
pub fn raycast(
    world: &mut World,
    origin: [f64; 3],
    dir: [f64; 3],
    reach: f64,
    stop: impl Fn(crate::block::Block) -> bool,
) -> Option<Hit> {
    // A non-finite or absurd reach, origin or direction (NaN, zero) would never end.
    let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    if !(reach.is_finite() && reach <= MAX_RAY && finite(&origin) && finite(&dir))
        || dir.iter().all(|&x| x == 0.0)
    {
        return None;
    }
    let mut cell = [0i32; 3];
    let mut step = [0i32; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        cell[a] = origin[a].floor() as i32;
        if dir[a] > 0.0 {
            step[a] = 1;
            t_delta[a] = 1.0 / dir[a];
            t_max[a] = (cell[a] as f64 + 1.0 - origin[a]) * t_delta[a];
        } else if dir[a] < 0.0 {
            step[a] = -1;
            t_delta[a] = -1.0 / dir[a];
            t_max[a] = (origin[a] - cell[a] as f64) * t_delta[a];
        }
    }
    let mut normal = [0i32; 3];
    let mut t = 0.0;
    while t <= reach {
        let b = world.get(cell[0], cell[1], cell[2]);
        // A block smaller than its cell (a flower, a torch) stops the ray only if the ray
        // meets its box.
        let meets = || match b.shape() {
            None => true,
            Some(_) => {
                let (min, max) = b.bounds_at(cell[0], cell[1], cell[2]);
                ray_aabb(origin, dir, &Aabb { min, max }, reach).is_some()
            }
        };
        if stop(b) && meets() {
            return Some(Hit { pos: cell, normal });
        }
        let a = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] {
                0
            } else {
                2
            }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        t = t_max[a];
        t_max[a] += t_delta[a];
        cell[a] += step[a];
        normal = [0; 3];
        normal[a] = -step[a];
    }
    None
}

/// Distance along the ray to where it enters `b` (slab test), if within `[0, reach]`.
pub fn ray_aabb(origin: [f64; 3], dir: [f64; 3], b: &Aabb, reach: f64) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, reach);
    for a in 0..3 {
        if dir[a].abs() < 1e-12 {
            if origin[a] < b.min[a] || origin[a] > b.max[a] {
                return None;
            }
        } else {
            let inv = 1.0 / dir[a];
            let (mut ta, mut tb) = ((b.min[a] - origin[a]) * inv, (b.max[a] - origin[a]) * inv);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}
