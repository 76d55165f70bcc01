//! The task record: everything needed to rebuild a cross-view task ⟨O₁, O_g, M_g, E⟩ from
//! the world seed, and nothing rendered. One record is one line of `tasks.jsonl`.
//!
//! Coordinates are the simulator's (x east, y up, z south; yaw 0 faces +z, positive pitch
//! looks down). Poses are feet positions; the eye is [`voxel_sim::physics::EYE_HEIGHT`] above.
//! Synthesis quantises every position to 1/16 block and every angle to 1/8°, values that
//! are exact in binary and short in decimal, so a record survives its JSON text bit for bit
//! and a replay rebuilds exactly the scene that was checked.

use crate::names;
use serde::{Deserialize, Serialize};
use voxel_sim::mob::MobKind;
use voxel_sim::physics::EYE_HEIGHT;
use voxel_sim::render::View;
use voxel_sim::{Biome, Block, Item};

/// The interaction type E. The store spells them exactly as here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    Approach,
    Break,
    Interact,
    MeleeHunt,
    Archery,
}

impl Family {
    pub const ALL: [Family; 5] = [
        Family::Approach,
        Family::Break,
        Family::Interact,
        Family::MeleeHunt,
        Family::Archery,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Approach => "approach",
            Family::Break => "break",
            Family::Interact => "interact",
            Family::MeleeHunt => "melee_hunt",
            Family::Archery => "archery",
        }
    }

    pub fn from_name(s: &str) -> Option<Family> {
        Family::ALL.into_iter().find(|f| f.name() == s)
    }

    /// ROCKET-2's interaction id (`launch.py` SEGMENT_MAPPING, docs/ONNX.md): hunt 0, mine 2,
    /// use/interact 3, approach 6.
    pub fn obj_id(self) -> i64 {
        match self {
            Family::MeleeHunt | Family::Archery => 0,
            Family::Break => 2,
            Family::Interact => 3,
            Family::Approach => 6,
        }
    }

    /// Whether an entity can be this family's target.
    pub fn accepts(self, e: &EntityKind) -> bool {
        match (self, e) {
            (Family::Approach, _) => true,
            (Family::Break, EntityKind::Block(_)) => true,
            (Family::Interact, EntityKind::Block(b)) => b.is_interactive(),
            (Family::MeleeHunt | Family::Archery, EntityKind::Mob(_)) => true,
            _ => false,
        }
    }
}

/// The distance curriculum (ROCKET-3 §3: 20, 40 and 60 blocks).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Difficulty {
    Easy,
    Medium,
    Hard,
}

impl Difficulty {
    pub const ALL: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Medium, Difficulty::Hard];

    pub fn name(self) -> &'static str {
        match self {
            Difficulty::Easy => "easy",
            Difficulty::Medium => "medium",
            Difficulty::Hard => "hard",
        }
    }

    pub fn from_name(s: &str) -> Option<Difficulty> {
        Difficulty::ALL.into_iter().find(|d| d.name() == s)
    }

    /// The `spreadplayers` distance d: 20, 40, 60 blocks.
    pub fn spread(self) -> f64 {
        match self {
            Difficulty::Easy => 20.0,
            Difficulty::Medium => 40.0,
            Difficulty::Hard => 60.0,
        }
    }

    /// The band the start-to-target horizontal distance must fall in, `(lo, hi]`: each level
    /// takes the starts beyond the level below, so the three do not overlap. Easy starts are
    /// at least [`MIN_START_DISTANCE`] away, so no task begins at the target.
    pub fn band(self) -> (f64, f64) {
        match self {
            Difficulty::Easy => (MIN_START_DISTANCE, 20.0),
            Difficulty::Medium => (20.0, 40.0),
            Difficulty::Hard => (40.0, 60.0),
        }
    }

    pub fn in_band(self, d: f64) -> bool {
        let (lo, hi) = self.band();
        d > lo && d <= hi
    }
}

