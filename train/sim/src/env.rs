//! The environment loop: `Env::new(seed, config)`, `reset()`, `step(&Action)`, and `VecEnv`
//! stepping many envs on scoped threads.
//!
//! Tick order follows the Minecraft client: hotbar and screen keys, camera, then attack/use
//! (targets picked with the pose before moving), then player movement, then mobs.
//!
//! Observations: pixels come later. [`Observer`] is the hook: a renderer implements it and is
//! called through [`Env::observe`] after `reset`/`step` with read access to the world and the
//! player, so the env itself stays renderer-agnostic.

use crate::block::{Block, ToolKind};
use crate::item::Item;
use crate::mob::{Mob, MobKind};
use crate::physics::{self, Aabb};
use crate::player::Player;
use crate::rng::Rng;
use crate::world::World;
use crate::worldgen::{GenKind, WorldGen};
use crate::Action;
use std::collections::BTreeMap;

/// Entity interaction range in survival (Java Edition: 3 blocks).
pub const ENTITY_REACH: f64 = 3.0;
/// Ticks between hits: attack speed 4/s by hand → 5 ticks; a sword's 1.6/s → 13 ticks. Hits
/// are only allowed at full charge, so every hit deals full damage.
pub const HAND_ATTACK_TICKS: u32 = 5;
pub const SWORD_ATTACK_TICKS: u32 = 13;

/// Something that happened during a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Event {
    MineBlock {
        block: Block,
        count: u32,
    },
    Pickup {
        item: Item,
        count: u32,
    },
    UseItem {
        item: Item,
    },
    Drop {
        item: Item,
        count: u32,
    },
    KillEntity {
        mob: MobKind,
    },
    /// The held tool wore out and vanished.
    BreakItem {
        item: Item,
    },
}

/// Player pose: feet position and view angles in degrees (see [`crate::physics`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
    pub pitch: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Info {
    pub pose: Pose,
    pub on_ground: bool,
    pub events: Vec<Event>,
    /// Total count per item.
    pub inventory: BTreeMap<Item, u32>,
    pub step: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    pub reward: f32,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

/// Task reward from a step's events; the default gives 0 (tasks plug their own in).
pub type RewardFn = fn(&[Event]) -> f32;

fn zero_reward(_: &[Event]) -> f32 {
    0.0
}

#[derive(Clone, Copy, Debug)]
pub struct EnvConfig {
    pub gen: GenKind,
    /// Episode length in ticks; the step reaching it returns `truncated`.
    pub max_steps: u32,
    /// `spreadplayers` radius around (0, 0) for the spawn.
    pub spawn_radius: f64,
    /// Passive mobs spawned around the player at reset.
    pub mobs: usize,
    pub reward: RewardFn,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            gen: GenKind::Default,
            max_steps: 36_000,
            spawn_radius: 64.0,
            mobs: 0,
            reward: zero_reward,
        }
    }
}

impl EnvConfig {
    /// Superflat world, handy for tests and physics checks.
    pub fn flat() -> Self {
        EnvConfig {
            gen: GenKind::Flat,
            ..Self::default()
        }
    }
}

/// A renderer hook (see the module docs).
pub trait Observer {
    type Obs;
    fn observe(&mut self, world: &World, player: &Player, mobs: &[Mob]) -> Self::Obs;
}

/// One simulated world and player.
#[derive(Clone, Debug)]
pub struct Env {
    pub seed: u64,
    pub config: EnvConfig,
    pub world: World,
    pub player: Player,
    pub mobs: Vec<Mob>,
    pub rng: Rng,
    pub steps: u32,
    events: Vec<Event>,
}

impl Env {
    /// Builds the env and resets it.
    pub fn new(seed: u64, config: EnvConfig) -> Self {
        let mut env = Env {
            seed,
            config,
            world: World::new(WorldGen {
                seed,
                kind: config.gen,
            }),
            player: Player::new([0.5, 0.0, 0.5]),
            mobs: Vec::new(),
            rng: Rng::new(seed),
            steps: 0,
            events: Vec::new(),
        };
        env.reset();
        env
    }

    /// Fresh world from the seed, player spread near the origin, empty inventory.
    pub fn reset(&mut self) -> Info {
        self.world = World::new(WorldGen {
            seed: self.seed,
            kind: self.config.gen,
        });
        self.rng = Rng::new(self.seed ^ 0x0053_5041_574e);
        self.steps = 0;
        self.events.clear();
        self.mobs.clear();
        self.player = Player::new([0.5, 0.0, 0.5]);
        let r = self.config.spawn_radius;
        let spawn = self
            .world
            .spreadplayers(0.0, 0.0, r, &mut self.rng)
            .unwrap_or_else(|| {
                let y = self.world.top_y(0, 0) + 1;
                [0.5, y as f64, 0.5]
            });
        self.teleport(spawn[0], spawn[1], spawn[2], 0.0, 0.0);
        for i in 0..self.config.mobs {
            let kind = MobKind::PASSIVE[i % MobKind::PASSIVE.len()];
            if let Some(p) = self
                .world
                .spreadplayers(spawn[0], spawn[2], 16.0, &mut self.rng)
            {
                self.mobs.push(Mob::new(kind, p));
            }
        }
        self.info()
    }

    /// Current info, with the events of the last step.
    pub fn info(&self) -> Info {
        let b = &self.player.body;
        Info {
            pose: Pose {
                x: b.pos[0],
                y: b.pos[1],
                z: b.pos[2],
                yaw: b.yaw,
                pitch: b.pitch,
            },
            on_ground: b.on_ground,
            events: self.events.clone(),
            inventory: self.player.inventory.summary(),
            step: self.steps,
        }
    }

