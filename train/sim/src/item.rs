//! Items, the break-time rule and the player inventory (9 hotbar slots + 27 main slots).
//!
//! Break time (Minecraft Wiki, "Breaking", Java Edition):
//! `speed` = tier speed (wood 2, stone 4, iron 6, diamond 8, gold 12) when the held tool is the
//! block's preferred tool, else 1; damage per tick = `speed / hardness / 30` when the block can
//! be harvested with what is held, else `/ 100`; the block breaks on the tick the summed
//! damage reaches 1, so it takes `ceil(hardness * divisor / speed)` ticks (×5 while airborne).
//!
//! Tools wear by one use per block broken (two for swords) and vanish at their durability.

use crate::block::{Block, ToolKind};
use std::collections::BTreeMap;

/// Tool material.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Tier {
    Wood,
    Stone,
    Iron,
    Gold,
    Diamond,
}

impl Tier {
    /// Mining speed multiplier with the right tool.
    pub fn speed(self) -> f64 {
        match self {
            Tier::Wood => 2.0,
            Tier::Stone => 4.0,
            Tier::Iron => 6.0,
            Tier::Diamond => 8.0,
            Tier::Gold => 12.0,
        }
    }
    /// Harvest level (what ores it can mine).
    pub fn level(self) -> u8 {
        match self {
            Tier::Wood | Tier::Gold => 0,
            Tier::Stone => 1,
            Tier::Iron => 2,
            Tier::Diamond => 3,
        }
    }
    /// Sword attack damage (Java 1.9+): wood 4, gold 4, stone 5, iron 6, diamond 7.
    pub fn sword_damage(self) -> f32 {
        match self {
            Tier::Wood | Tier::Gold => 4.0,
            Tier::Stone => 5.0,
            Tier::Iron => 6.0,
            Tier::Diamond => 7.0,
        }
    }
}

/// Anything that can sit in an inventory slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Item {
    Block(Block),
    Tool(ToolKind, Tier),
    Bow,
    Arrow,
    Coal,
    Diamond,
    Stick,
    // Mob drops (Minecraft Wiki, each mob's "Drops" section; see `MobKind::drops`).
    /// White wool: the block is not in [`Block`], so it stays an item here.
    Wool,
    /// Raw meats (`minecraft:mutton`, `beef`, `porkchop`, `chicken`, `rabbit`).
    Mutton,
    Beef,
    Porkchop,
    Chicken,
    Rabbit,
    Leather,
    Feather,
    RottenFlesh,
    Bone,
    String,
    SpiderEye,
    RabbitHide,
    RabbitFoot,
}

impl Item {
    pub fn max_stack(self) -> u32 {
        match self {
            Item::Tool(..) | Item::Bow => 1,
            _ => 64,
        }
    }

    /// Uses before it breaks (Minecraft Wiki "Durability"): wood 59, stone 131, iron 250,
    /// gold 32, diamond 1561, bow 384; `None` for items that do not wear.
    pub fn max_durability(self) -> Option<u32> {
        match self {
            Item::Tool(_, t) => Some(match t {
                Tier::Wood => 59,
                Tier::Stone => 131,
                Tier::Iron => 250,
                Tier::Gold => 32,
                Tier::Diamond => 1561,
            }),
            Item::Bow => Some(384),
            _ => None,
        }
    }
}

/// Whether breaking `block` while holding `held` drops its item.
pub fn can_harvest(block: Block, held: Option<Item>) -> bool {
    let props = block.props();
    if !props.requires_tool {
        return true;
    }
    match held {
        Some(Item::Tool(kind, tier)) => Some(kind) == props.tool && tier.level() >= props.min_level,
        _ => false,
    }
}

