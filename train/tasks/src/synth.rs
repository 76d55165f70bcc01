//! Cross-view task synthesis (ROCKET-3, "Cross-View Task Synthesis Details"):
//!
//! 1. **World and spawn.** A world seed and a biome; p₀ is a safe surface spot in it.
//! 2. **Family** E, drawn from the mix, and a difficulty, drawn from the listed levels.
//! 3. **Entities** the family needs, on free surface cells within the entity range of p₀ —
//!    or, in [`SynthConfig::goal_fraction`] of tasks, on unoccluded voxels of the goal view
//!    (cells a ray from the goal camera reaches).
//! 4. **Goal view** from per-family ranges ([`ViewRanges`]): an eye-level camera on the
//!    ground, or a bird's-eye one above the entities, aimed at one of them with jitter.
//!    O_g and its id buffer are rendered at 640×360; the target is drawn among the entities
//!    the family accepts that show at least [`SynthConfig::min_pixels`] pixels with their
//!    projected centre inside their mask's bounding box (in the frame, and not hidden with
//!    only an edge showing). M_g is exactly the target's pixels.
//! 5. **Start** by `spreadplayers` around the target within the difficulty's distance d
//!    (its square and safety rule), redrawn until the horizontal start-to-target distance
//!    lies in the difficulty's band ([`Difficulty::band`]).
//! 6. **Inventory**: what the family needs, in the hotbar and selected, plus random items.
//!
//! A failed step rejects the candidate (counted in [`Rejections`]) and the task tries again
//! from step 1's spawn spot, up to [`SynthConfig::max_attempts`] times.
//!
//! **Sites.** Tasks come in sites of [`SynthConfig::tasks_per_site`] that share a world seed,
//! a biome and a neighbourhood (p₀ within [`SynthConfig::site_radius`] of the site centre),
//! so one synthesizer keeps the site's chunks and meshes warm; each task's spawns are undone
//! before the next. Everything a task draws comes from an rng seeded by `(seed, task id)`
//! and its site's from `(seed, site)`: the same arguments give the same store whatever the
//! thread count.

use crate::scene::{self, GOAL_REF_SIZE};
use crate::task::{
    horizontal_distance, Difficulty, Entity, EntityKind, Family, Goal, PoseRecord, SlotRecord,
    SpawnAt, Task, ViewKind,
};
use serde::{Deserialize, Serialize};
use voxel_sim::block::ToolKind;
use voxel_sim::item::{HOTBAR_SLOTS, SLOTS};
use voxel_sim::mob::MobKind;
use voxel_sim::physics::{raycast, EYE_HEIGHT};
use voxel_sim::render::{Camera, Renderer};
use voxel_sim::rng::{hash3, Rng};
use voxel_sim::world::CHUNK;
use voxel_sim::worldgen::SEA_LEVEL;
use voxel_sim::{Biome, Block, Item, Tier, World, WorldGen};

/// The blocks the generator places (the simulator's ores, diamond block, crafting table,
/// furnace, anvil, chest, planks and flowers).
pub const BLOCKS: [Block; 12] = [
    Block::CoalOre,
    Block::IronOre,
    Block::GoldOre,
    Block::DiamondOre,
    Block::DiamondBlock,
    Block::CraftingTable,
    Block::Furnace,
    Block::Anvil,
    Block::Chest,
    Block::Planks,
    Block::Dandelion,
    Block::Poppy,
];

/// Interactive blocks (`use` opens their screen).
pub const INTERACTIVE: [Block; 4] = [
    Block::CraftingTable,
    Block::Furnace,
    Block::Chest,
    Block::Anvil,
];

/// Goal-view ranges of one family. Distances are in blocks, angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewRanges {
    /// How many entities to spawn, `[min, max]`.
    pub entities: [u32; 2],
    /// Horizontal distance of an eye-level camera from the entity it aims at.
    pub eye_distance: [f64; 2],
    /// Height of a bird's-eye camera above the entity it aims at.
    pub birds_height: [f64; 2],
    /// Largest horizontal offset of a bird's-eye camera from that entity.
    pub birds_offset: f64,
    /// Largest yaw and pitch offset from looking straight at it.
    pub yaw_jitter: f64,
    pub pitch_jitter: f64,
}