/// The closest an easy start may be to the target (horizontal blocks).
pub const MIN_START_DISTANCE: f64 = 8.0;

/// Where the entities were generated: around p₀ (the usual case) or on unoccluded voxels in
/// the goal view (the paper's "occasionally").
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpawnAt {
    P0,
    Goal,
}

/// The world a task is set in: generated from its seed (every synthesized task), or the
/// superflat world (grass at y = 3, stand at y = 4) of the toy tasks ([`crate::toy`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldKind {
    #[default]
    Generated,
    Flat,
}

impl WorldKind {
    pub fn is_generated(&self) -> bool {
        *self == WorldKind::Generated
    }

    /// The generator of a task's world.
    pub fn gen(self, seed: u64) -> voxel_sim::WorldGen {
        match self {
            WorldKind::Generated => voxel_sim::WorldGen::new(seed),
            WorldKind::Flat => voxel_sim::WorldGen::flat(),
        }
    }
}

/// The goal camera: at a standing eye height on the ground, or high above looking down.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewKind {
    EyeLevel,
    BirdsEye,
}

/// What an entity is, without where.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EntityKind {
    Block(Block),
    Mob(MobKind),
}

/// A spawned entity: a block set with `/setblock`, or a mob `/summon`ed (its uid is the one
/// the env hands out when the entities are spawned in record order).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Entity {
    Block {
        #[serde(with = "names::block")]
        block: Block,
        pos: [i32; 3],
    },
    Mob {
        #[serde(with = "names::mob")]
        mob: MobKind,
        /// Feet position.
        pos: [f64; 3],
        /// Body yaw at spawn, degrees.
        yaw: f64,
        uid: u32,
    },
}

impl Entity {
    pub fn kind(&self) -> EntityKind {
        match *self {
            Entity::Block { block, .. } => EntityKind::Block(block),
            Entity::Mob { mob, .. } => EntityKind::Mob(mob),
        }
    }

    /// The centre of its box at spawn (a block's cell or outline shape, a mob's body).
    pub fn centre(&self) -> [f64; 3] {
        match *self {
            Entity::Block { block, pos } => {
                let (lo, hi) = block.bounds_at(pos[0], pos[1], pos[2]);
                [0, 1, 2].map(|i| (lo[i] + hi[i]) / 2.0)
            }
            Entity::Mob { mob, pos, .. } => [pos[0], pos[1] + mob.size().1 / 2.0, pos[2]],
        }
    }

    /// Its column, the cell its feet (or its block) are in.
    pub fn cell(&self) -> [i32; 3] {
        match *self {
            Entity::Block { pos, .. } => pos,
            Entity::Mob { pos, .. } => pos.map(|v| v.floor() as i32),
        }
    }

    /// The matching target.
    pub fn target(&self) -> Target {
        match *self {
            Entity::Block { block, pos } => Target::Block { block, pos },
            Entity::Mob { mob, uid, .. } => Target::Mob { mob, uid },
        }
    }
}

/// The interaction target: a block by type and position, or a mob by kind and uid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Target {
    Block {
        #[serde(with = "names::block")]
        block: Block,
        pos: [i32; 3],
    },
    Mob {
        #[serde(with = "names::mob")]
        mob: MobKind,
        uid: u32,
    },
}

impl Target {
    /// Whether `e` is this target.
    pub fn is(&self, e: &Entity) -> bool {
        e.target() == *self
    }
}

/// A camera pose: feet position and view angles (degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    pub pos: [f64; 3],
    pub yaw: f64,
    pub pitch: f64,
}

impl PoseRecord {
    pub fn eye(&self) -> [f64; 3] {
        [self.pos[0], self.pos[1] + EYE_HEIGHT, self.pos[2]]
    }
    pub fn view(&self) -> View {
        View {
            eye: self.eye(),
            yaw: self.yaw,
            pitch: self.pitch,
        }
    }
}

