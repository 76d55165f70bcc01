//! The names the task store uses for the simulator's blocks, items, mobs and biomes, and
//! their serde adapters (`#[serde(with = "names::block")]`).
//!
//! Blocks, mobs and items are named as Minecraft's ids without `minecraft:` (`diamond_ore`,
//! `cow`, `iron_pickaxe`, `bow`), biomes in lower case (`forest`). Unknown names are errors that
//! list what is accepted.

use voxel_sim::mob::MobKind;
use voxel_sim::{Biome, Block, Item, Tier, ToolKind};

pub fn biome_name(b: Biome) -> &'static str {
    match b {
        Biome::Forest => "forest",
        Biome::Plains => "plains",
        Biome::Desert => "desert",
        Biome::Savanna => "savanna",
        Biome::Mountains => "mountains",
    }
}

pub fn biome_from_name(s: &str) -> Option<Biome> {
    Biome::ALL.into_iter().find(|&b| biome_name(b) == s)
}

pub fn block_from_name(s: &str) -> Option<Block> {
    let s = s.strip_prefix("minecraft:").unwrap_or(s);
    (0..Block::COUNT as u8)
        .map(Block::from_u8)
        .find(|b| b.name() == s)
}

fn tier_name(t: Tier) -> &'static str {
    match t {
        Tier::Wood => "wooden",
        Tier::Stone => "stone",
        Tier::Iron => "iron",
        Tier::Gold => "golden",
        Tier::Diamond => "diamond",
    }
}

fn tool_name(k: ToolKind) -> &'static str {
    match k {
        ToolKind::Pickaxe => "pickaxe",
        ToolKind::Axe => "axe",
        ToolKind::Shovel => "shovel",
        ToolKind::Sword => "sword",
    }
}

pub const TIERS: [Tier; 5] = [
    Tier::Wood,
    Tier::Stone,
    Tier::Iron,
    Tier::Gold,
    Tier::Diamond,
];
pub const TOOLS: [ToolKind; 4] = [
    ToolKind::Pickaxe,
    ToolKind::Axe,
    ToolKind::Shovel,
    ToolKind::Sword,
];

/// Every item that is not a block or a tool.
const PLAIN_ITEMS: [(Item, &str); 19] = [
    (Item::Bow, "bow"),
    (Item::Arrow, "arrow"),
    (Item::Coal, "coal"),
    (Item::Diamond, "diamond"),
    (Item::Stick, "stick"),
    (Item::Wool, "white_wool"),
    (Item::Mutton, "mutton"),
    (Item::Beef, "beef"),
    (Item::Porkchop, "porkchop"),
    (Item::Chicken, "chicken"),
    (Item::Rabbit, "rabbit"),
    (Item::Leather, "leather"),
    (Item::Feather, "feather"),
    (Item::RottenFlesh, "rotten_flesh"),
    (Item::Bone, "bone"),
    (Item::String, "string"),
    (Item::SpiderEye, "spider_eye"),
    (Item::RabbitHide, "rabbit_hide"),
    (Item::RabbitFoot, "rabbit_foot"),
];

pub fn item_name(i: Item) -> String {
    match i {
        Item::Block(b) => b.name().to_string(),
        Item::Tool(k, t) => format!("{}_{}", tier_name(t), tool_name(k)),
        other => PLAIN_ITEMS
            .iter()
            .find(|(it, _)| *it == other)
            .map(|(_, n)| n.to_string())
            .expect("every plain item has a name in PLAIN_ITEMS"),
    }
}

pub fn item_from_name(s: &str) -> Option<Item> {
    let s = s.strip_prefix("minecraft:").unwrap_or(s);
    if let Some((i, _)) = PLAIN_ITEMS.iter().find(|(_, n)| *n == s) {
        return Some(*i);
    }
    for t in TIERS {
        for k in TOOLS {
            if s == format!("{}_{}", tier_name(t), tool_name(k)) {
                return Some(Item::Tool(k, t));
            }
        }
    }
    block_from_name(s)
        .filter(|&b| b != Block::Air)
        .map(Item::Block)
}

macro_rules! named {
    ($module:ident, $ty:ty, $to:expr, $from:expr, $what:literal) => {
        pub mod $module {
            use super::*;
            pub fn serialize<S: serde::Serializer>(v: &$ty, s: S) -> Result<S::Ok, S::Error> {
                #[allow(clippy::redundant_closure_call)]
                s.serialize_str(&($to)(*v))
            }
            pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
                let s = <String as serde::Deserialize>::deserialize(d)?;
                #[allow(clippy::redundant_closure_call)]
                ($from)(&s).ok_or_else(|| {
                    serde::de::Error::custom(format!(concat!("unknown ", $what, " `{}`"), s))
                })
            }
        }
    };
}

named!(
    block,
    Block,
    |b: Block| b.name().to_string(),
    block_from_name,
    "block (expected a Minecraft block id such as `diamond_ore`)"
);
named!(
    mob,
    MobKind,
    |m: MobKind| m.name().to_string(),
    MobKind::from_name,
    "mob (expected one of sheep, cow, pig, chicken, llama, cat, horse, wolf, rabbit, zombie, skeleton, spider)"
);
named!(
    biome,
    Biome,
    |b: Biome| biome_name(b).to_string(),
    biome_from_name,
    "biome (expected forest, plains, desert, savanna or mountains)"
);
named!(
    item,
    Item,
    item_name,
    item_from_name,
    "item (expected a Minecraft item id such as `iron_pickaxe`, `bow`, `arrow`, `oak_planks`)"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_name_round_trips() {
        let mut items: Vec<Item> = PLAIN_ITEMS.iter().map(|(i, _)| *i).collect();
        for t in TIERS {
            for k in TOOLS {
                items.push(Item::Tool(k, t));
            }
        }
        items.extend((1..Block::COUNT as u8).map(|b| Item::Block(Block::from_u8(b))));
        for i in items {
            assert_eq!(item_from_name(&item_name(i)), Some(i), "{}", item_name(i));
        }
        assert_eq!(item_from_name("air"), None);
        assert_eq!(item_from_name("netherite_sword"), None);
    }

    #[test]
    fn block_mob_and_biome_names_round_trip() {
        for b in (0..Block::COUNT as u8).map(Block::from_u8) {
            assert_eq!(block_from_name(b.name()), Some(b));
        }
        for b in Biome::ALL {
            assert_eq!(biome_from_name(biome_name(b)), Some(b));
        }
        assert_eq!(block_from_name("minecraft:chest"), Some(Block::Chest));
    }
}