/// One value per family.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerFamily<T> {
    pub approach: T,
    #[serde(rename = "break")]
    pub break_: T,
    pub interact: T,
    pub melee_hunt: T,
    pub archery: T,
}

impl<T> PerFamily<T> {
    pub fn get(&self, f: Family) -> &T {
        match f {
            Family::Approach => &self.approach,
            Family::Break => &self.break_,
            Family::Interact => &self.interact,
            Family::MeleeHunt => &self.melee_hunt,
            Family::Archery => &self.archery,
        }
    }
}

/// Synthesis parameters; the defaults are documented in docs/TASKS.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthConfig {
    pub seed: u64,
    /// Family weights (families absent or at 0 are never drawn).
    pub mix: Vec<(Family, f64)>,
    /// Difficulty levels, drawn uniformly.
    pub difficulties: Vec<Difficulty>,
    pub tasks_per_site: u32,
    pub site_radius: f64,
    /// Entities spawn within this horizontal distance of p₀.
    pub entity_range: f64,
    /// Fraction of tasks whose entities spawn in the goal view instead of around p₀.
    pub goal_fraction: f64,
    /// Fraction of bird's-eye goal views.
    pub birds_eye_fraction: f64,
    /// Fewest target pixels in the 640×360 goal view.
    pub min_pixels: u32,
    /// Episode length, steps.
    pub time_limit: u32,
    /// Fraction of spawned mobs that are hostile (zombie, skeleton, spider) in the hunts.
    pub hostile_fraction: f64,
    pub max_attempts: u32,
    pub views: PerFamily<ViewRanges>,
}

impl Default for SynthConfig {
    fn default() -> Self {
        let near = ViewRanges {
            entities: [2, 4],
            eye_distance: [3.0, 10.0],
            birds_height: [8.0, 16.0],
            birds_offset: 4.0,
            yaw_jitter: 25.0,
            pitch_jitter: 12.0,
        };
        let far = ViewRanges {
            eye_distance: [4.0, 14.0],
            birds_height: [10.0, 20.0],
            ..near
        };
        SynthConfig {
            seed: 0,
            mix: Family::ALL.iter().map(|&f| (f, 1.0)).collect(),
            difficulties: Difficulty::ALL.to_vec(),
            tasks_per_site: 32,
            site_radius: 24.0,
            entity_range: 6.0,
            goal_fraction: 0.15,
            birds_eye_fraction: 0.25,
            min_pixels: 100,
            time_limit: 600,
            hostile_fraction: 0.2,
            max_attempts: 200,
            views: PerFamily {
                approach: far,
                break_: near,
                interact: near,
                melee_hunt: far,
                archery: ViewRanges {
                    eye_distance: [5.0, 16.0],
                    ..far
                },
            },
        }
    }
}

/// A bad synthesis parameter: the field and what it must be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("synthesis config: `{field}` must be {expected}")]
pub struct ConfigError {
    pub field: &'static str,
    pub expected: &'static str,
}

impl SynthConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, expected| Err(ConfigError { field, expected });
        let frac = |v: f64| (0.0..=1.0).contains(&v);
        if self.mix.iter().any(|(_, w)| !(w.is_finite() && *w >= 0.0))
            || self.mix.iter().map(|(_, w)| w).sum::<f64>() <= 0.0
        {
            return err("mix", "finite weights ≥ 0 with a positive sum");
        }
        if self.difficulties.is_empty() {
            return err("difficulties", "at least one of easy, medium, hard");
        }
        if self.tasks_per_site == 0 {
            return err("tasks_per_site", "at least 1");
        }
        if !(self.site_radius.is_finite() && self.site_radius >= 0.0 && self.site_radius <= 1e4) {
            return err("site_radius", "in 0..=10000 blocks");
        }
        if !(self.entity_range >= 1.0 && self.entity_range <= 32.0) {
            return err("entity_range", "in 1..=32 blocks");
        }
        if !frac(self.goal_fraction) {
            return err("goal_fraction", "in 0..=1");
        }
        if !frac(self.birds_eye_fraction) {
            return err("birds_eye_fraction", "in 0..=1");
        }
        if !frac(self.hostile_fraction) {
            return err("hostile_fraction", "in 0..=1");
        }
        if self.min_pixels == 0 {
            return err("min_pixels", "at least 1");
        }
        if self.time_limit == 0 {
            return err("time_limit", "at least 1 step");
        }
        if self.max_attempts == 0 {
            return err("max_attempts", "at least 1");
        }
        for f in Family::ALL {
            let v = self.views.get(f);
            let range = |r: [f64; 2], lo: f64, hi: f64| {
                r[0].is_finite() && r[1].is_finite() && lo <= r[0] && r[0] <= r[1] && r[1] <= hi
            };
            if !(v.entities[0] >= 1 && v.entities[0] <= v.entities[1] && v.entities[1] <= 16) {
                return err("views.entities", "[min, max] with 1 ≤ min ≤ max ≤ 16");
            }
            if !range(v.eye_distance, 1.0, 48.0) {
                return err("views.eye_distance", "[min, max] within 1..=48 blocks");
            }
            if !range(v.birds_height, 2.0, 48.0) {
                return err("views.birds_height", "[min, max] within 2..=48 blocks");
            }
            if !(0.0..=16.0).contains(&v.birds_offset) {
                return err("views.birds_offset", "in 0..=16 blocks");
            }
            if !(0.0..=60.0).contains(&v.yaw_jitter) || !(0.0..=45.0).contains(&v.pitch_jitter) {
                return err(
                    "views.yaw_jitter/pitch_jitter",
                    "in 0..=60 and 0..=45 degrees",
                );
            }
        }
        Ok(())
    }
}

