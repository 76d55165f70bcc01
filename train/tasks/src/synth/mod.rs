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

mod config;
mod place;

pub use config::*;
use place::*;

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
            world: crate::task::WorldKind::Generated,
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
