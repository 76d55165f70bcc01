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
//!
//! Health (Minecraft Wiki "Health", "Damage"; Java 1.16 `LivingEntity.hurt`): 20 points. After
//! a hit the player is invulnerable for 10 ticks, during which a stronger hit deals only the
//! difference (`invulnerableTime` 20, checked against half of it). A hit from an entity knocks
//! the player back with strength 0.4 (`LivingEntity.knockback`). Fall damage is
//! `ceil(fall_distance − 3)`, the fall distance summing the downward moves while airborne,
//! reset in water and halved per tick in lava. Health 0 ends the episode. Not modelled:
//! hunger and natural regeneration (health never comes back), armour, drowning, lava and
//! suffocation damage.
//!
//! Bow (see [`crate::projectile`]): holding use with a bow selected and an arrow anywhere in
//! the inventory draws it; releasing use fires with the charge of the ticks held. Switching
//! away or opening a screen cancels the draw. While drawing, movement input is ×0.2 and
//! sprinting stops (`LocalPlayer.aiStep`).

use crate::block::Block;
use crate::env::{DamageSource, Event};
use crate::item::{can_harvest, damage_per_tick, Inventory, Item};
use crate::mob::Mob;
use crate::physics::{self, Aabb, Body, Hit, MoveInput, EYE_HEIGHT};
use crate::projectile::{bow_power, Projectile};
use crate::rng::Rng;
use crate::world::World;
use crate::Action;

