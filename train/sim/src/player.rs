//! The player: body, inventory, and the per-tick interaction rules (hotbar, inventory screen,
//! camera, mining, placing, dropping).
//!
//! Mining (Minecraft Wiki "Breaking"): while attack is held on the same block with the same
//! item, damage per tick from [`crate::item::damage_per_tick`] accumulates; the block breaks
//! on the tick the sum reaches 1. Changing target or item, or releasing attack, resets it.
//! After a non-instant break, holding attack waits [`DESTROY_DELAY`] ticks before the next
//! block starts (`MultiPlayerGameMode.destroyDelay`); a fresh press skips the wait. The client's
//! extra "start" tick that adds no damage is folded in, so a block takes exactly
//! `ceil(1 / damage_per_tick)` ticks of holding, as in the wiki's break-time tables.
//! Tools wear on every non-instant break (see [`crate::item::Inventory::wear_selected`]).
//! Not modelled: item entities (drops go straight into the inventory, as an
//! instant pickup).
//!
//! Placing: `use` puts the selected block in the cell in front of the targeted face when that
//! cell is air or liquid and a solid block there would not overlap the player; at most once
//! per 4 ticks while held (Minecraft's right-click delay).

use crate::block::Block;
use crate::env::Event;
use crate::item::{can_harvest, damage_per_tick, Inventory, Item};
use crate::physics::{self, Aabb, Body, Hit, MoveInput, EYE_HEIGHT};
use crate::world::World;
use crate::Action;