/// Why candidates were rejected, as counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejections {
    /// No safe dry surface spot for p₀ in the site's biome.
    pub no_spawn: u64,
    /// No free surface cell (or unoccluded voxel) for an entity.
    pub no_entity_spot: u64,
    /// The goal camera's spot is not standable (eye level) or not in the air (bird's eye).
    pub no_goal_spot: u64,
    /// No entity the family accepts is visible enough in the goal view.
    pub no_visible_target: u64,
    /// No safe start in the difficulty's distance band.
    pub no_safe_start: u64,
}

impl Rejections {
    pub fn total(&self) -> u64 {
        self.no_spawn
            + self.no_entity_spot
            + self.no_goal_spot
            + self.no_visible_target
            + self.no_safe_start
    }
    pub fn add(&mut self, o: &Rejections) {
        self.no_spawn += o.no_spawn;
        self.no_entity_spot += o.no_entity_spot;
        self.no_goal_spot += o.no_goal_spot;
        self.no_visible_target += o.no_visible_target;
        self.no_safe_start += o.no_safe_start;
    }
    /// `(name, count)` pairs for reports.
    pub fn pairs(&self) -> [(&'static str, u64); 5] {
        [
            ("no_spawn", self.no_spawn),
            ("no_entity_spot", self.no_entity_spot),
            ("no_goal_spot", self.no_goal_spot),
            ("no_visible_target", self.no_visible_target),
            ("no_safe_start", self.no_safe_start),
        ]
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("task {id}: no valid candidate in {attempts} attempts (rejections: {rejections:?}); loosen the config (min_pixels, view ranges) or change the seed")]
    Exhausted {
        id: u64,
        attempts: u32,
        rejections: Rejections,
    },
    #[error("site {site}: no dry surface of the drawn biome found in 16 worlds")]
    NoSite { site: u64 },
}

/// Where the tasks of one site live.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Site {
    index: u64,
    seed: u64,
    biome: Biome,
    centre: [i32; 2],
}

/// Salts of the rng streams.
const S_SITE: i64 = 0x5349_5445;
const S_TASK: i64 = 0x5441_534b;

/// Quantises to 1/16 block.
fn q_pos(v: f64) -> f64 {
    (v * 16.0).round() / 16.0
}

/// Quantises to 1/8 degree, yaw wrapped into [−180, 180).
fn q_yaw(v: f64) -> f64 {
    let y = (v + 180.0).rem_euclid(360.0) - 180.0;
    let q = (y * 8.0).round() / 8.0;
    if q >= 180.0 {
        q - 360.0
    } else {
        q
    }
}

fn q_pitch(v: f64) -> f64 {
    ((v.clamp(-90.0, 90.0)) * 8.0).round() / 8.0
}

/// A random heading in whole degrees (mob bodies, starts).
fn random_yaw(rng: &mut Rng) -> f64 {
    rng.below(360) as f64 - 180.0
}

fn q_unit(v: f64) -> f64 {
    (v * 10_000.0).round() / 10_000.0
}

