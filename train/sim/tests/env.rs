//! Env determinism and the parallel VecEnv.
mod common;
use voxel_sim::rng::Rng;
use voxel_sim::{Action, Block, Env, EnvConfig, Item, Tier, ToolKind, VecEnv};

/// A reproducible, busy action stream: movement, jumps, camera, attack, use, hotbar.
fn actions(seed: u64, n: usize) -> Vec<Action> {
    let mut r = Rng::new(seed);
    (0..n)
        .map(|_| {
            let mut a = Action {
                forward: r.below(3) > 0,
                back: r.below(10) == 0,
                left: r.below(6) == 0,
                right: r.below(6) == 0,
                jump: r.below(8) == 0,
                sneak: r.below(12) == 0,
                sprint: r.below(3) == 0,
                attack: r.below(2) == 0,
                use_: r.below(10) == 0,
                camera: [
                    r.range_f64(-5.0, 8.0) as f32,
                    r.range_f64(-15.0, 15.0) as f32,
                ],
                ..Action::noop()
            };
            if r.below(20) == 0 {
                a.hotbar[r.below(3) as usize] = true;
            }
            a
        })
        .collect()
}

fn equipped(seed: u64) -> Env {
    let mut env = Env::new(
        seed,
        EnvConfig {
            mobs: 4,
            ..EnvConfig::default()
        },
    );
    env.give(Item::Tool(ToolKind::Pickaxe, Tier::Stone), 1);
    env.give(Item::Block(Block::Dirt), 32);
    env.give(Item::Tool(ToolKind::Shovel, Tier::Wood), 1);
    env
}

#[test]
fn same_seed_and_actions_give_identical_states() {
    let acts = actions(11, 400);
    let mut a = equipped(5);
    let mut b = equipped(5);
    let mut events = 0;
    for act in &acts {
        let ra = a.step(act);
        let rb = b.step(act);
        assert_eq!(ra, rb);
        assert_eq!(a.state_hash(), b.state_hash());
        events += ra.info.events.len();
    }
    assert_eq!(a.world.content_hash(), b.world.content_hash());
    assert_eq!(a.player.inventory, b.player.inventory);
    // The run must actually do things, or the comparison proves little.
    let moved = (a.player.body.pos[0] - 0.5).abs() + (a.player.body.pos[2] - 0.5).abs();
    assert!(moved > 1.0 && events > 0, "moved {moved}, events {events}");

    let mut c = equipped(5);
    for act in &actions(12, 400) {
        c.step(act);
    }
    assert_ne!(a.state_hash(), c.state_hash());
}

#[test]
fn reset_restores_the_initial_state() {
    let mut env = Env::new(8, EnvConfig::default());
    let first = env.info();
    let h0 = env.state_hash();
    for act in &actions(2, 100) {
        env.step(act);
    }
    assert_eq!(env.reset(), first);
    assert_eq!(env.state_hash(), h0);
}

#[test]
fn truncates_at_max_steps() {
    let mut env = Env::new(
        1,
        EnvConfig {
            max_steps: 5,
            ..EnvConfig::flat()
        },
    );
    let r: Vec<bool> = (0..5)
        .map(|_| env.step(&Action::noop()).truncated)
        .collect();
    assert_eq!(r, [false, false, false, false, true]);
}

#[test]
fn inventory_key_toggles_on_the_press_and_freezes_input() {
    let mut env = common::flat_env();
    let e = Action {
        inventory: true,
        ..Action::noop()
    };
    env.step(&e);
    env.step(&e); // still held: no second toggle
    assert!(env.player.gui_open);
    let z0 = env.player.body.pos[2];
    for _ in 0..5 {
        env.step(&Action::forward());
    }
    assert_eq!(env.player.body.pos[2], z0);
    env.step(&e);
    assert!(!env.player.gui_open);
}

#[test]
fn vec_env_matches_serial_stepping() {
    let seeds = [1, 2, 3, 4, 5];
    let cfg = EnvConfig {
        mobs: 2,
        ..EnvConfig::default()
    };
    let mut venv = VecEnv::new(&seeds, cfg, 2);
    let mut serial: Vec<Env> = seeds.iter().map(|&s| Env::new(s, cfg)).collect();
    let streams: Vec<Vec<Action>> = seeds.iter().map(|&s| actions(s + 100, 60)).collect();
    for t in 0..60 {
        let acts: Vec<Action> = streams.iter().map(|s| s[t]).collect();
        let got = venv.step(&acts);
        let want: Vec<_> = serial
            .iter_mut()
            .zip(&acts)
            .map(|(e, a)| e.step(a))
            .collect();
        assert_eq!(got, want);
    }
}

#[test]
fn spawn_is_on_the_ground() {
    let mut env = Env::new(21, EnvConfig::default());
    for _ in 0..5 {
        env.step(&Action::noop());
    }
    assert!(env.player.body.on_ground, "{:?}", env.player.body.pos);
}

/// Use on a crafting table opens its screen (and places nothing); while it is open the
/// player doesn't move; `E` closes it; sneak + use places the held block against it.
#[test]
fn use_opens_an_interactive_block_and_sneaking_places_against_it() {
    use voxel_sim::{Block, Event, Item};
    let mut env = common::flat_env();
    env.world.set(0, 5, 2, Block::CraftingTable);
    env.give(Item::Block(Block::Dirt), 4);
    let use_ = Action {
        use_: true,
        ..Action::noop()
    };
    let r = env.step(&use_);
    assert_eq!(
        r.info.events,
        vec![Event::InteractBlock {
            block: Block::CraftingTable,
            pos: [0, 5, 2]
        }]
    );
    assert!(env.player.gui_open);
    assert_eq!(env.player.screen, Some(Block::CraftingTable));
    assert_eq!(env.player.inventory.count(Item::Block(Block::Dirt)), 4);
    let before = env.player.body.pos;
    for _ in 0..10 {
        env.step(&Action::forward());
    }
    assert_eq!(env.player.body.pos, before, "a screen is open: no movement");
    env.step(&Action {
        inventory: true,
        ..Action::noop()
    });
    assert!(
        !env.player.gui_open && env.player.screen.is_none(),
        "E closes it"
    );
    // The use delay (4 ticks) runs out first.
    for _ in 0..4 {
        env.step(&Action::noop());
    }
    let r = env.step(&Action {
        use_: true,
        sneak: true,
        ..Action::noop()
    });
    assert!(
        r.info.events.contains(&Event::UseItem {
            item: Item::Block(Block::Dirt)
        }),
        "{:?}",
        r.info.events
    );
    assert_eq!(
        env.world.get(0, 5, 1),
        Block::Dirt,
        "placed on the table's near face"
    );
}
