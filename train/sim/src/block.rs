//! Block types and their Minecraft properties.
//!
//! Hardness values are the Java Edition ones from the Minecraft Wiki ("Breaking" article and
//! each block's page; the same numbers as `Blocks.java` in 1.16): stone 1.5, cobblestone 2.0,
//! dirt 0.5, grass block 0.6, sand 0.5, gravel 0.6, log 2.0, planks 2.0, ores 3.0, diamond
//! block 5.0, anvil 5.0, crafting table 2.5, furnace 3.5, chest 2.5, leaves 0.2, cactus 0.4,
//! snow block 0.2, torch and flowers 0 (instant), bedrock unbreakable (`None`), water and lava
//! 100 (never broken by hand, not targeted by the crosshair).
//!
//! Harvest rules follow the wiki's "requires tool" column: stone-like blocks need any pickaxe,
//! iron ore a stone pickaxe, gold and diamond ore and the diamond block an iron pickaxe; the
//! snow block needs a shovel. Blocks whose drop needs no tool still break faster with the
//! preferred tool.

/// A tool kind. Blocks name the one that speeds up breaking them; items carry it with a tier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ToolKind {
    Pickaxe,
    Axe,
    Shovel,
    Sword,
}

/// Block ids. The discriminant is the byte stored in chunks, so the order is part of the
/// world format: append, never reorder.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub enum Block {
    #[default]
    Air = 0,
    Stone,
    Dirt,
    Grass,
    Sand,
    Gravel,
    Water,
    Bedrock,
    Log,
    Leaves,
    Planks,
    CoalOre,
    IronOre,
    GoldOre,
    DiamondOre,
    DiamondBlock,
    CraftingTable,
    Furnace,
    Anvil,
    Chest,
    Torch,
    Dandelion,
    Poppy,
    Cactus,
    Snow,
    Cobblestone,
    Lava,
}

/// Static properties of one block type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockProps {
    pub name: &'static str,
    /// Minecraft hardness; `None` is unbreakable (bedrock).
    pub hardness: Option<f64>,
    /// The tool that breaks it faster.
    pub tool: Option<ToolKind>,
    /// Whether the preferred tool is needed for the block to drop anything.
    pub requires_tool: bool,
    /// Minimum harvest level of that tool (wood/gold 0, stone 1, iron 2, diamond 3).
    pub min_level: u8,
    /// Has a full collision box.
    pub solid: bool,
    /// Light and sight pass through (for the renderer and for face culling).
    pub transparent: bool,
    pub liquid: bool,
}

const fn p(
    name: &'static str,
    hardness: Option<f64>,
    tool: Option<ToolKind>,
    requires_tool: bool,
    min_level: u8,
    solid: bool,
    transparent: bool,
) -> BlockProps {
    BlockProps {
        name,
        hardness,
        tool,
        requires_tool,
        min_level,
        solid,
        transparent,
        liquid: false,
    }
}

use ToolKind::{Axe, Pickaxe, Shovel};