/// Yaw and pitch (degrees, simulator convention) that look from `eye` at `p`.
pub fn look_at(eye: [f64; 3], p: [f64; 3]) -> (f64, f64) {
    let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    let yaw = (-d[0]).atan2(d[2]).to_degrees();
    let pitch = (-d[1])
        .atan2((d[0] * d[0] + d[2] * d[2]).sqrt())
        .to_degrees();
    (yaw, pitch)
}

/// One thread's synthesizer: the current site's world (edits undone after each task) and
/// a 640×360 renderer whose meshes the site's tasks share.
pub struct Synthesizer {
    config: SynthConfig,
    renderer: Renderer,
    world: Option<(Site, World)>,
    ids: Vec<u32>,
    /// The renderer's own view distance (chunks): what goal images are drawn with.
    full_view: i32,
    pub rejections: Rejections,
}

impl Synthesizer {
    pub fn new(config: SynthConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let (w, h) = GOAL_REF_SIZE;
        let renderer = Renderer::new(Camera::minerl(w, h));
        Ok(Synthesizer {
            config,
            full_view: renderer.render_distance,
            renderer,
            world: None,
            ids: vec![0; w * h],
            rejections: Rejections::default(),
        })
    }

    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    fn site(&self, index: u64) -> Result<Site, SynthError> {
        let mut rng = Rng::new(hash3(self.config.seed, S_SITE, index as i64, 0));
        let biome = Biome::ALL[rng.below(5) as usize];
        for _ in 0..16 {
            // Seeds stay below 2^48 so any JSON reader keeps them exact.
            let seed = rng.next_u64() >> 16;
            let gen = WorldGen::new(seed);
            for _ in 0..4000 {
                let x = rng.range_f64(-3000.0, 3000.0).floor() as i32;
                let z = rng.range_f64(-3000.0, 3000.0).floor() as i32;
                let c = gen.column(x, z);
                if c.biome == biome && c.height > SEA_LEVEL + 1 {
                    return Ok(Site {
                        index,
                        seed,
                        biome,
                        centre: [x, z],
                    });
                }
            }
        }
        Err(SynthError::NoSite { site: index })
    }

    /// Synthesizes task `id`.
    pub fn task(&mut self, id: u64) -> Result<Task, SynthError> {
        let site_index = id / self.config.tasks_per_site as u64;
        if self.world.as_ref().map(|(s, _)| s.index) != Some(site_index) {
            let site = self.site(site_index)?;
            self.world = Some((site, World::new(WorldGen::new(site.seed))));
        }
        let mut rng = Rng::new(hash3(self.config.seed, S_TASK, id as i64, 0));
        let family = pick_weighted(&mut rng, &self.config.mix);
        let difficulty =
            self.config.difficulties[rng.below(self.config.difficulties.len() as u64) as usize];
        let mut local = Rejections::default();
        for _ in 0..self.config.max_attempts {
            match self.attempt(id, family, difficulty, &mut rng) {
                Ok(task) => {
                    self.rejections.add(&local);
                    return Ok(task);
                }
                Err(r) => {
                    let c = match r {
                        Reject::Spawn => &mut local.no_spawn,
                        Reject::EntitySpot => &mut local.no_entity_spot,
                        Reject::GoalSpot => &mut local.no_goal_spot,
                        Reject::Visible => &mut local.no_visible_target,
                        Reject::Start => &mut local.no_safe_start,
                    };
                    *c += 1;
                }
            }
        }
        self.rejections.add(&local);
        Err(SynthError::Exhausted {
            id,
            attempts: self.config.max_attempts,
            rejections: local,
        })
    }

