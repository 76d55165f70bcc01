//! Arrows: the bow's charge rule and the arrow entity's flight, shared by the player's bow and
//! skeletons.
//!
//! Values from the Minecraft Wiki ("Bow", "Arrow") and Java Edition 1.16 `BowItem`,
//! `AbstractArrow`, `ProjectileUtil`:
//!
//! ```text
//! charge : f = ticks_drawn / 20 ; power = min((f² + 2f) / 3, 1) ; power < 0.1 → no shot
//! launch : v = power · 3 blocks/tick along the look vector from eye − 0.1, each component
//!          plus gaussian · 0.0075 · inaccuracy (bow 1.0); plus the shooter's velocity
//!          (its vy only when airborne); a full-power shot is critical
//! tick   : segment pos → pos + v: first solid block (voxel raycast) or first entity box
//!          inflated by 0.3 (the shooter is skipped for its first 5 ticks, 1.12's
//!          `ticksInAir >= 5`); then pos += v ; v ×= 0.99 (0.6 in water) ; vy −= 0.05
//! damage : ceil(|v| · base_damage), base 2.0; a critical adds random(0 .. damage/2 + 2)
//! stuck  : stops in the block; despawns after 1200 ticks (`tickDespawn`); falls again when
//!          the block goes away; a player's arrow is picked up on touch (box inflated
//!          1 × 0.5 × 1, `Player.touch`)
//! ```
//!
//! Skeleton arrows (`AbstractSkeleton.performRangedAttack`, normal difficulty): aimed at the
//! target's y + height/3 with `dy + horizontal_dist · 0.2` to compensate for the drop, speed
//! 1.6, inaccuracy `14 − 4·difficulty` = 6, base damage `2·power + gaussian·0.25 + 0.11·2`.
//!
//! Not modelled: knockback from the arrow's own motion on mobs, bouncing off invulnerable
//! targets, fire, enchantments, flying arrows hitting other arrows.

use crate::mob::{Mob, MobKind};
use crate::physics::{self, Aabb};
use crate::rng::Rng;
use crate::world::World;

/// Charge (ticks) of a full draw.
pub const FULL_DRAW_TICKS: u32 = 20;
/// Launch speed at full power (blocks/tick).
pub const BOW_SPEED: f64 = 3.0;
/// Player bow inaccuracy (`shootFromRotation(..., 1.0F)`).
pub const BOW_INACCURACY: f64 = 1.0;
/// Per-component gaussian scale of `shoot` (`nextGaussian() * 0.0075 * inaccuracy`).
pub const INACCURACY_SCALE: f64 = 0.0075;
pub const BASE_DAMAGE: f64 = 2.0;
pub const ARROW_GRAVITY: f64 = 0.05;
pub const ARROW_DRAG: f64 = 0.99;
pub const ARROW_WATER_DRAG: f64 = 0.6;
/// Entity boxes are inflated by this much for the arrow test (`ProjectileUtil`).
pub const HIT_INFLATE: f64 = 0.3;
/// Ticks during which an arrow cannot hit its shooter.
pub const OWNER_GRACE_TICKS: u32 = 5;
/// Ticks a stuck arrow stays (`AbstractArrow.tickDespawn`: life ≥ 1200).
pub const STUCK_DESPAWN_TICKS: u32 = 1200;
/// A flying arrow is dropped after this long (a bound; Minecraft keeps them).
pub const MAX_FLIGHT_TICKS: u32 = 1200;
/// Skeleton arrow speed and normal-difficulty inaccuracy (`14 - 4·2`).
pub const SKELETON_ARROW_SPEED: f64 = 1.6;
pub const SKELETON_INACCURACY: f64 = 6.0;
/// Arrow box (0.5 × 0.5), for pickup.
pub const ARROW_SIZE: f64 = 0.5;

/// Who fired an arrow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shooter {
    Player,
    /// A mob, by its [`Mob::uid`] and kind.
    Mob {
        uid: u32,
        kind: MobKind,
    },
}

/// An arrow in flight or stuck in a block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projectile {
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub shooter: Shooter,
    pub base_damage: f64,
    pub crit: bool,
    /// The cell it is stuck in, once it hit a block.
    pub stuck_in: Option<[i32; 3]>,
    /// Ticks since it was fired.
    pub age: u32,
    /// Ticks spent stuck.
    pub stuck_ticks: u32,
    /// Unit direction of the last flight (the way a stuck arrow points), for drawing.
    pub facing: [f64; 3],
}

/// What one tick of flight ran into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrowHit {
    None,
    Block([i32; 3]),
    Player,
    /// Index into the `mobs` slice given to [`Projectile::tick`].
    Mob(usize),
}