/// The goal view O_g: where it is taken from, and what the target looks like in it at the
/// reference size [`crate::GOAL_REF_SIZE`] (640×360). `centroid` and `bbox` are normalised
/// to `[0, 1]` (x right, y down), so they hold at any size drawn with the same camera; the
/// re-rendered [`crate::GoalView`] gives them exactly at the size asked for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub view: ViewKind,
    #[serde(flatten)]
    pub pose: PoseRecord,
    /// Mask pixels at 640×360.
    pub pixels: u32,
    /// Mask centroid `[x, y]`.
    pub centroid: [f64; 2],
    /// Mask bounding box `[x0, y0, x1, y1]` (pixel edges).
    pub bbox: [f64; 4],
}

/// One inventory slot at the start (slots 0–8 are the hotbar).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlotRecord {
    pub slot: u8,
    #[serde(with = "names::item")]
    pub item: Item,
    pub count: u32,
}

/// One synthesized task (see the module docs and docs/TASKS.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Task {
    pub id: u64,
    /// World seed.
    pub seed: u64,
    /// Generated from the seed (the default, left out of the record) or flat.
    #[serde(default, skip_serializing_if = "WorldKind::is_generated")]
    pub world: WorldKind,
    #[serde(with = "names::biome")]
    pub biome: Biome,
    pub family: Family,
    pub difficulty: Difficulty,
    /// ROCKET-2 interaction id of the family ([`Family::obj_id`]).
    pub obj_id: i64,
    /// The spawn location p₀ (feet, block centre).
    pub p0: [f64; 3],
    pub spawn_at: SpawnAt,
    pub entities: Vec<Entity>,
    pub goal: Goal,
    pub target: Target,
    pub start: PoseRecord,
    pub inventory: Vec<SlotRecord>,
    /// The hotbar slot selected at the start (0–8).
    pub selected: u8,
    /// Episode length in steps; the step reaching it ends the episode as truncated.
    pub time_limit: u32,
    /// Horizontal start-to-target distance, blocks (the target's centre at spawn).
    pub distance: f64,
}

impl Task {
    /// The target's entity record.
    pub fn target_entity(&self) -> Option<&Entity> {
        self.entities.iter().find(|e| self.target.is(e))
    }

    /// Checks what a record must satisfy for [`crate::TaskEnv::reset`] to rebuild it: the
    /// fields that must agree with each other. Returns the field and what was expected.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.obj_id != self.family.obj_id() {
            return Err((
                "obj_id",
                format!(
                    "{} for family {} (got {})",
                    self.family.obj_id(),
                    self.family.name(),
                    self.obj_id
                ),
            ));
        }
        let Some(t) = self.target_entity() else {
            return Err(("target", "one of the task's entities".into()));
        };
        if !self.family.accepts(&t.kind()) {
            return Err((
                "target",
                format!("an entity family {} can target", self.family.name()),
            ));
        }
        let mut uid = 1;
        for e in &self.entities {
            if let Entity::Mob { uid: u, .. } = e {
                if *u != uid {
                    return Err((
                        "entities.uid",
                        format!("mob uids 1, 2, … in record order (got {u}, expected {uid})"),
                    ));
                }
                uid += 1;
            }
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.start.pos) || !finite(&[self.start.yaw, self.start.pitch]) {
            return Err(("start", "finite position and angles".into()));
        }
        if !finite(&self.goal.pose.pos) || !finite(&[self.goal.pose.yaw, self.goal.pose.pitch]) {
            return Err(("goal", "finite position and angles".into()));
        }
        if self.selected > 8 {
            return Err(("selected", "a hotbar slot 0–8".into()));
        }
        if let Some(s) = self.inventory.iter().find(|s| s.slot > 35) {
            return Err(("inventory.slot", format!("0–35 (got {})", s.slot)));
        }
        if self.time_limit == 0 {
            return Err(("time_limit", "at least 1 step".into()));
        }
        Ok(())
    }
}

/// Horizontal distance between two points.
pub fn horizontal_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
