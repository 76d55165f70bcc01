//! Mobs: boxes with health that use the same physics as the player. Passive mobs wander with
//! seeded randomness; hostile ones chase and attack the player.
//!
//! Values from the Minecraft Wiki (Java Edition): health sheep 8, cow 10, pig 10, chicken 4;
//! boxes sheep 0.9×1.3, cow 0.9×1.4, pig 0.9×0.9, chicken 0.4×0.7; movement-speed attribute
//! 0.23 (sheep), 0.2 (cow), 0.25 (pig, chicken). The wander AI is a simplified
//! `RandomStrollGoal`: with chance 1/120 per tick pick a random heading and walk 20–60 ticks,
//! jumping when blocked.
//!
//! Hostile AI (Java 1.16 goals, normal difficulty; see [`Mob::tick`]):
//! - Targeting (`NearestAttackableTargetGoal`, must see): a mob without a target checks, with
//!   chance 1/10 per tick, whether the player is within its follow range (zombie 35, skeleton
//!   and spider 16 blocks; the `generic.follow_range` attribute) and in line of sight (block
//!   raycast eye to eye). It keeps the target until the player leaves the follow range.
//! - Movement: turns toward the player at most 90°/tick (`MoveControl`) and walks at its
//!   speed attribute (the mob's input is the speed itself, so acceleration is `speed²` as in
//!   `Mob.setSpeed`), jumping when blocked; no path finding (straight line).
//! - Zombie, spider (`MeleeAttackGoal`): attack when the feet-to-feet squared distance is at
//!   most `(2·width)² + target_width` (the spider's `SpiderAttackGoal` uses `4 + target_width`),
//!   then wait 20 ticks; damage 3 (zombie) and 2 (spider), the `generic.attack_damage`
//!   attribute, unchanged on normal. Spiders are hostile at any light level here: there is no
//!   day/night cycle, so their daylight neutrality is not modelled.
//! - Skeleton (`RangedBowAttackGoal`, radius 15): approaches until within 15 blocks and seen,
//!   then strafes (forward/back ±0.5, sideways ±0.5, each flipped with chance 0.3 every 20
//!   ticks; backs off inside 7.5 blocks, closes in beyond 13), and shoots at the player every
//!   20–40 ticks (seeded; vanilla 1.16 normal is a 20-tick draw plus a 40-tick wait) while
//!   within 15 blocks and in sight (see [`crate::projectile`]).
//!
//! Not modelled: breeding, panic, fall damage of mobs, chicken glide, spider leaping and
//! climbing, knockback on mobs, invulnerability ticks of mobs, burning in daylight.

use crate::item::Item;
use crate::physics::{self, Aabb, Body, MoveInput};
use crate::projectile::{Projectile, Shooter};
use crate::rng::Rng;
use crate::world::World;

/// Mob bodies carry `speed attribute × BODY_SPEED_SCALE` (see [`Mob::new`]).
pub const BODY_SPEED_SCALE: f64 = 0.4;
/// Ticks between melee attacks (`MeleeAttackGoal.resetAttackCooldown`).
pub const MELEE_COOLDOWN: u32 = 20;
/// Skeleton shooting range (`RangedBowAttackGoal` attack radius).
pub const SKELETON_RANGE: f64 = 15.0;
/// Most a mob turns per tick (`MoveControl`, `rotlerp(.., 90)`).
pub const MAX_TURN: f64 = 90.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum MobKind {
    Sheep,
    Cow,
    Pig,
    Chicken,
    Llama,
    Cat,
    Horse,
    Wolf,
    Rabbit,
    Zombie,
    Skeleton,
    Spider,
}

impl MobKind {
    pub const ALL: [MobKind; 12] = [
        MobKind::Sheep,
        MobKind::Cow,
        MobKind::Pig,
        MobKind::Chicken,
        MobKind::Llama,
        MobKind::Cat,
        MobKind::Horse,
        MobKind::Wolf,
        MobKind::Rabbit,
        MobKind::Zombie,
        MobKind::Skeleton,
        MobKind::Spider,
    ];
    /// The animals of the paper's task generator (they wander, never attack).
    pub const PASSIVE: [MobKind; 9] = [
        MobKind::Sheep,
        MobKind::Cow,
        MobKind::Pig,
        MobKind::Chicken,
        MobKind::Llama,
        MobKind::Cat,
        MobKind::Horse,
        MobKind::Wolf,
        MobKind::Rabbit,
    ];
    /// Monsters that chase and attack the player.
    pub const HOSTILE: [MobKind; 3] = [MobKind::Zombie, MobKind::Skeleton, MobKind::Spider];