/// Indexed by `Block as u8`.
const PROPS: [BlockProps; Block::COUNT] = [
    p("air", Some(0.0), None, false, 0, false, true),
    p("stone", Some(1.5), Some(Pickaxe), true, 0, true, false),
    p("dirt", Some(0.5), Some(Shovel), false, 0, true, false),
    p(
        "grass_block",
        Some(0.6),
        Some(Shovel),
        false,
        0,
        true,
        false,
    ),
    p("sand", Some(0.5), Some(Shovel), false, 0, true, false),
    p("gravel", Some(0.6), Some(Shovel), false, 0, true, false),
    BlockProps {
        liquid: true,
        ..p("water", Some(100.0), None, false, 0, false, true)
    },
    p("bedrock", None, None, false, 0, true, false),
    p("oak_log", Some(2.0), Some(Axe), false, 0, true, false),
    p("oak_leaves", Some(0.2), None, false, 0, true, true),
    p("oak_planks", Some(2.0), Some(Axe), false, 0, true, false),
    p("coal_ore", Some(3.0), Some(Pickaxe), true, 0, true, false),
    p("iron_ore", Some(3.0), Some(Pickaxe), true, 1, true, false),
    p("gold_ore", Some(3.0), Some(Pickaxe), true, 2, true, false),
    p(
        "diamond_ore",
        Some(3.0),
        Some(Pickaxe),
        true,
        2,
        true,
        false,
    ),
    p(
        "diamond_block",
        Some(5.0),
        Some(Pickaxe),
        true,
        2,
        true,
        false,
    ),
    p(
        "crafting_table",
        Some(2.5),
        Some(Axe),
        false,
        0,
        true,
        false,
    ),
    p("furnace", Some(3.5), Some(Pickaxe), true, 0, true, false),
    p("anvil", Some(5.0), Some(Pickaxe), true, 0, true, true),
    p("chest", Some(2.5), Some(Axe), false, 0, true, true),
    p("torch", Some(0.0), None, false, 0, false, true),
    p("dandelion", Some(0.0), None, false, 0, false, true),
    p("poppy", Some(0.0), None, false, 0, false, true),
    p("cactus", Some(0.4), None, false, 0, true, true),
    p("snow_block", Some(0.2), Some(Shovel), true, 0, true, false),
    p(
        "cobblestone",
        Some(2.0),
        Some(Pickaxe),
        true,
        0,
        true,
        false,
    ),
    BlockProps {
        liquid: true,
        ..p("lava", Some(100.0), None, false, 0, false, true)
    },
];

impl Block {
    pub const COUNT: usize = 27;
    /// Every block, in id order.
    pub const ALL: [Block; Block::COUNT] = [
        Block::Air,
        Block::Stone,
        Block::Dirt,
        Block::Grass,
        Block::Sand,
        Block::Gravel,
        Block::Water,
        Block::Bedrock,
        Block::Log,
        Block::Leaves,
        Block::Planks,
        Block::CoalOre,
        Block::IronOre,
        Block::GoldOre,
        Block::DiamondOre,
        Block::DiamondBlock,
        Block::CraftingTable,
        Block::Furnace,
        Block::Anvil,
        Block::Chest,
        Block::Torch,
        Block::Dandelion,
        Block::Poppy,
        Block::Cactus,
        Block::Snow,
        Block::Cobblestone,
        Block::Lava,
    ];

    /// Decodes a stored byte; unknown ids read as air.
    #[inline]
    pub fn from_u8(b: u8) -> Block {
        Block::ALL.get(b as usize).copied().unwrap_or(Block::Air)
    }