    fn attempt(
        &mut self,
        id: u64,
        family: Family,
        difficulty: Difficulty,
        rng: &mut Rng,
    ) -> Result<Task, Reject> {
        let cfg = &self.config;
        let ranges = *cfg.views.get(family);
        let (site, world) = self.world.as_mut().expect("site world set by task()");
        let site = *site;

        // 1. p0: a safe dry surface spot of the site's biome near its centre.
        let p0 = {
            let r = cfg.site_radius;
            let x = site.centre[0] + rng.range_f64(-r, r + 1.0).floor() as i32;
            let z = site.centre[1] + rng.range_f64(-r, r + 1.0).floor() as i32;
            if world.biome_at(x, z) != site.biome {
                return Err(Reject::Spawn);
            }
            let y = world.safe_spot(x, z).ok_or(Reject::Spawn)?;
            [x as f64 + 0.5, y as f64, z as f64 + 0.5]
        };
        let spawn_at = if rng.next_f64() < cfg.goal_fraction {
            SpawnAt::Goal
        } else {
            SpawnAt::P0
        };
        let birds_eye = rng.next_f64() < cfg.birds_eye_fraction;
        let n_entities = ranges.entities[0]
            + rng.below((ranges.entities[1] - ranges.entities[0] + 1) as u64) as u32;
        let kinds = entity_kinds(family, n_entities, cfg.hostile_fraction, rng);

        // 3–4. Entities and the goal pose.
        let (entities, goal_pose) = match spawn_at {
            SpawnAt::P0 => {
                let mut entities = Vec::with_capacity(kinds.len());
                for k in &kinds {
                    entities.push(surface_entity(
                        world,
                        p0,
                        cfg.entity_range,
                        *k,
                        &entities,
                        rng,
                    )?);
                }
                number_mobs(&mut entities);
                let eligible: Vec<&Entity> = entities
                    .iter()
                    .filter(|e| family.accepts(&e.kind()))
                    .collect();
                let aim = eligible[rng.below(eligible.len() as u64) as usize].centre();
                let pose = aimed_pose(world, aim, birds_eye, &ranges, rng)?;
                (entities, pose)
            }
            SpawnAt::Goal => {
                let pose = free_pose(world, p0, birds_eye, &ranges, rng)?;
                let mut entities = Vec::with_capacity(kinds.len());
                for k in &kinds {
                    entities.push(visible_entity(world, &pose, *k, &entities, rng)?);
                }
                number_mobs(&mut entities);
                (entities, pose)
            }
        };

        // O_g and its ids at 640×360, with the spawns in the world.
        let undo = scene::place_blocks(world, &entities).map_err(|_| Reject::EntitySpot)?;
        let mobs = scene::spawn_mobs(&entities);
        let view = goal_pose.view();
        // The id buffer is the whole check; RGB is drawn on demand from the record. Only
        // what lies nearer than an entity can cover it, so the view distance needs to reach
        // just past the farthest entity: the masks are exactly those of the full 4-chunk
        // view (the store test re-renders every goal in full and compares), at a fraction
        // of the chunks.
        let reach = entities
            .iter()
            .map(|e| {
                let c = e.centre();
                ((c[0] - view.eye[0]).powi(2)
                    + (c[1] - view.eye[1]).powi(2)
                    + (c[2] - view.eye[2]).powi(2))
                .sqrt()
            })
            .fold(0.0, f64::max)
            + 3.0;
        self.renderer.render_distance =
            ((reach / CHUNK as f64).ceil() as i32).clamp(1, self.full_view);
        self.renderer
            .render_ids(world, &view, &mobs, &[], &mut self.ids);
        scene::undo_blocks(world, &undo);
        let wanted = scene::entity_pixel_ids(&entities, &mobs);
        let (w, h) = GOAL_REF_SIZE;
        let stats = scene::mask_stats_many(&self.ids, w, &wanted);
        let camera = self.renderer.camera;
        let visible: Vec<usize> = (0..entities.len())
            .filter(|&i| family.accepts(&entities[i].kind()))
            .filter(|&i| {
                // Enough pixels, and the projected centre inside the mask's box (so in the
                // frame, and not hidden behind something with only an edge showing).
                stats[i].is_some_and(|s| {
                    s.pixels >= cfg.min_pixels
                        && camera
                            .project(&view, entities[i].centre())
                            .is_some_and(|[u, v]| {
                                (s.bbox[0]..=s.bbox[2]).contains(&u)
                                    && (s.bbox[1]..=s.bbox[3]).contains(&v)
                            })
                })
            })
            .collect();
        if visible.is_empty() {
            return Err(Reject::Visible);
        }
        let ti = visible[rng.below(visible.len() as u64) as usize];
        let target = entities[ti];
        let mask = stats[ti].expect("visible targets have a mask");

        // 5. The start.
        let centre = target.centre();
        let (start, distance) = start_spot(world, centre, difficulty, &entities, rng)?;

        // 6. Inventory.
        let (inventory, selected) = inventory(family, &target, rng);

        let (c, b) = mask.normalised(w, h);
        let task = Task {
            id,
            seed: site.seed,
            biome: site.biome,
            family,
            difficulty,
            obj_id: family.obj_id(),
            p0,
            spawn_at,
            entities,
            goal: Goal {
                view: if birds_eye {
                    ViewKind::BirdsEye
                } else {
                    ViewKind::EyeLevel
                },
                pose: goal_pose,
                pixels: mask.pixels,
                centroid: c.map(q_unit),
                bbox: b.map(q_unit),
            },
            target: target.target(),
            start: PoseRecord {
                pos: start,
                yaw: random_yaw(rng),
                pitch: 0.0,
            },
            inventory,
            selected,
            time_limit: cfg.time_limit,
            distance: (distance * 1000.0).round() / 1000.0,
        };
        debug_assert!(task.validate().is_ok(), "{:?}", task.validate());
        Ok(task)
    }
}