    pub fn is_hostile(self) -> bool {
        matches!(self, MobKind::Zombie | MobKind::Skeleton | MobKind::Spider)
    }

    /// The name `/summon` takes (Minecraft's entity id without `minecraft:`).
    pub fn name(self) -> &'static str {
        match self {
            MobKind::Sheep => "sheep",
            MobKind::Cow => "cow",
            MobKind::Pig => "pig",
            MobKind::Chicken => "chicken",
            MobKind::Llama => "llama",
            MobKind::Cat => "cat",
            MobKind::Horse => "horse",
            MobKind::Wolf => "wolf",
            MobKind::Rabbit => "rabbit",
            MobKind::Zombie => "zombie",
            MobKind::Skeleton => "skeleton",
            MobKind::Spider => "spider",
        }
    }

    /// Inverse of [`MobKind::name`] (also accepts a `minecraft:` prefix).
    pub fn from_name(name: &str) -> Option<MobKind> {
        let name = name.strip_prefix("minecraft:").unwrap_or(name);
        MobKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Maximum health in half-hearts (Java Edition 1.16; llama and horse, whose health is
    /// random in 15–30, use the middle, 22).
    pub fn max_health(self) -> f32 {
        match self {
            MobKind::Sheep | MobKind::Wolf => 8.0,
            MobKind::Cow | MobKind::Pig | MobKind::Cat => 10.0,
            MobKind::Chicken => 4.0,
            MobKind::Llama | MobKind::Horse => 22.0,
            MobKind::Rabbit => 3.0,
            MobKind::Zombie | MobKind::Skeleton => 20.0,
            MobKind::Spider => 16.0,
        }
    }
    /// `(width, height)` of the box.
    pub fn size(self) -> (f64, f64) {
        match self {
            MobKind::Sheep => (0.9, 1.3),
            MobKind::Cow => (0.9, 1.4),
            MobKind::Pig => (0.9, 0.9),
            MobKind::Chicken => (0.4, 0.7),
            MobKind::Llama => (0.9, 1.87),
            MobKind::Cat => (0.6, 0.7),
            MobKind::Horse => (1.3965, 1.6),
            MobKind::Wolf => (0.6, 0.85),
            MobKind::Rabbit => (0.4, 0.5),
            MobKind::Zombie => (0.6, 1.95),
            MobKind::Skeleton => (0.6, 1.99),
            MobKind::Spider => (1.4, 0.9),
        }
    }
    /// The movement-speed attribute (horse: the middle of its random 0.1125–0.3375).
    pub fn speed(self) -> f64 {
        match self {
            MobKind::Sheep | MobKind::Zombie => 0.23,
            MobKind::Cow => 0.2,
            MobKind::Pig | MobKind::Chicken | MobKind::Skeleton => 0.25,
            MobKind::Llama => 0.175,
            MobKind::Horse => 0.225,
            MobKind::Cat | MobKind::Wolf | MobKind::Rabbit | MobKind::Spider => 0.3,
        }
    }

    /// Blocks within which a hostile mob targets the player (`generic.follow_range`).
    pub fn follow_range(self) -> f64 {
        match self {
            MobKind::Zombie => 35.0,
            _ => 16.0,
        }
    }

    /// Melee damage on normal difficulty (`generic.attack_damage`); `None` when it does not
    /// attack in melee.
    pub fn melee_damage(self) -> Option<f32> {
        match self {
            MobKind::Zombie => Some(3.0),
            MobKind::Spider => Some(2.0),
            _ => None,
        }
    }

    /// Squared melee reach against a target of width `target_width`.
    pub fn melee_reach_sqr(self, target_width: f64) -> f64 {
        match self {
            // `SpiderAttackGoal.getAttackReachSqr`.
            MobKind::Spider => 4.0 + target_width,
            _ => {
                let w2 = 2.0 * self.size().0;
                w2 * w2 + target_width
            }
        }
    }

    /// Eye height above the feet (zombie and skeleton 1.74, spider 0.65; others use the
    /// default 0.85 · height).
    pub fn eye_height(self) -> f64 {
        match self {
            MobKind::Zombie | MobKind::Skeleton => 1.74,
            MobKind::Spider => 0.65,
            k => 0.85 * k.size().1,
        }
    }

    /// What it drops when the player kills it, without Looting (Minecraft Wiki, "Drops" of
    /// each mob): sheep 1 wool + 1–2 mutton; cow 0–2 leather + 1–3 beef; pig 1–3 porkchop;
    /// chicken 0–2 feathers + 1 chicken; llama, horse 0–2 leather; cat 0–2 string; rabbit 0–1
    /// hide + 0–1 rabbit + rabbit's foot 10%; zombie 0–2 rotten flesh (the rare 2.5% iron,
    /// carrot, potato are left out); skeleton 0–2 bones + 0–2 arrows; spider 0–2 string +
    /// spider eye 1/3; wolf nothing. Entries with count 0 are empty.
    pub fn drops(self, rng: &mut Rng) -> [(Item, u32); 3] {
        let mut n = |lo: u64, hi: u64| (lo + rng.below(hi - lo + 1)) as u32;
        let none = (Item::Stick, 0);
        match self {
            MobKind::Sheep => [(Item::Wool, 1), (Item::Mutton, n(1, 2)), none],
            MobKind::Cow => [(Item::Leather, n(0, 2)), (Item::Beef, n(1, 3)), none],
            MobKind::Pig => [(Item::Porkchop, n(1, 3)), none, none],
            MobKind::Chicken => [(Item::Feather, n(0, 2)), (Item::Chicken, 1), none],
            MobKind::Llama | MobKind::Horse => [(Item::Leather, n(0, 2)), none, none],
            MobKind::Cat => [(Item::String, n(0, 2)), none, none],
            MobKind::Wolf => [none, none, none],
            MobKind::Rabbit => [
                (Item::RabbitHide, n(0, 1)),
                (Item::Rabbit, n(0, 1)),
                (Item::RabbitFoot, (n(0, 9) == 0) as u32),
            ],
            MobKind::Zombie => [(Item::RottenFlesh, n(0, 2)), none, none],
            MobKind::Skeleton => [(Item::Bone, n(0, 2)), (Item::Arrow, n(0, 2)), none],
            MobKind::Spider => [
                (Item::String, n(0, 2)),
                (Item::SpiderEye, (n(0, 2) == 0) as u32),
                none,
            ],
        }
    }
}

/// What a hostile mob sees of the player this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub feet: [f64; 3],
    pub eye: [f64; 3],
    pub width: f64,
    pub height: f64,
}

