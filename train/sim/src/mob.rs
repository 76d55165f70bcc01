//! Mobs: boxes with health that wander with seeded randomness and use the same
//! physics as the player.
//!
//! Values from the Minecraft Wiki (Java Edition): health sheep 8, cow 10, pig 10, chicken 4;
//! boxes sheep 0.9×1.3, cow 0.9×1.4, pig 0.9×0.9, chicken 0.4×0.7; movement-speed attribute
//! 0.23 (sheep), 0.2 (cow), 0.25 (pig, chicken). The wander AI is a simplified
//! `RandomStrollGoal`: with chance 1/120 per tick pick a random heading and walk 20–60 ticks,
//! jumping when blocked. Not modelled: drops, breeding, panic, fall damage, chicken glide.

use crate::physics::{self, Body, MoveInput};
use crate::rng::Rng;
use crate::world::World;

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
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mob {
    pub kind: MobKind,
    pub body: Body,
    pub health: f32,
    /// Whether the wander AI runs (tests turn it off to keep a target still).
    pub wander: bool,
    walk_ticks: u32,
    blocked: bool,
}

impl Mob {
    pub fn new(kind: MobKind, pos: [f64; 3]) -> Self {
        let (w, h) = kind.size();
        // Mob AI walks at speed × 1.0 modifier, but mobs accelerate with a 0.4-ish factor
        // relative to the player input; 0.4 keeps a cow near its wiki walking pace (~1.7 b/s).
        let body = Body {
            width: w,
            height: h,
            speed: kind.speed() * 0.4,
            ..Body::player(pos)
        };
        Mob {
            kind,
            body,
            health: kind.max_health(),
            wander: true,
            walk_ticks: 0,
            blocked: false,
        }
    }

    pub fn is_dead(&self) -> bool {
        self.health <= 0.0
    }

    /// One tick of wandering.
    pub fn tick(&mut self, world: &mut World, rng: &mut Rng) {
        if self.wander && self.walk_ticks == 0 && rng.below(120) == 0 {
            self.body.yaw = rng.range_f64(-180.0, 180.0);
            self.walk_ticks = 20 + rng.below(41) as u32;
        }
        let walking = self.walk_ticks > 0;
        self.walk_ticks = self.walk_ticks.saturating_sub(1);
        let before = self.body.pos;
        let input = MoveInput {
            forward: if walking { 1.0 } else { 0.0 },
            jump: self.blocked,
            ..MoveInput::default()
        };
        physics::tick(world, &mut self.body, &input);
        let moved = (self.body.pos[0] - before[0]).abs() + (self.body.pos[2] - before[2]).abs();
        self.blocked = walking && moved < 1e-4 && self.body.on_ground;
    }
}