/// Survival reach for blocks and entities (Java Edition 1.20: 4.5 blocks).
pub const REACH: f64 = 4.5;
/// Ticks between placements while use is held.
pub const USE_DELAY: u32 = 4;
/// Ticks between consecutive breaks while attack stays held.
pub const DESTROY_DELAY: u32 = 5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mining {
    pub pos: [i32; 3],
    pub item: Option<Item>,
    pub progress: f64,
    pub ticks: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Player {
    pub body: Body,
    pub inventory: Inventory,
    pub mining: Option<Mining>,
    pub use_cooldown: u32,
    pub attack_cooldown: u32,
    pub gui_open: bool,
    pub destroy_delay: u32,
    prev_inventory_key: bool,
    prev_attack: bool,
}

impl Player {
    pub fn new(pos: [f64; 3]) -> Self {
        Player {
            body: Body::player(pos),
            inventory: Inventory::default(),
            mining: None,
            use_cooldown: 0,
            attack_cooldown: 0,
            gui_open: false,
            destroy_delay: 0,
            prev_inventory_key: false,
            prev_attack: false,
        }
    }

    pub fn eye(&self) -> [f64; 3] {
        let p = self.body.pos;
        [p[0], p[1] + EYE_HEIGHT, p[2]]
    }

    /// The block under the crosshair within reach.
    pub fn target(&self, world: &mut World) -> Option<Hit> {
        physics::raycast(
            world,
            self.eye(),
            self.body.look_dir(),
            REACH,
            Block::is_targetable,
        )
    }

    /// Applies the parts of an action that come before movement: hotbar, inventory toggle,
    /// camera. Returns false when a screen is open (the rest of the action is ignored).
    pub fn apply_controls(&mut self, a: &Action) -> bool {
        if let Some(i) = a.hotbar.iter().position(|&k| k) {
            self.inventory.selected = i;
        }
        if a.inventory && !self.prev_inventory_key {
            self.gui_open = !self.gui_open;
        }
        self.prev_inventory_key = a.inventory;
        if self.gui_open {
            self.mining = None;
            return false;
        }
        self.body.turn(a.camera[0] as f64, a.camera[1] as f64);
        true
    }

    /// Movement keys as Minecraft's input vector.
    pub fn move_input(a: &Action) -> MoveInput {
        let axis = |p: bool, n: bool| (p as i32 - n as i32) as f64;
        MoveInput {
            forward: axis(a.forward, a.back),
            strafe: axis(a.left, a.right),
            jump: a.jump,
            sprint: a.sprint,
            sneak: a.sneak,
        }
    }

    /// One tick of holding (or not) attack on blocks.
    pub fn mine(
        &mut self,
        world: &mut World,
        attack: bool,
        hit: Option<Hit>,
        events: &mut Vec<Event>,
    ) {
        let fresh_press = attack && !self.prev_attack;
        self.prev_attack = attack;
        if fresh_press {
            self.destroy_delay = 0;
        }
        let (true, Some(hit)) = (attack, hit) else {
            self.mining = None;
            return;
        };
        if self.destroy_delay > 0 {
            self.destroy_delay -= 1;
            self.mining = None;
            return;
        }
        let held = self.inventory.held();
        let block = world.get(hit.pos[0], hit.pos[1], hit.pos[2]);
        let Some(dpt) = damage_per_tick(block, held, self.body.on_ground) else {
            self.mining = None;
            return;
        };
        let m = match &mut self.mining {
            Some(m) if m.pos == hit.pos && m.item == held => m,
            slot => slot.insert(Mining {
                pos: hit.pos,
                item: held,
                progress: 0.0,
                ticks: 0,
            }),
        };
        m.progress += dpt;
        m.ticks += 1;
        // The epsilon makes k·(1/k) sums reach 1 on tick k despite rounding.
        if m.progress + 1e-9 < 1.0 {
            return;
        }
        if m.ticks > 1 {
            self.destroy_delay = DESTROY_DELAY;
        }
        self.mining = None;
        world.set(hit.pos[0], hit.pos[1], hit.pos[2], Block::Air);
        events.push(Event::MineBlock { block, count: 1 });
        if block.hardness() != Some(0.0) {
            let uses = if matches!(held, Some(Item::Tool(crate::block::ToolKind::Sword, _))) {
                2
            } else {
                1
            };
            if let Some(item) = self.inventory.wear_selected(uses) {
                events.push(Event::BreakItem { item });
            }
        }
        if can_harvest(block, held) {
            if let Some((item, n)) = block.drop() {
                let got = self.inventory.add(item, n);
                if got > 0 {
                    events.push(Event::Pickup { item, count: got });
                }
            }
        }
    }

    /// One tick of holding (or not) use: places the selected block.
    pub fn use_item(
        &mut self,
        world: &mut World,
        use_: bool,
        hit: Option<Hit>,
        blockers: &[Aabb],
        events: &mut Vec<Event>,
    ) {
        self.use_cooldown = self.use_cooldown.saturating_sub(1);
        if !use_ || self.use_cooldown > 0 {
            return;
        }
        let (Some(hit), Some(Item::Block(b))) = (hit, self.inventory.held()) else {
            return;
        };
        if hit.normal == [0; 3] {
            return;
        }
        let p = [
            hit.pos[0] + hit.normal[0],
            hit.pos[1] + hit.normal[1],
            hit.pos[2] + hit.normal[2],
        ];
        if !world.get(p[0], p[1], p[2]).is_replaceable() {
            return;
        }
        let cell = Aabb::block(p[0], p[1], p[2]);
        if b.is_solid()
            && (cell.intersects(&self.body.aabb()) || blockers.iter().any(|m| cell.intersects(m)))
        {
            return;
        }
        if world.set(p[0], p[1], p[2], b) {
            self.inventory.take_one_selected();
            self.use_cooldown = USE_DELAY;
            events.push(Event::UseItem {
                item: Item::Block(b),
            });
        }
    }

    /// `Q`: throws away one item from the selected slot (no item entity is spawned).
    pub fn drop_item(&mut self, drop: bool, events: &mut Vec<Event>) {
        if drop {
            if let Some(item) = self.inventory.take_one_selected() {
                events.push(Event::Drop { item, count: 1 });
            }
        }
    }
}