#[derive(Clone, Copy, Debug)]
enum Reject {
    Spawn,
    EntitySpot,
    GoalSpot,
    Visible,
    Start,
}

fn pick_weighted<T: Copy>(rng: &mut Rng, items: &[(T, f64)]) -> T {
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

fn pick<T: Copy>(rng: &mut Rng, items: &[T]) -> T {
    items[rng.below(items.len() as u64) as usize]
}

/// What to spawn: at least one entity the family can target comes first.
fn entity_kinds(family: Family, n: u32, hostile: f64, rng: &mut Rng) -> Vec<EntityKind> {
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

fn entity_at(kind: EntityKind, cell: [i32; 3], rng: &mut Rng) -> Entity {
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
fn number_mobs(entities: &mut [Entity]) {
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
fn clear_of(cell: [i32; 3], kind: EntityKind, others: &[Entity]) -> bool {
    others.iter().all(|o| {
        let c = o.cell();
        let gap = (c[0] - cell[0]).abs().max((c[2] - cell[2]).abs());
        let mob = matches!(kind, EntityKind::Mob(_)) || matches!(o, Entity::Mob { .. });
        gap > mob as i32
    })
}

/// An entity on a free surface cell within `range` of `p0`.
fn surface_entity(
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
fn visible_entity(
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
fn eye_free(world: &mut World, eye: [f64; 3]) -> bool {
    let c = eye.map(|v| v.floor() as i32);
    world.get(c[0], c[1], c[2]) == Block::Air
}

/// Feet of a bird's-eye camera: its eye a drawn height above `over`, offset sideways, in
/// open air.
fn birds_eye_feet(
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
fn eye_level_feet(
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
fn aimed_pose(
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
fn free_pose(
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
fn start_spot(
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
const FILLER: [Item; 12] = [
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
fn inventory(family: Family, target: &Entity, rng: &mut Rng) -> (Vec<SlotRecord>, u8) {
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

/// Synthesis progress: tasks done so far (called from worker threads).
pub trait Progress: Sync {
    fn task_done(&self);
}

impl Progress for () {
    fn task_done(&self) {}
}

/// Synthesizes tasks `0..count` on `threads` threads (sites dealt round-robin), in id
/// order, with the summed rejections.
pub fn synthesize(
    config: &SynthConfig,
    count: u64,
    threads: usize,
    progress: &dyn Progress,
) -> Result<(Vec<Task>, Rejections), SynthError> {
    config.validate()?;
    let per_site = config.tasks_per_site as u64;
    let sites = count.div_ceil(per_site);
    let threads = threads.clamp(1, sites.max(1) as usize);
    let results: Vec<Result<(Vec<Task>, Rejections), SynthError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                s.spawn(move || {
                    let mut syn = Synthesizer::new(config.clone())?;
                    let mut tasks = Vec::new();
                    for site in (t as u64..sites).step_by(threads) {
                        for id in site * per_site..((site + 1) * per_site).min(count) {
                            tasks.push(syn.task(id)?);
                            progress.task_done();
                        }
                    }
                    Ok((tasks, syn.rejections))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("synthesis thread panicked"))
            .collect()
    });
    let mut all = Vec::with_capacity(count as usize);
    let mut rej = Rejections::default();
    for r in results {
        let (tasks, r) = r?;
        all.extend(tasks);
        rej.add(&r);
    }
    all.sort_by_key(|t| t.id);
    Ok((all, rej))
}
