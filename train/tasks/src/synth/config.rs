//! What synthesis draws from: the entity pools, the per-family view ranges, the config and
//! its validation, the rejection counts and the errors.

use super::*;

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