    /// The mob under the crosshair within entity reach and in front of `block_dist`.
    fn targeted_mob(&self, block_dist: f64) -> Option<usize> {
        let (eye, dir) = (self.player.eye(), self.player.body.look_dir());
        let reach = ENTITY_REACH.min(block_dist);
        let mut best: Option<(usize, f64)> = None;
        for (i, m) in self.mobs.iter().enumerate() {
            if let Some(t) = physics::ray_aabb(eye, dir, &m.body.aabb(), reach) {
                if best.is_none_or(|(_, bt)| t < bt) {
                    best = Some((i, t));
                }
            }
        }
        best.map(|(i, _)| i)
    }

    /// Advances one tick (50 ms).
    pub fn step(&mut self, a: &Action) -> StepResult {
        self.events.clear();
        let active = self.player.apply_controls(a);
        self.player.attack_cooldown = self.player.attack_cooldown.saturating_sub(1);
        if active {
            let hit = self.player.target(&mut self.world);
            let block_dist = hit.map_or(f64::INFINITY, |h| {
                let b = Aabb::block(h.pos[0], h.pos[1], h.pos[2]);
                physics::ray_aabb(
                    self.player.eye(),
                    self.player.body.look_dir(),
                    &b,
                    f64::INFINITY,
                )
                .unwrap_or(0.0)
            });
            match self.targeted_mob(block_dist) {
                Some(i) if a.attack => {
                    // Clears block progress and keeps the press/hold state current.
                    self.player
                        .mine(&mut self.world, false, None, &mut self.events);
                    self.hit_mob(i);
                }
                _ => self
                    .player
                    .mine(&mut self.world, a.attack, hit, &mut self.events),
            }
            let boxes: Vec<Aabb> = self.mobs.iter().map(|m| m.body.aabb()).collect();
            self.player
                .use_item(&mut self.world, a.use_, hit, &boxes, &mut self.events);
            self.player.drop_item(a.drop, &mut self.events);
        }
        if !active {
            self.player
                .mine(&mut self.world, false, None, &mut self.events);
        }
        let input = if active {
            Player::move_input(a)
        } else {
            Default::default()
        };
        physics::tick(&mut self.world, &mut self.player.body, &input);
        for m in &mut self.mobs {
            m.tick(&mut self.world, &mut self.rng);
        }
        self.steps += 1;
        StepResult {
            reward: (self.config.reward)(&self.events),
            terminated: false,
            truncated: self.steps >= self.config.max_steps,
            info: self.info(),
        }
    }

    fn hit_mob(&mut self, i: usize) {
        if self.player.attack_cooldown > 0 {
            return;
        }
        let (damage, period) = match self.player.inventory.held() {
            Some(Item::Tool(ToolKind::Sword, tier)) => (tier.sword_damage(), SWORD_ATTACK_TICKS),
            _ => (1.0, HAND_ATTACK_TICKS),
        };
        self.player.attack_cooldown = period;
        let uses = match self.player.inventory.held() {
            Some(Item::Tool(ToolKind::Sword, _)) => 1,
            _ => 2,
        };
        if let Some(item) = self.player.inventory.wear_selected(uses) {
            self.events.push(Event::BreakItem { item });
        }
        let m = &mut self.mobs[i];
        m.health -= damage;
        if m.is_dead() {
            let mob = m.kind;
            self.mobs.remove(i);
            self.events.push(Event::KillEntity { mob });
        }
    }

    /// Renders (or otherwise observes) the current state through `obs`.
    pub fn observe<O: Observer>(&self, obs: &mut O) -> O::Obs {
        obs.observe(&self.world, &self.player, &self.mobs)
    }

    /// Hash of the world, pose and inventory: equal states hash equal.
    pub fn state_hash(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.world.content_hash().hash(&mut h);
        for v in self.player.body.pos.iter().chain(&self.player.body.vel) {
            v.to_bits().hash(&mut h);
        }
        self.player.body.yaw.to_bits().hash(&mut h);
        self.player.body.pitch.to_bits().hash(&mut h);
        self.player.inventory.hash(&mut h);
        for m in &self.mobs {
            m.body.pos.map(f64::to_bits).hash(&mut h);
            m.health.to_bits().hash(&mut h);
        }
        h.finish()
    }
}

/// Many envs stepped in parallel with `std::thread::scope`; envs are split into contiguous
/// groups, one per thread, and results come back in env order. Envs are not auto-reset.
pub struct VecEnv {
    pub envs: Vec<Env>,
    pub threads: usize,
}

impl VecEnv {
    pub fn new(seeds: &[u64], config: EnvConfig, threads: usize) -> Self {
        let envs = seeds.iter().map(|&s| Env::new(s, config)).collect();
        VecEnv {
            envs,
            threads: threads.max(1),
        }
    }

    pub fn reset(&mut self) -> Vec<Info> {
        self.envs.iter_mut().map(Env::reset).collect()
    }

    /// Steps env `i` with `actions[i]`.
    pub fn step(&mut self, actions: &[Action]) -> Vec<StepResult> {
        assert_eq!(actions.len(), self.envs.len(), "one action per env");
        let per = self.envs.len().div_ceil(self.threads).max(1);
        std::thread::scope(|s| {
            let handles: Vec<_> = self
                .envs
                .chunks_mut(per)
                .zip(actions.chunks(per))
                .map(|(envs, acts)| {
                    s.spawn(move || {
                        envs.iter_mut()
                            .zip(acts)
                            .map(|(e, a)| e.step(a))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("env thread panicked"))
                .collect()
        })
    }
}