    #[inline]
    pub fn props(self) -> &'static BlockProps {
        &PROPS[self as usize]
    }
    pub fn name(self) -> &'static str {
        self.props().name
    }
    pub fn hardness(self) -> Option<f64> {
        self.props().hardness
    }
    pub fn preferred_tool(self) -> Option<ToolKind> {
        self.props().tool
    }
    pub fn requires_tool(self) -> bool {
        self.props().requires_tool
    }
    #[inline]
    pub fn is_solid(self) -> bool {
        self.props().solid
    }
    pub fn is_transparent(self) -> bool {
        self.props().transparent
    }
    pub fn is_liquid(self) -> bool {
        self.props().liquid
    }
    /// The crosshair stops on it (everything but air and liquids).
    pub fn is_targetable(self) -> bool {
        self != Block::Air && !self.is_liquid()
    }
    /// The box it fills within its cell, when it is not the whole cell (torches and flowers;
    /// Minecraft's outline shapes), as `(min, max)` offsets from the cell's corner. Rays and
    /// the crosshair meet only this box; the renderer draws it.
    pub fn shape(self) -> Option<([f64; 3], [f64; 3])> {
        match self {
            Block::Torch => Some(([0.4375, 0.0, 0.4375], [0.5625, 0.625, 0.5625])),
            Block::Dandelion | Block::Poppy => {
                Some(([0.3125, 0.0, 0.3125], [0.6875, 0.625, 0.6875]))
            }
            _ => None,
        }
    }

    /// The world box of this block at cell `(x, y, z)` ([`Block::shape`] or the cell).
    pub fn bounds_at(self, x: i32, y: i32, z: i32) -> ([f64; 3], [f64; 3]) {
        let c = [x as f64, y as f64, z as f64];
        match self.shape() {
            Some((lo, hi)) => (
                [0, 1, 2].map(|i| c[i] + lo[i]),
                [0, 1, 2].map(|i| c[i] + hi[i]),
            ),
            None => (c, c.map(|v| v + 1.0)),
        }
    }

    /// Right-clicking it opens its screen instead of placing a block against it (crafting
    /// table, furnace, chest, anvil).
    pub fn is_interactive(self) -> bool {
        matches!(
            self,
            Block::CraftingTable | Block::Furnace | Block::Chest | Block::Anvil
        )
    }
    /// A placed block may take this cell's place.
    pub fn is_replaceable(self) -> bool {
        self == Block::Air || self.is_liquid()
    }
    /// Ground slipperiness (Minecraft `Block.slipperiness`): 0.6 for every block here (ice
    /// would be 0.98).
    pub fn slipperiness(self) -> f64 {
        0.6
    }

    /// What breaking it yields when it is harvested correctly (see
    /// [`crate::item::can_harvest`]): stone gives cobblestone, grass gives dirt, coal and
    /// diamond ore give the mineral, leaves give nothing (saplings and apples are not
    /// modelled), everything else itself.
    pub fn drop(self) -> Option<(crate::item::Item, u32)> {
        use crate::item::Item;
        match self {
            Block::Air | Block::Water | Block::Lava | Block::Bedrock | Block::Leaves => None,
            Block::Stone => Some((Item::Block(Block::Cobblestone), 1)),
            Block::Grass => Some((Item::Block(Block::Dirt), 1)),
            Block::CoalOre => Some((Item::Coal, 1)),
            Block::DiamondOre => Some((Item::Diamond, 1)),
            b => Some((Item::Block(b), 1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_table_is_in_order() {
        for (i, b) in Block::ALL.iter().enumerate() {
            assert_eq!(*b as usize, i);
            assert_eq!(Block::from_u8(i as u8), *b);
        }
        assert_eq!(Block::from_u8(250), Block::Air);
        assert_eq!(Block::Stone.name(), "stone");
        assert_eq!(Block::Lava.name(), "lava");
    }

    #[test]
    fn minecraft_hardness_values() {
        let want = [
            (Block::Stone, 1.5),
            (Block::Dirt, 0.5),
            (Block::Grass, 0.6),
            (Block::Sand, 0.5),
            (Block::Log, 2.0),
            (Block::Planks, 2.0),
            (Block::IronOre, 3.0),
            (Block::DiamondOre, 3.0),
            (Block::DiamondBlock, 5.0),
            (Block::Anvil, 5.0),
            (Block::CraftingTable, 2.5),
            (Block::Furnace, 3.5),
            (Block::Chest, 2.5),
            (Block::Leaves, 0.2),
        ];
        for (b, h) in want {
            assert_eq!(b.hardness(), Some(h), "{b:?}");
        }
        assert_eq!(Block::Bedrock.hardness(), None);
    }

    #[test]
    fn solidity_and_targeting() {
        assert!(!Block::Air.is_solid());
        assert!(!Block::Water.is_solid() && Block::Water.is_liquid());
        assert!(!Block::Poppy.is_solid() && Block::Poppy.is_targetable());
        assert!(Block::Leaves.is_solid() && Block::Leaves.is_transparent());
        assert!(!Block::Water.is_targetable());
        assert_eq!(
            Block::Stone.drop(),
            Some((crate::item::Item::Block(Block::Cobblestone), 1))
        );
    }
}
