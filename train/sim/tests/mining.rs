//! Breaking and placing blocks.
mod common;
use common::flat_env;
use voxel_sim::item::break_ticks;
use voxel_sim::mob::{Mob, MobKind};
use voxel_sim::{Action, Block, Event, Item, Tier, ToolKind};

const WOOD_PICK: Item = Item::Tool(ToolKind::Pickaxe, Tier::Wood);

/// Env with a stone block at eye level two blocks south of the player, who looks at it.
fn facing_stone() -> voxel_sim::Env {
    let mut env = flat_env();
    env.setblock(0, 5, 2, Block::Stone);
    env
}

/// Holds attack until the block breaks; returns the tick (1-based) and its events.
fn mine_until_break(env: &mut voxel_sim::Env) -> (u32, Vec<Event>) {
    let attack = Action {
        attack: true,
        ..Action::noop()
    };
    for t in 1..=400 {
        let r = env.step(&attack);
        if r.info
            .events
            .iter()
            .any(|e| matches!(e, Event::MineBlock { .. }))
        {
            return (t, r.info.events);
        }
        assert!(r.info.events.is_empty(), "tick {t}: {:?}", r.info.events);
    }
    panic!("block never broke");
}

#[test]
fn stone_with_a_wooden_pickaxe_takes_23_ticks_and_drops_cobblestone() {
    // 2 / 1.5 / 30 = 0.0444 per tick → ceil(22.5) = 23.
    assert_eq!(break_ticks(Block::Stone, Some(WOOD_PICK)), Some(23));
    let mut env = facing_stone();
    env.give(WOOD_PICK, 1);
    let (t, events) = mine_until_break(&mut env);
    assert_eq!(t, 23);
    assert_eq!(
        events,
        vec![
            Event::MineBlock {
                block: Block::Stone,
                pos: [0, 5, 2],
                count: 1
            },
            Event::Pickup {
                item: Item::Block(Block::Cobblestone),
                count: 1
            }
        ]
    );
    assert_eq!(env.world.get(0, 5, 2), Block::Air);
    assert_eq!(
        env.player.inventory.count(Item::Block(Block::Cobblestone)),
        1
    );
}

#[test]
fn stone_by_hand_takes_150_ticks_and_drops_nothing() {
    let mut env = facing_stone();
    let (t, events) = mine_until_break(&mut env);
    assert_eq!(t, 150);
    assert_eq!(
        events,
        vec![Event::MineBlock {
            block: Block::Stone,
            pos: [0, 5, 2],
            count: 1
        }]
    );
    assert!(env.player.inventory.summary().is_empty());
}

#[test]
fn releasing_attack_resets_progress() {
    let mut env = facing_stone();
    env.give(WOOD_PICK, 1);
    let attack = Action {
        attack: true,
        ..Action::noop()
    };
    for _ in 0..20 {
        env.step(&attack);
    }
    env.step(&Action::noop());
    let (t, _) = mine_until_break(&mut env);
    assert_eq!(t, 23);
}

#[test]
fn bedrock_never_breaks() {
    let mut env = flat_env();
    env.setblock(0, 5, 2, Block::Bedrock);
    let attack = Action {
        attack: true,
        ..Action::noop()
    };
    for _ in 0..300 {
        assert!(env.step(&attack).info.events.is_empty());
    }
    assert_eq!(env.world.get(0, 5, 2), Block::Bedrock);
}

#[test]
fn out_of_reach_is_not_mined() {
    let mut env = flat_env();
    env.setblock(0, 5, 6, Block::Dirt); // 5.5 blocks away > 4.5 reach
    let attack = Action {
        attack: true,
        ..Action::noop()
    };
    for _ in 0..40 {
        env.step(&attack);
    }
    assert_eq!(env.world.get(0, 5, 6), Block::Dirt);
}

#[test]
fn use_places_against_the_targeted_face_but_not_into_the_player() {
    let mut env = facing_stone();
    env.give(Item::Block(Block::Dirt), 2);
    let r = env.step(&Action {
        use_: true,
        ..Action::noop()
    });
    assert_eq!(
        r.info.events,
        vec![Event::UseItem {
            item: Item::Block(Block::Dirt)
        }]
    );
    // The ray enters the stone through its north face (−z), so dirt goes to (0, 5, 1).
    assert_eq!(env.world.get(0, 5, 1), Block::Dirt);
    assert_eq!(env.player.inventory.count(Item::Block(Block::Dirt)), 1);

    // Looking straight down: the cell above the ground is the player's own feet.
    let mut env = flat_env();
    env.give(Item::Block(Block::Dirt), 1);
    env.step(&Action {
        camera: [90.0, 0.0],
        ..Action::noop()
    });
    for _ in 0..10 {
        assert!(env
            .step(&Action {
                use_: true,
                ..Action::noop()
            })
            .info
            .events
            .is_empty());
    }
    assert_eq!(env.world.get(0, 4, 0), Block::Air);
}