/// The attack a mob makes this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Attack {
    None,
    /// Melee hit on the target for this much damage.
    Melee(f32),
    /// An arrow to add to the world.
    Shoot(Projectile),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mob {
    pub kind: MobKind,
    pub body: Body,
    pub health: f32,
    /// Whether the wander AI runs (tests turn it off to keep a target still). Hostile mobs
    /// still chase a target without it.
    pub wander: bool,
    /// Stable id given by the env (`Env::summon`, reset, or on the next step for a mob pushed
    /// into `env.mobs` directly); 0 means "not assigned yet". Indices into `env.mobs` shift
    /// when mobs die; uids do not.
    pub uid: u32,
    /// Whether a hostile mob has the player as its target.
    pub targeting: bool,
    /// Ticks until the next melee hit or shot.
    pub attack_cooldown: u32,
    walk_ticks: u32,
    blocked: bool,
    /// Skeleton strafing state (`RangedBowAttackGoal`): ticks, direction flags, and the
    /// seen/unseen tick counter.
    strafe_ticks: i32,
    strafe_clockwise: bool,
    strafe_backwards: bool,
    see_time: i32,
    /// Ticks left of `invulnerableTime` (20 after a full hit) and that hit's damage.
    pub invulnerable: u32,
    pub last_hurt: f32,
}

/// A skeleton's bow draw and the wait after a shot, ticks (normal difficulty).
pub const SKELETON_DRAW_TICKS: u32 = 20;
pub const SKELETON_INTERVAL_TICKS: u32 = 40;