/// Damage added per tick of holding attack on `block`; `None` when it cannot be broken.
/// Infinite for zero-hardness blocks (they break on the first tick).
pub fn damage_per_tick(block: Block, held: Option<Item>, on_ground: bool) -> Option<f64> {
    let hardness = block.hardness()?;
    if block.is_liquid() || block == Block::Air {
        return None;
    }
    if hardness == 0.0 {
        return Some(f64::INFINITY);
    }
    let speed = match held {
        Some(Item::Tool(kind, tier)) if Some(kind) == block.preferred_tool() => tier.speed(),
        _ => 1.0,
    };
    let divisor = if can_harvest(block, held) {
        30.0
    } else {
        100.0
    };
    let airborne = if on_ground { 1.0 } else { 5.0 };
    Some(speed / hardness / divisor / airborne)
}

/// Ticks to break `block` standing on the ground, computed without summing floats.
pub fn break_ticks(block: Block, held: Option<Item>) -> Option<u32> {
    let hardness = block.hardness()?;
    let dpt = damage_per_tick(block, held, true)?;
    if dpt.is_infinite() {
        return Some(1);
    }
    let speed = match held {
        Some(Item::Tool(kind, tier)) if Some(kind) == block.preferred_tool() => tier.speed(),
        _ => 1.0,
    };
    let divisor = if can_harvest(block, held) {
        30.0
    } else {
        100.0
    };
    Some(((hardness * divisor / speed) - 1e-9).ceil().max(1.0) as u32)
}

/// One occupied slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Stack {
    pub item: Item,
    pub count: u32,
    /// Uses spent, for items with a durability.
    pub damage: u32,
}

pub const HOTBAR_SLOTS: usize = 9;
pub const MAIN_SLOTS: usize = 27;
pub const SLOTS: usize = HOTBAR_SLOTS + MAIN_SLOTS;

/// Slots 0..9 are the hotbar, 9..36 the main inventory (Minecraft's player slot numbering).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Inventory {
    pub slots: [Option<Stack>; SLOTS],
    /// Selected hotbar slot, 0..9.
    pub selected: usize,
}

impl Default for Inventory {
    fn default() -> Self {
        Inventory {
            slots: [None; SLOTS],
            selected: 0,
        }
    }
}

impl Inventory {
    /// Adds up to `count`, filling matching stacks first, then empty slots in slot order
    /// (hotbar first), like a Minecraft pickup. Returns how many fit.
    pub fn add(&mut self, item: Item, count: u32) -> u32 {
        let max = item.max_stack();
        let mut left = count;
        for s in self.slots.iter_mut().flatten() {
            if left == 0 {
                break;
            }
            if s.item == item && s.count < max {
                let n = left.min(max - s.count);
                s.count += n;
                left -= n;
            }
        }
        for slot in self.slots.iter_mut() {
            if left == 0 {
                break;
            }
            if slot.is_none() {
                let n = left.min(max);
                *slot = Some(Stack {
                    item,
                    count: n,
                    damage: 0,
                });
                left -= n;
            }
        }
        count - left
    }

    /// Removes up to `count` of `item`, last slots first. Returns how many were removed.
    pub fn remove(&mut self, item: Item, count: u32) -> u32 {
        let mut left = count;
        for slot in self.slots.iter_mut().rev() {
            if left == 0 {
                break;
            }
            if let Some(s) = slot {
                if s.item == item {
                    let n = left.min(s.count);
                    s.count -= n;
                    left -= n;
                    if s.count == 0 {
                        *slot = None;
                    }
                }
            }
        }
        count - left
    }

    pub fn count(&self, item: Item) -> u32 {
        self.slots
            .iter()
            .flatten()
            .filter(|s| s.item == item)
            .map(|s| s.count)
            .sum()
    }

    pub fn clear(&mut self) {
        self.slots = [None; SLOTS];
    }

    /// The item in the selected hotbar slot (nothing when `selected` is not a hotbar slot).
    pub fn held(&self) -> Option<Item> {
        self.selected_slot()?.map(|s| s.item)
    }

    fn selected_slot(&self) -> Option<&Option<Stack>> {
        self.slots[..HOTBAR_SLOTS].get(self.selected)
    }

    fn selected_slot_mut(&mut self) -> Option<&mut Option<Stack>> {
        self.slots[..HOTBAR_SLOTS].get_mut(self.selected)
    }