#[test]
fn hotbar_selects_the_tool() {
    let mut env = facing_stone();
    env.give(Item::Block(Block::Dirt), 1); // slot 0
    env.give(WOOD_PICK, 1); // slot 1
    let mut pick = Action {
        attack: true,
        ..Action::noop()
    };
    pick.hotbar[1] = true;
    env.step(&pick);
    assert_eq!(env.player.inventory.held(), Some(WOOD_PICK));
    let (t, _) = mine_until_break(&mut env);
    assert_eq!(t + 1, 23);
}

#[test]
fn sheep_dies_in_two_wooden_sword_hits() {
    let mut env = flat_env();
    let mut sheep = Mob::new(MobKind::Sheep, [0.5, 4.0, 2.0]);
    sheep.wander = false;
    env.mobs.push(sheep);
    env.give(Item::Tool(ToolKind::Sword, Tier::Wood), 1);
    env.step(&Action {
        camera: [30.0, 0.0],
        ..Action::noop()
    });
    // Click: press on odd ticks, release on even ones (entities are hit on the press).
    let click = |t: u32| Action {
        attack: t % 2 == 1,
        ..Action::noop()
    };
    let mut killed_at = None;
    for t in 1..=40 {
        let r = env.step(&click(t));
        if r.info.events.iter().any(|e| {
            matches!(
                e,
                Event::KillEntity {
                    mob: MobKind::Sheep,
                    ..
                }
            )
        }) {
            killed_at = Some(t);
            break;
        }
        if t == 1 {
            assert_eq!(env.mobs[0].health, 4.0);
        }
    }
    // Hit on tick 1, the sword recharges for 13 ticks (and the sheep's 10 invulnerable
    // ticks pass), so the press on tick 15 is the second hit.
    assert_eq!(killed_at, Some(15));
    assert!(env.mobs.is_empty());
}

#[test]
fn sheep_takes_eight_hits_by_hand_and_holding_attack_hits_once() {
    let mut env = flat_env();
    let mut sheep = Mob::new(MobKind::Sheep, [0.5, 4.0, 2.0]);
    sheep.wander = false;
    env.mobs.push(sheep);
    env.step(&Action {
        camera: [30.0, 0.0],
        ..Action::noop()
    });
    let hurts = |events: &[Event]| {
        events
            .iter()
            .filter(|e| matches!(e, Event::EntityHurt { .. }))
            .count()
    };
    // Holding the key: one hit, however long.
    let hold = Action {
        attack: true,
        ..Action::noop()
    };
    let held: Vec<Event> = (0..40).flat_map(|_| env.step(&hold).info.events).collect();
    assert_eq!(hurts(&held), 1);
    assert_eq!(env.mobs[0].health, 7.0);
    env.step(&Action::noop());
    // Clicking every other tick: a hand hit recharges in 5 ticks, but hits inside the
    // sheep's first 10 invulnerable ticks deal nothing, so one lands every 12 ticks.
    let mut landed = Vec::new();
    let mut killed_at = None;
    for t in 1..=200u32 {
        let r = env.step(&Action {
            attack: t % 2 == 1,
            ..Action::noop()
        });
        if hurts(&r.info.events) > 0 {
            landed.push(t);
        }
        if r.info.events.iter().any(|e| {
            matches!(
                e,
                Event::KillEntity {
                    mob: MobKind::Sheep,
                    ..
                }
            )
        }) {
            killed_at = Some(t);
            break;
        }
    }
    assert_eq!(
        landed.len(),
        7,
        "7 more hits of 1 after the first: {landed:?}"
    );
    assert!(landed.windows(2).all(|w| w[1] - w[0] >= 10), "{landed:?}");
    assert_eq!(killed_at, landed.last().copied());
}

#[test]
fn holding_attack_waits_five_ticks_before_the_next_block() {
    let mut env = facing_stone();
    env.setblock(0, 5, 3, Block::Stone); // right behind the first one
    env.give(WOOD_PICK, 1);
    let (first, _) = mine_until_break(&mut env);
    let (second, _) = mine_until_break(&mut env);
    assert_eq!((first, second), (23, 5 + 23));
    // A fresh press skips the delay.
    env.setblock(0, 5, 2, Block::Stone);
    env.setblock(0, 5, 3, Block::Stone);
    mine_until_break(&mut env);
    env.step(&Action::noop());
    let (t, _) = mine_until_break(&mut env);
    assert_eq!(t, 23);
}

#[test]
fn wooden_pickaxe_wears_out_after_59_blocks() {
    let mut env = facing_stone();
    env.give(WOOD_PICK, 1);
    for n in 1..=59 {
        env.setblock(0, 5, 2, Block::Stone);
        let (_, events) = mine_until_break(&mut env);
        let broke = events.contains(&Event::BreakItem { item: WOOD_PICK });
        assert_eq!(broke, n == 59, "block {n}: {events:?}");
    }
    assert_eq!(env.player.inventory.count(WOOD_PICK), 0);
    assert_eq!(
        env.player.inventory.count(Item::Block(Block::Cobblestone)),
        59
    );
}