impl Mob {
    pub fn new(kind: MobKind, pos: [f64; 3]) -> Self {
        let (w, h) = kind.size();
        // The body's speed is the attribute × BODY_SPEED_SCALE; `walk` feeds the matching
        // input so the acceleration is vanilla's (a cow walks 1.73 b/s, a zombie 2.28 b/s:
        // 4.317 · speed² / 0.1).
        let body = Body {
            width: w,
            height: h,
            speed: kind.speed() * BODY_SPEED_SCALE,
            ..Body::player(pos)
        };
        Mob {
            kind,
            body,
            health: kind.max_health(),
            wander: true,
            uid: 0,
            targeting: false,
            attack_cooldown: 0,
            walk_ticks: 0,
            blocked: false,
            strafe_ticks: -1,
            strafe_clockwise: false,
            strafe_backwards: false,
            see_time: 0,
            invulnerable: 0,
            last_hurt: 0.0,
        }
    }

    pub fn eye(&self) -> [f64; 3] {
        let p = self.body.pos;
        [p[0], p[1] + self.kind.eye_height(), p[2]]
    }

    /// Takes `amount` of damage with Minecraft's hurt rule (`LivingEntity.hurt`): a full hit
    /// starts 20 ticks of `invulnerableTime`; within its first 10 ticks a further hit deals
    /// only what it exceeds the last one by (nothing if it is not stronger). Returns the damage
    /// dealt.
    pub fn hurt(&mut self, amount: f32) -> f32 {
        if amount <= 0.0 || self.is_dead() {
            return 0.0;
        }
        let rule = crate::player::hurt_rule(&mut self.invulnerable, &mut self.last_hurt, amount);
        let Some((dealt, _)) = rule else {
            return 0.0;
        };
        self.health -= dealt;
        dealt
    }

    pub fn is_dead(&self) -> bool {
        self.health <= 0.0
    }

    /// One tick of AI and movement. `target` is the player while it can be attacked (alive);
    /// passive mobs ignore it. Returns the attack made this tick, which the env applies.
    pub fn tick(&mut self, world: &mut World, rng: &mut Rng, target: Option<&Target>) -> Attack {
        self.invulnerable = self.invulnerable.saturating_sub(1);
        let target = target.filter(|_| self.kind.is_hostile());
        let Some(t) = target.filter(|t| self.acquire(world, rng, t)) else {
            self.targeting = false;
            self.wander_tick(world, rng);
            return Attack::None;
        };
        self.attack_cooldown = self.attack_cooldown.saturating_sub(1);
        self.face(t.feet);
        let d = [0, 1, 2].map(|a| t.feet[a] - self.body.pos[a]);
        let dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (mut forward, mut strafe) = (1.0, 0.0);
        let mut attack = Attack::None;
        if let Some(damage) = self.kind.melee_damage() {
            // Stop once the boxes touch (there is no entity push here).
            let touch = (self.body.width + t.width) / 2.0 + 0.05;
            if d[0] * d[0] + d[2] * d[2] <= touch * touch {
                forward = 0.0;
            }
            if dist2 <= self.kind.melee_reach_sqr(t.width) && self.attack_cooldown == 0 {
                self.attack_cooldown = MELEE_COOLDOWN;
                attack = Attack::Melee(damage);
            }
        } else {
            let seen = line_of_sight(world, self.eye(), t.eye);
            if seen != (self.see_time > 0) {
                self.see_time = 0;
            }
            self.see_time += if seen { 1 } else { -1 };
            let range2 = SKELETON_RANGE * SKELETON_RANGE;
            if dist2 <= range2 && self.see_time >= 20 {
                self.strafe_ticks += 1;
                if self.strafe_ticks >= 20 {
                    if rng.next_f64() < 0.3 {
                        self.strafe_clockwise = !self.strafe_clockwise;
                    }
                    if rng.next_f64() < 0.3 {
                        self.strafe_backwards = !self.strafe_backwards;
                    }
                    self.strafe_ticks = 0;
                }
                if dist2 > range2 * 0.75 {
                    self.strafe_backwards = false;
                } else if dist2 < range2 * 0.25 {
                    self.strafe_backwards = true;
                }
                forward = if self.strafe_backwards { -0.5 } else { 0.5 };
                strafe = if self.strafe_clockwise { 0.5 } else { -0.5 };
            } else {
                self.strafe_ticks = -1;
            }
            if self.attack_cooldown == 0 && dist2 <= range2 && seen {
                // `RangedBowAttackGoal` on normal difficulty: a 20-tick draw, then the
                // 40-tick `attackIntervalMin` (`AbstractSkeleton.reassessWeaponGoal`).
                self.attack_cooldown = SKELETON_DRAW_TICKS + SKELETON_INTERVAL_TICKS;
                let shooter = Shooter::Mob {
                    uid: self.uid,
                    kind: self.kind,
                };
                let p = Projectile::from_skeleton(shooter, self.eye(), t.feet, t.height, rng);
                attack = Attack::Shoot(p);
            }
        }
        self.walk(world, forward, strafe);
        attack
    }

