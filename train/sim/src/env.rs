//! The environment loop: `Env::new(seed, config)`, `reset()`, `step(&Action)`, and `VecEnv`
//! stepping many envs on a pool of worker threads.
//!
//! Tick order follows the Minecraft client: hotbar and screen keys, camera, then attack/use
//! (targets picked with the pose before moving; releasing a drawn bow fires), then player
//! movement and fall damage, then mobs (hostile ones attack), then arrows.
//!
//! Combat: the player has 20 health (see [`crate::player`]); `terminated` is true once it is
//! 0, and a dead player's actions are ignored. Mobs killed by the player (melee or the
//! player's arrows) put their drops ([`MobKind::drops`]) straight into the inventory with
//! `Pickup` events, as mining drops do, and record `KillEntity`; mobs killed otherwise (a
//! skeleton's arrow, `kill`) drop nothing.
//!
//! Observations: [`Observer`] is the hook: a renderer implements it and is called through
//! [`Env::observe`] after `reset`/`step` with read access to the world and the player, so the
//! env itself stays renderer-agnostic. [`crate::pixel_env::PixelEnv`] pairs an env with a
//! renderer and returns the frame (RGB, optionally the id buffer) from `reset`/`step`.

use crate::block::{Block, ToolKind};
use crate::item::Item;
use crate::mob::{Attack, Mob, MobKind, Target};
use crate::physics::{self, Aabb};
use crate::player::{tenths, Player};
use crate::projectile::{ArrowHit, Projectile, Shooter};
use crate::rng::Rng;
use crate::workers::Workers;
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
    /// Use opened an interactive block's screen (crafting table, furnace, chest, anvil).
    InteractBlock {
        block: Block,
        pos: [i32; 3],
    },
    /// The player broke the block at `pos`.
    MineBlock {
        block: Block,
        pos: [i32; 3],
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
    /// The player killed the mob with this uid, by melee or with one of its arrows.
    KillEntity {
        mob: MobKind,
        uid: u32,
        by: KillCause,
    },
    /// The held tool wore out and vanished.
    BreakItem {
        item: Item,
    },
    /// The player lost health; `amount` in tenths of a point (half-heart).
    PlayerHurt {
        source: DamageSource,
        amount: u32,
    },
    /// The player's health reached 0 (the step returns `terminated`).
    PlayerDeath {
        source: DamageSource,
    },
    /// A mob lost health to the player or an arrow; `amount` in tenths of a point.
    EntityHurt {
        mob: MobKind,
        uid: u32,
        amount: u32,
    },
}

/// How the player killed a mob.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum KillCause {
    Melee,
    Arrow,
}

/// What hurt the player.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DamageSource {
    /// A melee hit.
    Mob(MobKind),
    /// An arrow, with the shooter's kind (`None`: the player's own arrow).
    Arrow(Option<MobKind>),
    Fall,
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
    /// Player health, 0..=20.
    pub health: f32,
}

/// A step's outcome. There is no reward here: the simulator knows no task. Tasks (and their
/// outcome rewards, which may need state such as the target's identity or the rendered
/// frame) wrap the env, as `rocket-tasks`' `TaskEnv` does.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

#[derive(Clone, Copy, Debug)]
pub struct EnvConfig {
    pub gen: GenKind,
    /// Episode length in ticks; the step reaching it returns `truncated`.
    pub max_steps: u32,
    /// `spreadplayers` radius around (0, 0) for the spawn.
    pub spawn_radius: f64,
    /// Passive mobs spawned around the player at reset (cycling through `MobKind::PASSIVE`).
    pub mobs: usize,
    /// Hostile mobs spawned around the player at reset (cycling through `MobKind::HOSTILE`).
    pub hostile_mobs: usize,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            gen: GenKind::Default,
            max_steps: 36_000,
            spawn_radius: 64.0,
            mobs: 0,
            hostile_mobs: 0,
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
    fn observe(
        &mut self,
        world: &World,
        player: &Player,
        mobs: &[Mob],
        arrows: &[Projectile],
    ) -> Self::Obs;
}