/// Survival block reach (Java Edition 1.16: 4.5 blocks; entities: [`crate::env::ENTITY_REACH`]).
pub const REACH: f64 = 4.5;
/// Ticks between placements while use is held.
pub const USE_DELAY: u32 = 4;
/// Ticks between consecutive breaks while attack stays held.
pub const DESTROY_DELAY: u32 = 5;
pub const MAX_HEALTH: f32 = 20.0;
/// `invulnerableTime` after a hit; hits land fully again once it is at most half of this.
pub const INVULNERABLE_TICKS: u32 = 20;
/// Knockback strength of a hit from an entity.
pub const KNOCKBACK: f64 = 0.4;
/// Fall distance that is free (`calculateFallDamage`: `ceil(d − 3)`).
pub const SAFE_FALL: f64 = 3.0;
/// Movement input factor while drawing a bow.
pub const USING_ITEM_SLOWDOWN: f64 = 0.2;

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
    /// The block whose screen is open (crafting table, furnace, chest, anvil), or `None`
    /// for the player's own inventory (when `gui_open`).
    pub screen: Option<Block>,
    pub destroy_delay: u32,
    pub health: f32,
    /// Ticks left of `invulnerableTime` and the damage of the hit that started it.
    pub invulnerable: u32,
    pub last_hurt: f32,
    /// Blocks fallen since last on the ground.
    pub fall_distance: f64,
    /// Ticks the bow has been drawn (0: not drawing).
    pub bow_draw: u32,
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
            screen: None,
            destroy_delay: 0,
            health: MAX_HEALTH,
            invulnerable: 0,
            last_hurt: 0.0,
            fall_distance: 0.0,
            bow_draw: 0,
            prev_inventory_key: false,
            prev_attack: false,
        }
    }

    pub fn is_dead(&self) -> bool {
        self.health <= 0.0
    }

    /// `LivingEntity.hurt`: applies `amount` through the invulnerability rule, knocks back
    /// away from `from` when given, and records `PlayerHurt` (and `PlayerDeath`). Returns the
    /// damage dealt.
    pub fn hurt(
        &mut self,
        amount: f32,
        source: DamageSource,
        from: Option<[f64; 3]>,
        events: &mut Vec<Event>,
    ) -> f32 {
        if self.is_dead() || amount <= 0.0 {
            return 0.0;
        }
        let Some((dealt, full)) = hurt_rule(&mut self.invulnerable, &mut self.last_hurt, amount)
        else {
            return 0.0;
        };
        if full {
            if let Some(f) = from {
                self.knockback(f);
            }
        }
        self.health = (self.health - dealt).max(0.0);
        events.push(Event::PlayerHurt {
            source,
            amount: tenths(dealt),
        });
        if self.is_dead() {
            events.push(Event::PlayerDeath { source });
        }
        dealt
    }

    /// `LivingEntity.knockback(0.4, from − pos)`.
    fn knockback(&mut self, from: [f64; 3]) {
        let b = &mut self.body;
        let (dx, dz) = (from[0] - b.pos[0], from[2] - b.pos[2]);
        let len = (dx * dx + dz * dz).sqrt();
        if len < 1e-4 {
            return;
        }
        b.vel[0] = b.vel[0] / 2.0 - dx / len * KNOCKBACK;
        b.vel[2] = b.vel[2] / 2.0 - dz / len * KNOCKBACK;
        if b.on_ground {
            b.vel[1] = (b.vel[1] / 2.0 + KNOCKBACK).min(0.4);
        }
    }

    /// Start-of-tick bookkeeping (`baseTick`): counts down invulnerability.
    pub fn tick_timers(&mut self) {
        self.invulnerable = self.invulnerable.saturating_sub(1);
    }

    /// Fall-distance bookkeeping after a movement tick of `dy` (`Entity.checkFallDamage`);
    /// returns the fall damage on landing.
    pub fn update_fall(&mut self, world: &mut World, dy: f64) -> Option<f32> {
        if dy < 0.0 || self.fall_distance > 0.0 {
            let bb = self.body.aabb();
            let lo = [0, 1, 2].map(|a| (bb.min[a] + 0.001).floor() as i32);
            let hi = [0, 1, 2].map(|a| (bb.max[a] - 0.001).floor() as i32);
            let mut lava = false;
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    for x in lo[0]..=hi[0] {
                        match world.get(x, y, z) {
                            Block::Water => {
                                self.fall_distance = 0.0;
                                return None;
                            }
                            Block::Lava => lava = true,
                            _ => {}
                        }
                    }
                }
            }
            if lava {
                self.fall_distance *= 0.5;
            }
        }
        if self.body.on_ground {
            let d = std::mem::take(&mut self.fall_distance);
            let damage = (d - SAFE_FALL).ceil();
            return (damage > 0.0).then_some(damage as f32);
        }
        if dy < 0.0 {
            self.fall_distance -= dy;
        }
        None
    }

    /// One tick of holding (or not) use for the bow. Returns the power of a shot when use is
    /// released after a draw strong enough to fire (≥ 0.1); the caller then calls
    /// [`Player::shoot`] and spawns the arrow it returns.
    pub fn bow(&mut self, use_: bool) -> Option<f64> {
        let ready =
            self.inventory.held() == Some(Item::Bow) && self.inventory.count(Item::Arrow) > 0;
        if !ready {
            self.bow_draw = 0;
            return None;
        }
        if use_ {
            self.bow_draw += 1;
            return None;
        }
        let ticks = std::mem::take(&mut self.bow_draw);
        let power = bow_power(ticks);
        (ticks > 0 && power >= 0.1).then_some(power)
    }

    /// Fires an arrow of `power`: takes one arrow, wears the bow, records `UseItem`.
    pub fn shoot(&mut self, power: f64, rng: &mut Rng, events: &mut Vec<Event>) -> Projectile {
        self.inventory.remove(Item::Arrow, 1);
        events.push(Event::UseItem { item: Item::Bow });
        if let Some(item) = self.inventory.wear_selected(1) {
            events.push(Event::BreakItem { item });
        }
        let b = &self.body;
        Projectile::from_bow(self.eye(), b.look_dir(), power, b.vel, b.on_ground, rng)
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
            // `E` also closes a block's screen.
            self.screen = None;
        }
        self.prev_inventory_key = a.inventory;
        if self.gui_open {
            self.mining = None;
            self.bow_draw = 0;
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

    /// [`Player::move_input`] with the slowdown of drawing a bow.
    pub fn input_for(&self, a: &Action) -> MoveInput {
        let mut m = Self::move_input(a);
        if self.bow_draw > 0 {
            m.forward *= USING_ITEM_SLOWDOWN;
            m.strafe *= USING_ITEM_SLOWDOWN;
            m.sprint = false;
        }
        m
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
        events.push(Event::MineBlock {
            block,
            pos: hit.pos,
            count: 1,
        });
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
        blockers: &[Mob],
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
            && (cell.intersects(&self.body.aabb())
                || blockers.iter().any(|m| cell.intersects(&m.body.aabb())))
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

    /// Use on an interactive block ([`Block::is_interactive`]) without sneaking opens its
    /// screen (Minecraft's `useItemOn`: the block's `use` comes before the held item's, and
    /// sneaking skips it): emits [`Event::InteractBlock`] and returns true, and the rest of
    /// this tick's use (placing, drawing a bow) does not happen. While the screen is open
    /// the action is ignored as with the inventory; `E` closes it.
    pub fn interact(
        &mut self,
        world: &mut World,
        use_: bool,
        sneak: bool,
        hit: Option<Hit>,
        events: &mut Vec<Event>,
    ) -> bool {
        if !use_ || sneak || self.use_cooldown > 0 {
            return false;
        }
        let Some(hit) = hit else {
            return false;
        };
        let block = world.get(hit.pos[0], hit.pos[1], hit.pos[2]);
        if !block.is_interactive() {
            return false;
        }
        self.use_cooldown = USE_DELAY;
        self.gui_open = true;
        self.screen = Some(block);
        self.mining = None;
        self.bow_draw = 0;
        events.push(Event::InteractBlock {
            block,
            pos: hit.pos,
        });
        true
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

/// Minecraft's hurt rule (`LivingEntity.hurt`), shared by the player and mobs: a full hit
/// starts [`INVULNERABLE_TICKS`] of invulnerability; within its first half a further hit
/// deals only what it exceeds the last one by, and nothing if it is not stronger. Updates the
/// timer and last hit; returns the damage dealt and whether it was a full hit, or `None`.
pub(crate) fn hurt_rule(ticks: &mut u32, last_hurt: &mut f32, amount: f32) -> Option<(f32, bool)> {
    if *ticks > INVULNERABLE_TICKS / 2 {
        if amount <= *last_hurt {
            return None;
        }
        let dealt = amount - *last_hurt;
        *last_hurt = amount;
        Some((dealt, false))
    } else {
        *last_hurt = amount;
        *ticks = INVULNERABLE_TICKS;
        Some((amount, true))
    }
}

/// Damage in tenths of a point, as events carry it.
pub fn tenths(amount: f32) -> u32 {
    (amount * 10.0).round().max(0.0) as u32
}