    /// Keeps or takes the player as the target (see the module docs).
    fn acquire(&mut self, world: &mut World, rng: &mut Rng, t: &Target) -> bool {
        let d = [0, 1, 2].map(|a| t.feet[a] - self.body.pos[a]);
        let dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let range = self.kind.follow_range();
        if dist2 > range * range {
            return false;
        }
        if !self.targeting && rng.below(10) == 0 && line_of_sight(world, self.eye(), t.eye) {
            self.targeting = true;
            // Melee may hit at once (`MeleeAttackGoal.start`); a bow is drawn for 20 ticks first.
            self.attack_cooldown = if self.kind.melee_damage().is_some() {
                0
            } else {
                20
            };
            self.see_time = 0;
            self.strafe_ticks = -1;
        }
        self.targeting
    }

    /// Turns the body toward `p`, at most [`MAX_TURN`] degrees.
    fn face(&mut self, p: [f64; 3]) {
        let (dx, dz) = (p[0] - self.body.pos[0], p[2] - self.body.pos[2]);
        if dx * dx + dz * dz < 1e-12 {
            return;
        }
        let want = (-dx).atan2(dz).to_degrees();
        let delta = (want - self.body.yaw + 180.0).rem_euclid(360.0) - 180.0;
        self.body.turn(0.0, delta.clamp(-MAX_TURN, MAX_TURN));
    }

    /// Moves with the mob's own input (`forward`, `strafe` as fractions of its speed),
    /// jumping when the last walking tick was blocked.
    fn walk(&mut self, world: &mut World, forward: f64, strafe: f64) {
        // Mob input is the speed attribute itself (`Mob.setSpeed`), scaled by 0.98 like every
        // living entity's (`LivingEntity.aiStep`), so accel ∝ 0.98 · speed²; the body speed is
        // speed · BODY_SPEED_SCALE and physics applies the 0.98.
        let k = self.kind.speed() / BODY_SPEED_SCALE;
        let walking = forward != 0.0 || strafe != 0.0;
        let before = self.body.pos;
        let input = MoveInput {
            forward: (forward * k).clamp(-1.0, 1.0),
            strafe: (strafe * k).clamp(-1.0, 1.0),
            jump: self.blocked,
            ..MoveInput::default()
        };
        physics::tick(world, &mut self.body, &input);
        let moved = (self.body.pos[0] - before[0]).abs() + (self.body.pos[2] - before[2]).abs();
        self.blocked = walking && moved < 1e-4 && self.body.on_ground;
    }

    /// One tick of wandering.
    fn wander_tick(&mut self, world: &mut World, rng: &mut Rng) {
        if self.wander && self.walk_ticks == 0 && rng.below(120) == 0 {
            self.body.yaw = rng.range_f64(-180.0, 180.0);
            self.walk_ticks = 20 + rng.below(41) as u32;
        }
        let walking = self.walk_ticks > 0;
        self.walk_ticks = self.walk_ticks.saturating_sub(1);
        // `RandomStrollGoal` walks at speed modifier 1.0: the same input as a chase.
        self.walk(world, if walking { 1.0 } else { 0.0 }, 0.0);
    }
}

/// Whether no solid block lies on the segment `from → to` (`LivingEntity.canSee`).
pub fn line_of_sight(world: &mut World, from: [f64; 3], to: [f64; 3]) -> bool {
    let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len < 1e-9 {
        return true;
    }
    let dir = d.map(|v| v / len);
    match physics::raycast(world, from, dir, len, |b| b.is_solid()) {
        None => true,
        // The last cell may only be touched past `to`: check where the ray enters it.
        Some(h) => {
            physics::ray_aabb(from, dir, &Aabb::block(h.pos[0], h.pos[1], h.pos[2]), len).is_none()
        }
    }
}
