//! Server-style commands: `/teleport`, `/setblock`, `/fill`, `/spreadplayers`, `/give`,
//! `/clear`, `/summon`, `/kill`, and box queries for blocks and mobs. World-level ones are on
//! [`World`], player and mob ones on [`Env`].
//!
//! `/summon` puts the mob where asked even inside blocks (as vanilla does) and returns its
//! uid; `/kill` removes mobs without drops or `KillEntity` (those are for the player's
//! kills). Mob selection by box follows `@e[x=..,dx=..]`: a mob counts when its box
//! intersects the query box.
//!
//! `spreadplayers` follows the vanilla command's safety rule (Minecraft Wiki
//! "Commands/spreadplayers"): the spot is the top block of a random column within the square
//! `|dx|, |dz| ≤ max_distance` of the centre; it is rejected when that block is a liquid (or
//! here also leaves or cactus, or not solid), or when the two cells above are not air.

use crate::block::Block;
use crate::env::Env;
use crate::item::Item;
use crate::mob::{Mob, MobKind};
use crate::physics::Aabb;
use crate::rng::Rng;
use crate::world::{World, HEIGHT};

/// Attempts before `spreadplayers` gives up.
pub const SPREAD_ATTEMPTS: u32 = 1000;

impl World {
    /// `/fill x0 y0 z0 x1 y1 z1 block` (corners inclusive, any order). Returns cells written.
    pub fn fill(&mut self, a: [i32; 3], b: [i32; 3], block: Block) -> usize {
        let mut n = 0;
        for y in a[1].min(b[1])..=a[1].max(b[1]) {
            for z in a[2].min(b[2])..=a[2].max(b[2]) {
                for x in a[0].min(b[0])..=a[0].max(b[0]) {
                    n += self.set(x, y, z, block) as usize;
                }
            }
        }
        n
    }

    /// The blocks of a box (corners inclusive), indexed `[(y·dz + z)·dx + x]` from the minimum
    /// corner, with the box dimensions.
    pub fn blocks_in_box(&mut self, a: [i32; 3], b: [i32; 3]) -> (Vec<Block>, [usize; 3]) {
        let lo = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
        let hi = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
        let dims = [0, 1, 2].map(|i| (hi[i] - lo[i] + 1) as usize);
        let mut out = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for y in lo[1]..=hi[1] {
            for z in lo[2]..=hi[2] {
                for x in lo[0]..=hi[0] {
                    out.push(self.get(x, y, z));
                }
            }
        }
        (out, dims)
    }

    /// The feet y of a safe standing spot in column `(x, z)`, if there is one.
    pub fn safe_spot(&mut self, x: i32, z: i32) -> Option<i32> {
        let y = self.top_y(x, z);
        if !(0..HEIGHT - 2).contains(&y) {
            return None;
        }
        let ground = self.get(x, y, z);
        let ok = ground.is_solid()
            && !ground.is_liquid()
            && !matches!(ground, Block::Leaves | Block::Cactus)
            && self.get(x, y + 1, z) == Block::Air
            && self.get(x, y + 2, z) == Block::Air;
        ok.then_some(y + 1)
    }

    /// `/spreadplayers`: a random safe surface position (block centre, feet height) within
    /// `max_distance` (square) of the centre, or `None` after [`SPREAD_ATTEMPTS`] misses.
    pub fn spreadplayers(
        &mut self,
        center_x: f64,
        center_z: f64,
        max_distance: f64,
        rng: &mut Rng,
    ) -> Option<[f64; 3]> {
        for _ in 0..SPREAD_ATTEMPTS {
            let x = rng
                .range_f64(center_x - max_distance, center_x + max_distance)
                .floor() as i32;
            let z = rng
                .range_f64(center_z - max_distance, center_z + max_distance)
                .floor() as i32;
            let (px, pz) = (x as f64 + 0.5, z as f64 + 0.5);
            if (px - center_x).abs() > max_distance || (pz - center_z).abs() > max_distance {
                continue;
            }
            if let Some(y) = self.safe_spot(x, z) {
                return Some([px, y as f64, pz]);
            }
        }
        None
    }
}