/// One simulated world and player.
#[derive(Clone, Debug)]
pub struct Env {
    pub seed: u64,
    pub config: EnvConfig,
    pub world: World,
    pub player: Player,
    pub mobs: Vec<Mob>,
    /// Arrows in flight or stuck; stepped after the player and mobs.
    pub projectiles: Vec<Projectile>,
    pub rng: Rng,
    pub steps: u32,
    /// The next [`Mob::uid`] to hand out (uids start at 1).
    pub next_uid: u32,
    /// Whether attack was held on the last tick (entities are hit on the press).
    attack_key: bool,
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
            projectiles: Vec::new(),
            rng: Rng::new(seed),
            steps: 0,
            next_uid: 1,
            attack_key: false,
            events: Vec::new(),
        };
        env.reset();
        env
    }

    /// Switches to `seed` and resets: a new world, spawn and mobs (episodes that differ).
    pub fn reset_seed(&mut self, seed: u64) -> Info {
        self.seed = seed;
        self.reset()
    }

    /// A fresh world from `seed` with nothing in it yet: no mobs, no arrows, an empty
    /// inventory, step 0, uids from 1, and the player at `(0.5, 0, 0.5)` in the air (nothing
    /// is generated: teleport it where it belongs). For callers that build the scene
    /// themselves, such as a task replaying its record; the rng is seeded from `seed` as in
    /// [`Env::reset`], so the same seed and the same setup give the same episode.
    pub fn reset_blank(&mut self, seed: u64) {
        self.seed = seed;
        self.world = World::new(WorldGen {
            seed: self.seed,
            kind: self.config.gen,
        });
        self.rng = Rng::new(self.seed ^ 0x0053_5041_574e);
        self.steps = 0;
        self.events.clear();
        self.mobs.clear();
        self.projectiles.clear();
        self.next_uid = 1;
        self.attack_key = false;
        self.player = Player::new([0.5, 0.0, 0.5]);
    }

    /// Fresh world from the seed, player spread near the origin, empty inventory.
    pub fn reset(&mut self) -> Info {
        self.reset_blank(self.seed);
        let r = self.config.spawn_radius;
        let spawn = self
            .world
            .spreadplayers(0.0, 0.0, r, &mut self.rng)
            .unwrap_or_else(|| {
                let y = self.world.top_y(0, 0) + 1;
                [0.5, y as f64, 0.5]
            });
        self.teleport(spawn[0], spawn[1], spawn[2], 0.0, 0.0);
        let passive = (0..self.config.mobs).map(|i| MobKind::PASSIVE[i % MobKind::PASSIVE.len()]);
        let hostile =
            (0..self.config.hostile_mobs).map(|i| MobKind::HOSTILE[i % MobKind::HOSTILE.len()]);
        for kind in passive.chain(hostile) {
            if let Some(p) = self
                .world
                .spreadplayers(spawn[0], spawn[2], 16.0, &mut self.rng)
            {
                self.summon(kind, p);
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
            health: self.player.health,
        }
    }

    /// Arrows in flight or stuck in blocks.
    pub fn projectiles(&self) -> &[Projectile] {
        &self.projectiles
    }

    /// Hands out uids to mobs that were pushed into `mobs` directly.
    fn assign_uids(&mut self) {
        for m in &mut self.mobs {
            if m.uid == 0 {
                m.uid = self.next_uid;
                self.next_uid += 1;
            }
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
        self.assign_uids();
        self.player.tick_timers();
        let alive = !self.player.is_dead();
        let active = alive && self.player.apply_controls(a);
        let attack_pressed = a.attack && !self.attack_key;
        self.attack_key = a.attack && active;
        self.player.attack_cooldown = self.player.attack_cooldown.saturating_sub(1);
        if active {
            let hit = self.player.target(&mut self.world);
            let block_dist = hit.map_or(f64::INFINITY, |h| {
                let block = self.world.get(h.pos[0], h.pos[1], h.pos[2]);
                let (min, max) = block.bounds_at(h.pos[0], h.pos[1], h.pos[2]);
                let b = Aabb { min, max };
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
                    // Clears block progress. Entities are hit on the press only
                    // (`Minecraft.startAttack`; holding the key only keeps mining blocks).
                    self.player
                        .mine(&mut self.world, false, None, &mut self.events);
                    if attack_pressed {
                        self.hit_mob(i);
                    }
                }
                _ => self
                    .player
                    .mine(&mut self.world, a.attack, hit, &mut self.events),
            }
            let opened =
                self.player
                    .interact(&mut self.world, a.use_, a.sneak, hit, &mut self.events);
            if !opened {
                self.player
                    .use_item(&mut self.world, a.use_, hit, &self.mobs, &mut self.events);
                if let Some(power) = self.player.bow(a.use_) {
                    let arrow = self.player.shoot(power, &mut self.rng, &mut self.events);
                    self.projectiles.push(arrow);
                }
            }
            self.player.drop_item(a.drop, &mut self.events);
        }
        if !active {
            self.player.bow_draw = 0;
            self.player
                .mine(&mut self.world, false, None, &mut self.events);
        }
        let input = if active {
            self.player.input_for(a)
        } else {
            Default::default()
        };
        let y0 = self.player.body.pos[1];
        physics::tick(&mut self.world, &mut self.player.body, &input);
        let dy = self.player.body.pos[1] - y0;
        if let Some(d) = self.player.update_fall(&mut self.world, dy) {
            self.player
                .hurt(d, DamageSource::Fall, None, &mut self.events);
        }
        self.tick_mobs();
        self.tick_projectiles();
        self.steps += 1;
        StepResult {
            terminated: self.player.is_dead(),
            truncated: self.steps >= self.config.max_steps,
            info: self.info(),
        }
    }

    fn player_target(&self) -> Option<Target> {
        let p = &self.player;
        (!p.is_dead()).then(|| Target {
            feet: p.body.pos,
            eye: p.eye(),
            width: p.body.width,
            height: p.body.height,
        })
    }

    fn tick_mobs(&mut self) {
        for i in 0..self.mobs.len() {
            let target = self.player_target();
            let m = &mut self.mobs[i];
            match m.tick(&mut self.world, &mut self.rng, target.as_ref()) {
                Attack::None => {}
                Attack::Melee(damage) => {
                    let (kind, from) = (m.kind, m.body.pos);
                    self.player.hurt(
                        damage,
                        DamageSource::Mob(kind),
                        Some(from),
                        &mut self.events,
                    );
                }
                Attack::Shoot(p) => self.projectiles.push(p),
            }
        }
    }

    fn tick_projectiles(&mut self) {
        let mut i = 0;
        while i < self.projectiles.len() {
            let player_box = (!self.player.is_dead()).then(|| self.player.body.aabb());
            let p = &mut self.projectiles[i];
            let hit = p.tick(&mut self.world, player_box.as_ref(), &self.mobs);
            let p = *p;
            let remove = match hit {
                ArrowHit::None | ArrowHit::Block(_) => {
                    let picked = p.stuck_in.is_some()
                        && p.shooter == Shooter::Player
                        && player_box.is_some_and(|b| p.touches(&b))
                        && self.player.inventory.add(Item::Arrow, 1) == 1;
                    if picked {
                        self.events.push(Event::Pickup {
                            item: Item::Arrow,
                            count: 1,
                        });
                    }
                    picked || p.expired()
                }
                ArrowHit::Player => {
                    let damage = p.damage(&mut self.rng);
                    let kind = match p.shooter {
                        Shooter::Player => None,
                        Shooter::Mob { kind, .. } => Some(kind),
                    };
                    // Knocked back away from where the arrow came from.
                    let from = [0, 1, 2].map(|a| self.player.body.pos[a] - p.vel[a]);
                    self.player.hurt(
                        damage,
                        DamageSource::Arrow(kind),
                        Some(from),
                        &mut self.events,
                    );
                    true
                }
                ArrowHit::Mob(j) => {
                    let damage = p.damage(&mut self.rng);
                    self.damage_mob(
                        j,
                        damage,
                        (p.shooter == Shooter::Player).then_some(KillCause::Arrow),
                    );
                    true
                }
            };
            if remove {
                self.projectiles.remove(i);
            } else {
                i += 1;
            }
        }
    }

    /// Damages `mobs[i]`; on death removes it and, when the player killed it (`by_player`
    /// names how), gives its drops and records `KillEntity`.
    fn damage_mob(&mut self, i: usize, damage: f32, by_player: Option<KillCause>) {
        let m = &mut self.mobs[i];
        let dealt = m.hurt(damage);
        if dealt <= 0.0 {
            return;
        }
        self.events.push(Event::EntityHurt {
            mob: m.kind,
            uid: m.uid,
            amount: tenths(dealt),
        });
        if !m.is_dead() {
            return;
        }
        let (mob, uid) = (m.kind, m.uid);
        self.mobs.remove(i);
        let Some(by) = by_player else {
            return;
        };
        self.events.push(Event::KillEntity { mob, uid, by });
        for (item, n) in mob.drops(&mut self.rng) {
            if n == 0 {
                continue;
            }
            let got = self.player.inventory.add(item, n);
            if got > 0 {
                self.events.push(Event::Pickup { item, count: got });
            }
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
        self.damage_mob(i, damage, Some(KillCause::Melee));
    }

    /// Renders (or otherwise observes) the current state through `obs`.
    pub fn observe<O: Observer>(&self, obs: &mut O) -> O::Obs {
        obs.observe(&self.world, &self.player, &self.mobs, &self.projectiles)
    }

    /// Hash of the world, pose, inventory, health, mobs and arrows: equal states hash equal.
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
        let p = &self.player;
        p.health.to_bits().hash(&mut h);
        (p.invulnerable, p.last_hurt.to_bits(), p.bow_draw).hash(&mut h);
        p.fall_distance.to_bits().hash(&mut h);
        self.next_uid.hash(&mut h);
        self.attack_key.hash(&mut h);
        for m in &self.mobs {
            (m.uid, m.kind, m.targeting, m.attack_cooldown).hash(&mut h);
            m.body.pos.map(f64::to_bits).hash(&mut h);
            m.body.vel.map(f64::to_bits).hash(&mut h);
            m.body.yaw.to_bits().hash(&mut h);
            m.health.to_bits().hash(&mut h);
        }
        for a in &self.projectiles {
            a.pos.map(f64::to_bits).hash(&mut h);
            a.vel.map(f64::to_bits).hash(&mut h);
            (a.shooter, a.stuck_in, a.age, a.crit).hash(&mut h);
        }
        h.finish()
    }
}

/// Many envs stepped in parallel on a persistent pool of worker threads
/// ([`crate::workers`]); results come back in env order. Envs are not auto-reset.
#[derive(Debug)]
pub struct VecEnv {
    pub envs: Vec<Env>,
    workers: Workers,
}

impl VecEnv {
    pub fn new(seeds: &[u64], config: EnvConfig, threads: usize) -> Self {
        let envs = seeds.iter().map(|&s| Env::new(s, config)).collect();
        VecEnv {
            envs,
            workers: Workers::new(threads),
        }
    }

    /// Worker threads stepping the envs.
    pub fn threads(&self) -> usize {
        self.workers.threads()
    }

    pub fn reset(&mut self) -> Vec<Info> {
        self.envs.iter_mut().map(Env::reset).collect()
    }

    /// Steps env `i` with `actions[i]`.
    ///
    /// Panics if `actions.len()` differs from the number of envs.
    pub fn step(&mut self, actions: &[Action]) -> Vec<StepResult> {
        assert_eq!(actions.len(), self.envs.len(), "one action per env");
        self.workers.map(&mut self.envs, actions, |e, a| e.step(a))
    }
}