/// Bow power after `ticks` of drawing (`BowItem.getPowerForTime`).
pub fn bow_power(ticks: u32) -> f64 {
    let f = ticks as f64 / FULL_DRAW_TICKS as f64;
    ((f * f + 2.0 * f) / 3.0).min(1.0)
}

/// A standard normal sample (Box–Muller) from the seeded stream.
pub fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.next_f64(); // (0, 1]: keeps ln finite
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `Projectile.shoot`: normalised `dir`, jittered by `inaccuracy`, scaled to `speed`.
pub fn shoot_velocity(dir: [f64; 3], speed: f64, inaccuracy: f64, rng: &mut Rng) -> [f64; 3] {
    let n = norm(dir);
    let n = if n > 1e-12 { n } else { 1.0 };
    let k = INACCURACY_SCALE * inaccuracy;
    let mut v = [0.0; 3];
    for (o, d) in v.iter_mut().zip(dir) {
        *o = (d / n + gaussian(rng) * k) * speed;
    }
    v
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Projectile {
    /// A player's arrow from `eye` along `look` with bow `power` (see [`bow_power`]);
    /// `shooter_vel` and `on_ground` are the player's, added as in `shootFromRotation`.
    pub fn from_bow(
        eye: [f64; 3],
        look: [f64; 3],
        power: f64,
        shooter_vel: [f64; 3],
        on_ground: bool,
        rng: &mut Rng,
    ) -> Projectile {
        let mut vel = shoot_velocity(look, power * BOW_SPEED, BOW_INACCURACY, rng);
        vel[0] += shooter_vel[0];
        vel[2] += shooter_vel[2];
        if !on_ground {
            vel[1] += shooter_vel[1];
        }
        Projectile {
            pos: [eye[0], eye[1] - 0.1, eye[2]],
            vel,
            shooter: Shooter::Player,
            base_damage: BASE_DAMAGE,
            crit: power >= 1.0,
            stuck_in: None,
            age: 0,
            stuck_ticks: 0,
            facing: unit_or(vel, look),
        }
    }

    /// A skeleton's (`shooter`'s) arrow from its eye at a target standing at `target_feet` with height
    /// `target_height` (power 1, normal difficulty; see the module docs).
    pub fn from_skeleton(
        shooter: Shooter,
        eye: [f64; 3],
        target_feet: [f64; 3],
        target_height: f64,
        rng: &mut Rng,
    ) -> Projectile {
        let pos = [eye[0], eye[1] - 0.1, eye[2]];
        let dx = target_feet[0] - pos[0];
        let dy = target_feet[1] + target_height / 3.0 - pos[1];
        let dz = target_feet[2] - pos[2];
        let h = (dx * dx + dz * dz).sqrt();
        let vel = shoot_velocity(
            [dx, dy + h * 0.2, dz],
            SKELETON_ARROW_SPEED,
            SKELETON_INACCURACY,
            rng,
        );
        let base_damage = 2.0 + gaussian(rng) * 0.25 + 0.11 * 2.0;
        Projectile {
            pos,
            vel,
            shooter,
            base_damage,
            crit: false,
            stuck_in: None,
            age: 0,
            stuck_ticks: 0,
            facing: unit_or(vel, [dx, dy, dz]),
        }
    }

    /// Damage on hitting an entity now (`AbstractArrow.onHitEntity`).
    pub fn damage(&self, rng: &mut Rng) -> f32 {
        let i = (norm(self.vel) * self.base_damage)
            .clamp(0.0, i32::MAX as f64)
            .ceil() as u64;
        let extra = if self.crit { rng.below(i / 2 + 2) } else { 0 };
        (i + extra) as f32
    }

    /// Whether it should be removed (stuck too long, flown too long, or fell out).
    pub fn expired(&self) -> bool {
        self.stuck_ticks >= STUCK_DESPAWN_TICKS
            || (self.stuck_in.is_none() && self.age >= MAX_FLIGHT_TICKS)
            || self.pos[1] < -64.0
    }

    /// Whether the player box `player` touches this stuck arrow (pickup).
    pub fn touches(&self, player: &Aabb) -> bool {
        let r = ARROW_SIZE / 2.0;
        let own = Aabb {
            min: [self.pos[0] - r, self.pos[1], self.pos[2] - r],
            max: [self.pos[0] + r, self.pos[1] + ARROW_SIZE, self.pos[2] + r],
        };
        let grown = Aabb {
            min: [
                player.min[0] - 1.0,
                player.min[1] - 0.5,
                player.min[2] - 1.0,
            ],
            max: [
                player.max[0] + 1.0,
                player.max[1] + 0.5,
                player.max[2] + 1.0,
            ],
        };
        own.intersects(&grown)
    }

    /// One tick of flight against the world, the player's box (`None` when it cannot be
    /// hit) and `mobs`. On an entity hit the caller applies [`Projectile::damage`] and removes
    /// the arrow; on a block hit the arrow is stuck in place.
    pub fn tick(&mut self, world: &mut World, player: Option<&Aabb>, mobs: &[Mob]) -> ArrowHit {
        self.age += 1;
        if let Some(c) = self.stuck_in {
            if world.get(c[0], c[1], c[2]).is_solid() {
                self.stuck_ticks += 1;
                return ArrowHit::None;
            }
            // The block went away: fall again.
            self.stuck_in = None;
            self.vel = [0.0; 3];
        }
        let len = norm(self.vel);
        let mut hit = ArrowHit::None;
        if len > 1e-9 {
            let dir = self.vel.map(|v| v / len);
            let mut best = len;
            let block = physics::raycast(world, self.pos, dir, len, |b| b.is_solid());
            if let Some(h) = block {
                let t = physics::ray_aabb(
                    self.pos,
                    dir,
                    &Aabb::block(h.pos[0], h.pos[1], h.pos[2]),
                    len,
                )
                .unwrap_or(0.0);
                if t <= len {
                    best = t;
                    hit = ArrowHit::Block(h.pos);
                }
            }
            let grace = self.age <= OWNER_GRACE_TICKS;
            if let Some(p) = player {
                if !(grace && self.shooter == Shooter::Player) {
                    if let Some(t) = physics::ray_aabb(self.pos, dir, &inflate(p), best) {
                        if t <= best {
                            best = t;
                            hit = ArrowHit::Player;
                        }
                    }
                }
            }
            for (i, m) in mobs.iter().enumerate() {
                if grace && matches!(self.shooter, Shooter::Mob { uid, .. } if uid == m.uid) {
                    continue;
                }
                if let Some(t) = physics::ray_aabb(self.pos, dir, &inflate(&m.body.aabb()), best) {
                    if t < best || (t <= best && !matches!(hit, ArrowHit::Mob(_))) {
                        best = t;
                        hit = ArrowHit::Mob(i);
                    }
                }
            }
            if let ArrowHit::Block(c) = hit {
                // Stop at the face, backed off 0.05 along the flight (`onHitBlock`).
                let back = (best - 0.05).max(0.0);
                for (p, d) in self.pos.iter_mut().zip(dir) {
                    *p += d * back;
                }
                self.vel = [0.0; 3];
                self.stuck_in = Some(c);
                self.crit = false;
                return hit;
            }
            if hit != ArrowHit::None {
                return hit;
            }
        }
        for (p, v) in self.pos.iter_mut().zip(self.vel) {
            *p += v;
        }
        let cell = self.pos.map(|v| v.floor() as i32);
        let drag = if world.get(cell[0], cell[1], cell[2]) == crate::block::Block::Water {
            ARROW_WATER_DRAG
        } else {
            ARROW_DRAG
        };
        self.vel = self.vel.map(|v| v * drag);
        self.vel[1] -= ARROW_GRAVITY;
        self.facing = unit_or(self.vel, self.facing);
        ArrowHit::None
    }
}

/// `v` normalised, or `fallback` normalised when `v` is (nearly) zero; +z if both are.
fn unit_or(v: [f64; 3], fallback: [f64; 3]) -> [f64; 3] {
    for d in [v, fallback] {
        let n = norm(d);
        if n > 1e-9 {
            return d.map(|x| x / n);
        }
    }
    [0.0, 0.0, 1.0]
}

fn inflate(b: &Aabb) -> Aabb {
    Aabb {
        min: b.min.map(|v| v - HIT_INFLATE),
        max: b.max.map(|v| v + HIT_INFLATE),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bow_power_follows_the_charge_curve() {
        assert!(bow_power(2) < 0.1);
        assert!(bow_power(3) >= 0.1);
        assert!((bow_power(10) - (0.25 + 1.0) / 3.0).abs() < 1e-12);
        assert_eq!(bow_power(20), 1.0);
        assert_eq!(bow_power(100), 1.0);
    }

    #[test]
    fn full_power_base_damage_is_six_before_the_critical() {
        // |v| = 3 → ceil(3 · 2) = 6; a critical adds 0..=4.
        let mut rng = Rng::new(3);
        let mut p = Projectile::from_bow([0.0; 3], [0.0, 0.0, 1.0], 1.0, [0.0; 3], true, &mut rng);
        p.vel = [0.0, 0.0, 3.0];
        for _ in 0..50 {
            let d = p.damage(&mut rng);
            assert!((6.0..=10.0).contains(&d), "{d}");
        }
        p.crit = false;
        assert_eq!(p.damage(&mut rng), 6.0);
    }

    #[test]
    fn gaussian_has_unit_spread() {
        let mut rng = Rng::new(9);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }
}