/// Finite and inside Minecraft's world border (±30 000 000 blocks; y within ±20 000 000).
pub fn valid_position(p: [f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
        && p[0].abs() <= 30_000_000.0
        && p[2].abs() <= 30_000_000.0
        && p[1].abs() <= 20_000_000.0
}

impl Env {
    /// `/teleport x y z yaw pitch`; clears velocity and mining progress. Refused (returns
    /// false, nothing changes) unless every value is finite and the position lies within
    /// Minecraft's world border (±30 000 000 horizontally, y within ±20 000 000).
    pub fn teleport(&mut self, x: f64, y: f64, z: f64, yaw: f64, pitch: f64) -> bool {
        if !valid_position([x, y, z]) || !yaw.is_finite() || !pitch.is_finite() {
            return false;
        }
        let b = &mut self.player.body;
        b.pos = [x, y, z];
        b.vel = [0.0; 3];
        b.yaw = 0.0;
        b.pitch = 0.0;
        b.turn(pitch, yaw);
        b.on_ground = false;
        self.player.mining = None;
        self.player.fall_distance = 0.0;
        true
    }

    /// `/setblock`.
    pub fn setblock(&mut self, x: i32, y: i32, z: i32, block: Block) -> bool {
        self.world.set(x, y, z, block)
    }

    /// `/fill`.
    pub fn fill(&mut self, a: [i32; 3], b: [i32; 3], block: Block) -> usize {
        self.world.fill(a, b, block)
    }

    /// `/spreadplayers` for the player, drawing from the env's seeded stream. Returns the
    /// new position.
    pub fn spreadplayers(
        &mut self,
        center_x: f64,
        center_z: f64,
        max_distance: f64,
    ) -> Option<[f64; 3]> {
        let p = self
            .world
            .spreadplayers(center_x, center_z, max_distance, &mut self.rng)?;
        let (yaw, pitch) = (self.player.body.yaw, self.player.body.pitch);
        self.teleport(p[0], p[1], p[2], yaw, pitch);
        Some(p)
    }

    /// `/give`: returns how many fit.
    pub fn give(&mut self, item: Item, count: u32) -> u32 {
        self.player.inventory.add(item, count)
    }

    /// `/clear` (everything when `item` is `None`): returns how many were removed.
    pub fn clear(&mut self, item: Option<Item>) -> u32 {
        let inv = &mut self.player.inventory;
        match item {
            Some(i) => inv.remove(i, u32::MAX),
            None => {
                let n = inv.slots.iter().flatten().map(|s| s.count).sum();
                inv.clear();
                n
            }
        }
    }

    /// `/summon kind x y z`: adds a mob (no AI memory, full health) and returns its uid.
    pub fn summon(&mut self, kind: MobKind, pos: [f64; 3]) -> u32 {
        // An invalid position (non-finite, beyond the world border) spawns at the player.
        let pos = if valid_position(pos) {
            pos
        } else {
            self.player.body.pos
        };
        let uid = self.next_uid;
        self.next_uid += 1;
        let mut m = Mob::new(kind, pos);
        m.uid = uid;
        self.mobs.push(m);
        uid
    }

    /// `/summon` by entity id (`"zombie"` or `"minecraft:zombie"`); `None` for unknown names
    /// or a non-finite position.
    pub fn summon_named(&mut self, name: &str, pos: [f64; 3]) -> Option<u32> {
        let kind = MobKind::from_name(name)?;
        valid_position(pos).then(|| self.summon(kind, pos))
    }

    /// `/kill @e[type=kind, box]`: removes the mobs of `kind` (all kinds when `None`) whose
    /// box intersects the box with corners `area` (anywhere when `None`). Returns how many.
    pub fn kill(&mut self, kind: Option<MobKind>, area: Option<([f64; 3], [f64; 3])>) -> usize {
        let before = self.mobs.len();
        let q = area.map(|(a, b)| query_box(a, b));
        self.mobs.retain(|m| !selected(m, kind, q.as_ref()));
        before - self.mobs.len()
    }

    /// The mobs whose box intersects the box with corners `a`, `b` (any order).
    pub fn mobs_in_box(&self, a: [f64; 3], b: [f64; 3]) -> impl Iterator<Item = &Mob> + '_ {
        let q = query_box(a, b);
        self.mobs
            .iter()
            .filter(move |m| selected(m, None, Some(&q)))
    }

    /// The mob with this uid, if alive.
    pub fn mob(&self, uid: u32) -> Option<&Mob> {
        self.mobs.iter().find(|m| m.uid == uid)
    }

    pub fn mob_mut(&mut self, uid: u32) -> Option<&mut Mob> {
        self.mobs.iter_mut().find(|m| m.uid == uid)
    }
}

fn query_box(a: [f64; 3], b: [f64; 3]) -> Aabb {
    if a.iter().chain(&b).any(|v| v.is_nan()) {
        // `f64::min`/`max` would drop the NaN and make a slab at the other corner.
        return Aabb {
            min: [f64::NAN; 3],
            max: [f64::NAN; 3],
        };
    }
    Aabb {
        min: [0, 1, 2].map(|i| a[i].min(b[i])),
        max: [0, 1, 2].map(|i| a[i].max(b[i])),
    }
}

/// Inclusive box test (a mob touching the query face counts); NaN corners select nothing.
fn selected(m: &Mob, kind: Option<MobKind>, q: Option<&Aabb>) -> bool {
    if kind.is_some_and(|k| k != m.kind) {
        return false;
    }
    let Some(q) = q else { return true };
    let b = m.body.aabb();
    (0..3).all(|i| b.max[i] >= q.min[i] && b.min[i] <= q.max[i])
}