    /// Takes one item out of the selected slot.
    pub fn take_one_selected(&mut self) -> Option<Item> {
        let slot = self.selected_slot_mut()?;
        let s = slot.as_mut()?;
        let item = s.item;
        s.count -= 1;
        if s.count == 0 {
            *slot = None;
        }
        Some(item)
    }

    /// Wears the selected item by `uses` (a tool breaking a block: 1, a sword: 2; hitting a
    /// mob: sword 1, other tools 2). Returns the item if it broke and vanished.
    pub fn wear_selected(&mut self, uses: u32) -> Option<Item> {
        let slot = self.selected_slot_mut()?;
        let s = slot.as_mut()?;
        let max = s.item.max_durability()?;
        s.damage += uses;
        if s.damage < max {
            return None;
        }
        let item = s.item;
        *slot = None;
        Some(item)
    }

    /// Total count per item.
    pub fn summary(&self) -> BTreeMap<Item, u32> {
        let mut m = BTreeMap::new();
        for s in self.slots.iter().flatten() {
            *m.entry(s.item).or_insert(0) += s.count;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WOOD_PICK: Item = Item::Tool(ToolKind::Pickaxe, Tier::Wood);

    #[test]
    fn stone_break_ticks_match_the_wiki() {
        assert_eq!(break_ticks(Block::Stone, Some(WOOD_PICK)), Some(23));
        assert_eq!(break_ticks(Block::Stone, None), Some(150));
        assert_eq!(break_ticks(Block::Dirt, None), Some(15));
        assert_eq!(
            break_ticks(Block::Log, Some(Item::Tool(ToolKind::Axe, Tier::Stone))),
            Some(15)
        );
        assert_eq!(break_ticks(Block::Poppy, None), Some(1));
        assert_eq!(break_ticks(Block::Bedrock, Some(WOOD_PICK)), None);
    }

    #[test]
    fn harvest_levels() {
        assert!(!can_harvest(Block::Stone, None));
        assert!(can_harvest(Block::Stone, Some(WOOD_PICK)));
        assert!(!can_harvest(Block::IronOre, Some(WOOD_PICK)));
        assert!(can_harvest(
            Block::IronOre,
            Some(Item::Tool(ToolKind::Pickaxe, Tier::Stone))
        ));
        assert!(!can_harvest(
            Block::DiamondOre,
            Some(Item::Tool(ToolKind::Pickaxe, Tier::Stone))
        ));
        assert!(can_harvest(Block::Log, None));
    }

    #[test]
    fn inventory_stacks_and_overflows() {
        let mut inv = Inventory::default();
        assert_eq!(inv.add(Item::Block(Block::Dirt), 100), 100);
        assert_eq!(inv.slots[0].unwrap().count, 64);
        assert_eq!(inv.slots[1].unwrap().count, 36);
        assert_eq!(inv.add(WOOD_PICK, 2), 2);
        assert_eq!(inv.slots[3].unwrap().item, WOOD_PICK);
        assert_eq!(inv.add(Item::Block(Block::Stone), 64 * 40), 64 * 32);
        assert_eq!(inv.remove(Item::Block(Block::Dirt), 50), 50);
        assert_eq!(inv.count(Item::Block(Block::Dirt)), 50);
        inv.clear();
        assert!(inv.summary().is_empty());
    }

    #[test]
    fn a_wooden_pickaxe_breaks_after_59_uses() {
        let mut inv = Inventory::default();
        inv.add(WOOD_PICK, 1);
        inv.add(Item::Block(Block::Dirt), 1);
        for _ in 0..58 {
            assert_eq!(inv.wear_selected(1), None);
        }
        assert_eq!(inv.wear_selected(1), Some(WOOD_PICK));
        assert_eq!(inv.held(), None);
        inv.selected = 1;
        assert_eq!(inv.wear_selected(1), None);
        assert_eq!(inv.count(Item::Block(Block::Dirt)), 1);
    }
}
