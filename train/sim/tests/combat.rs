//! Combat: bow and arrows, hostile mobs, player health, drops, and the mob commands.
mod common;
use common::flat_env;
use voxel_sim::mob::{Mob, MobKind};
use voxel_sim::projectile::{Projectile, Shooter};
use voxel_sim::rng::Rng;
use voxel_sim::{
    Action, Block, DamageSource, Env, EnvConfig, Event, Item, KillCause, Tier, ToolKind,
};

/// Flat world, player at (0.5, 4, 0.5) facing +z holding a bow with 8 arrows.
fn archer() -> Env {
    let mut env = flat_env();
    env.give(Item::Bow, 1);
    env.give(Item::Arrow, 8);
    env
}

/// A still cow `dist` blocks south of the player; returns its uid.
fn still_cow(env: &mut Env, dist: f64) -> u32 {
    let uid = env.summon(MobKind::Cow, [0.5, 4.0, 0.5 + dist]);
    env.mob_mut(uid).unwrap().wander = false;
    uid
}

/// Turns the camera to look at `p` (absolute pitch/yaw from the current pose).
fn look_at(env: &mut Env, p: [f64; 3]) {
    let eye = env.player.eye();
    let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    let yaw = (-d[0]).atan2(d[2]).to_degrees();
    let pitch = (-d[1])
        .atan2((d[0] * d[0] + d[2] * d[2]).sqrt())
        .to_degrees();
    let b = env.player.body;
    env.step(&Action {
        camera: [(pitch - b.pitch) as f32, (yaw - b.yaw) as f32],
        ..Action::noop()
    });
}

/// Holds use for `ticks`, releases, then waits `after` ticks; returns all events.
fn draw_and_release(env: &mut Env, ticks: usize, after: usize) -> Vec<Event> {
    let hold = Action {
        use_: true,
        ..Action::noop()
    };
    let mut events = Vec::new();
    for _ in 0..ticks {
        events.extend(env.step(&hold).info.events);
    }
    for _ in 0..=after {
        events.extend(env.step(&Action::noop()).info.events);
    }
    events
}

fn cow_hit(events: &[Event]) -> bool {
    events.iter().any(|e| {
        matches!(
            e,
            Event::EntityHurt {
                mob: MobKind::Cow,
                ..
            } | Event::KillEntity {
                mob: MobKind::Cow,
                ..
            }
        )
    })
}

#[test]
fn a_full_draw_hits_a_cow_fifteen_blocks_away() {
    let mut env = archer();
    let uid = still_cow(&mut env, 15.0);
    look_at(&mut env, [0.5, 4.0 + 0.7, 15.5]); // body centre: half the cow's 1.4 height
    let events = draw_and_release(&mut env, 20, 20);
    assert!(events.contains(&Event::UseItem { item: Item::Bow }));
    assert!(cow_hit(&events), "{events:?}");
    // Full power: ceil(~2.9 · 2) = 6, plus a critical 0..=4; a cow has 10.
    match env.mob(uid) {
        Some(cow) => assert!(cow.health <= 4.0, "health {}", cow.health),
        None => assert!(events.contains(&Event::KillEntity {
            mob: MobKind::Cow,
            uid,
            by: KillCause::Arrow
        })),
    }
    assert_eq!(env.player.inventory.count(Item::Arrow), 7);
    assert_eq!(env.player.inventory.slots[0].unwrap().damage, 1, "bow wear");
    assert!(
        env.projectiles().is_empty(),
        "the arrow is used up on a hit"
    );
}

#[test]
fn the_same_shot_ten_degrees_to_the_side_misses() {
    let mut env = archer();
    let uid = still_cow(&mut env, 15.0);
    look_at(&mut env, [0.5, 4.7, 15.5]);
    env.step(&Action {
        camera: [0.0, 10.0],
        ..Action::noop()
    });
    let events = draw_and_release(&mut env, 20, 20);
    assert!(events.contains(&Event::UseItem { item: Item::Bow }));
    assert!(!cow_hit(&events), "{events:?}");
    assert_eq!(env.mob(uid).unwrap().health, 10.0);
    // It landed on the ground somewhere past the cow and stays there.
    assert_eq!(env.projectiles().len(), 1);
    assert!(env.projectiles()[0].stuck_in.is_some());
}

#[test]
fn a_barely_drawn_bow_does_not_fire() {
    let mut env = archer();
    still_cow(&mut env, 15.0);
    look_at(&mut env, [0.5, 4.7, 15.5]);
    let events = draw_and_release(&mut env, 2, 20);
    assert!(!events.contains(&Event::UseItem { item: Item::Bow }));
    assert!(env.projectiles().is_empty());
    assert_eq!(env.player.inventory.count(Item::Arrow), 8);
    // Without arrows, holding use does not draw at all.
    env.clear(Some(Item::Arrow));
    let events = draw_and_release(&mut env, 25, 5);
    assert!(!events.contains(&Event::UseItem { item: Item::Bow }));
}

#[test]
fn an_arrow_stops_at_a_wall_and_spares_the_cow_behind_it() {
    let mut env = archer();
    let uid = still_cow(&mut env, 15.0);
    env.fill([-3, 4, 8], [3, 8, 8], Block::Stone);
    look_at(&mut env, [0.5, 4.7, 15.5]);
    let events = draw_and_release(&mut env, 20, 20);
    assert!(events.contains(&Event::UseItem { item: Item::Bow }));
    assert!(!cow_hit(&events), "{events:?}");
    assert_eq!(env.mob(uid).unwrap().health, 10.0);
    let a = env.projectiles()[0];
    assert!(a.stuck_in.is_some_and(|c| c[2] == 8), "{a:?}");
    assert!(
        a.pos[2] < 8.0 && a.pos[2] > 7.5,
        "stopped at the face: {a:?}"
    );
    // Stuck arrows despawn after 1200 ticks.
    for _ in 0..1200 {
        env.step(&Action::noop());
    }
    assert!(env.projectiles().is_empty());
}

#[test]
fn a_removed_wall_lets_a_stuck_arrow_fall() {
    let mut env = archer();
    env.fill([-3, 4, 8], [3, 8, 8], Block::Stone);
    draw_and_release(&mut env, 20, 10);
    let y0 = env.projectiles()[0].pos[1];
    env.fill([-3, 4, 8], [3, 8, 8], Block::Air);
    for _ in 0..5 {
        env.step(&Action::noop());
    }
    assert!(env.projectiles()[0].pos[1] < y0);
}

/// Steps until the player is dead or `limit` ticks; returns (tick, amount) of each hit.
fn hits(env: &mut Env, limit: u32) -> Vec<(u32, u32, DamageSource)> {
    let mut out = Vec::new();
    for t in 0..limit {
        let r = env.step(&Action::noop());
        for e in &r.info.events {
            if let Event::PlayerHurt { source, amount } = *e {
                out.push((t, amount, source));
            }
        }
        assert_eq!(r.terminated, env.player.health <= 0.0);
        if r.terminated {
            break;
        }
    }
    out
}

#[test]
fn a_zombie_walks_up_and_hits_for_three_every_twenty_ticks_until_the_player_dies() {
    let mut env = flat_env();
    let z = env.summon(MobKind::Zombie, [0.5, 4.0, 8.5]);
    let h = hits(&mut env, 1000);
    assert!(h.len() >= 7, "{h:?}");
    // The first hit needs the walk: 8 blocks at ~2.3 blocks/s.
    assert!(h[0].0 > 30, "{h:?}");
    for w in h.windows(2) {
        assert!(w[1].0 - w[0].0 >= 20, "{h:?}");
    }
    for &(_, amount, source) in &h {
        assert_eq!((amount, source), (30, DamageSource::Mob(MobKind::Zombie)));
    }
    // ceil(20 / 3) = 7 hits.
    assert_eq!(h.len(), 7);
    assert_eq!(env.player.health, 0.0);
    assert!(env.mob(z).is_some());
    // Dead stays dead: terminated on every later step, no more hits.
    let r = env.step(&Action::forward());
    assert!(r.terminated);
    assert!(!r
        .info
        .events
        .iter()
        .any(|e| matches!(e, Event::PlayerHurt { .. })));
}

#[test]
fn a_spider_bites_for_two() {
    let mut env = flat_env();
    env.summon(MobKind::Spider, [0.5, 4.0, 6.5]);
    let h = hits(&mut env, 200);
    assert!(!h.is_empty());
    assert_eq!(h[0].1, 20);
    assert_eq!(h[0].2, DamageSource::Mob(MobKind::Spider));
}

#[test]
fn a_far_zombie_ignores_the_player() {
    let mut env = flat_env();
    let z = env.summon(MobKind::Zombie, [0.5, 4.0, 40.5]);
    env.mob_mut(z).unwrap().wander = false;
    let h = hits(&mut env, 200);
    assert!(h.is_empty());
    assert!(!env.mob(z).unwrap().targeting);
    assert!((env.mob(z).unwrap().body.pos[2] - 40.5).abs() < 1e-6);
}

#[test]
fn a_skeleton_shoots_the_player_from_ten_blocks() {
    let mut env = flat_env();
    env.summon(MobKind::Skeleton, [0.5, 4.0, 10.5]);
    let h = hits(&mut env, 400);
    assert!(h.len() >= 2, "{h:?}");
    for &(_, amount, source) in &h {
        assert_eq!(source, DamageSource::Arrow(Some(MobKind::Skeleton)));
        assert!((10..=60).contains(&amount), "{h:?}");
    }
    assert!(env.player.health < 20.0);
}

#[test]
fn a_wall_stops_a_skeletons_arrows() {
    let mut env = flat_env();
    let s = env.summon(MobKind::Skeleton, [0.5, 4.0, 10.5]);
    env.mob_mut(s).unwrap().wander = false;
    // Let it see and target the player, then wall it off.
    for _ in 0..200 {
        env.step(&Action::noop());
        if env.mob(s).unwrap().targeting {
            break;
        }
    }
    assert!(env.mob(s).unwrap().targeting);
    env.fill([-30, 4, 5], [30, 12, 5], Block::Stone);
    let h = hits(&mut env, 400);
    assert!(h.is_empty(), "{h:?}");
    assert_eq!(env.player.health, 20.0);

    // An arrow aimed straight at the player through the wall sticks in it.
    env.kill(None, None);
    let mut rng = Rng::new(1);
    let shooter = Shooter::Mob {
        uid: 99,
        kind: MobKind::Skeleton,
    };
    let a = Projectile::from_skeleton(
        shooter,
        [0.5, 5.74, 10.5],
        env.player.body.pos,
        1.8,
        &mut rng,
    );
    env.projectiles.clear();
    env.projectiles.push(a);
    assert!(hits(&mut env, 40).is_empty());
    assert!(env.projectiles()[0].stuck_in.is_some_and(|c| c[2] == 5));
    // Without the wall the same arrow hits.
    env.fill([-30, 4, 5], [30, 12, 5], Block::Air);
    env.projectiles.clear();
    env.projectiles.push(a);
    let h = hits(&mut env, 40);
    assert_eq!(h.len(), 1, "{h:?}");
}

#[test]
fn falling_ten_blocks_costs_seven() {
    let mut env = flat_env();
    env.teleport(0.5, 14.0, 0.5, 0.0, 0.0);
    let h = hits(&mut env, 100);
    assert_eq!(h, vec![(h[0].0, 70, DamageSource::Fall)]);
    assert_eq!(env.player.health, 13.0);
    // Three blocks are free.
    env.teleport(0.5, 7.0, 0.5, 0.0, 0.0);
    assert!(hits(&mut env, 100).is_empty());
}

#[test]
fn killing_a_cow_gives_leather_and_beef() {
    let mut env = flat_env();
    let mut cow = Mob::new(MobKind::Cow, [0.5, 4.0, 2.0]);
    cow.wander = false;
    env.mobs.push(cow);
    env.give(Item::Tool(ToolKind::Sword, Tier::Diamond), 1);
    env.step(&Action {
        camera: [30.0, 0.0],
        ..Action::noop()
    });
    let mut events = Vec::new();
    for t in 0..40 {
        events.extend(
            env.step(&Action {
                attack: t % 2 == 0,
                ..Action::noop()
            })
            .info
            .events,
        );
    }
    // 7 + 7 ≥ 10: dead on the second hit. The cow pushed into `mobs` got uid 1 on the
    // first step.
    assert!(events.contains(&Event::KillEntity {
        mob: MobKind::Cow,
        uid: 1,
        by: KillCause::Melee
    }));
    assert!(env.mobs.is_empty());
    let mut beef = 0;
    for e in &events {
        if let Event::Pickup { item, count } = *e {
            assert!(matches!(item, Item::Leather | Item::Beef), "{e:?}");
            if item == Item::Beef {
                beef += count;
            }
        }
    }
    assert!((1..=3).contains(&beef), "{events:?}");
    assert_eq!(env.player.inventory.count(Item::Beef), beef);
    assert!(env.player.inventory.count(Item::Leather) <= 2);
}

#[test]
fn summon_kill_and_mobs_in_box() {
    let mut env = flat_env();
    let a = env.summon(MobKind::Zombie, [5.5, 4.0, 5.5]);
    let b = env.summon(MobKind::Cow, [6.5, 4.0, 5.5]);
    let c = env.summon(MobKind::Cow, [-20.5, 4.0, -20.5]);
    let d = env
        .summon_named("minecraft:spider", [30.5, 4.0, 30.5])
        .unwrap();
    assert!(a < b && b < c && c < d);
    assert_eq!(env.summon_named("creeper", [0.0; 3]), None);
    assert_eq!(env.summon_named("cow", [f64::NAN, 0.0, 0.0]), None);

    let near: Vec<u32> = env
        .mobs_in_box([0.0, 0.0, 0.0], [10.0, 10.0, 10.0])
        .map(|m| m.uid)
        .collect();
    assert_eq!(near, vec![a, b]);
    assert_eq!(env.mobs_in_box([100.0; 3], [110.0; 3]).count(), 0);

    assert_eq!(env.kill(Some(MobKind::Cow), Some(([0.0; 3], [10.0; 3]))), 1);
    assert!(env.mob(b).is_none());
    assert_eq!(env.mob(c).unwrap().kind, MobKind::Cow); // uids survive index shifts
    assert_eq!(env.kill(Some(MobKind::Zombie), None), 1);
    assert_eq!(env.kill(None, None), 2);
    assert!(env.mobs.is_empty());
    // Mobs pushed directly get a uid on the next step.
    env.mobs.push(Mob::new(MobKind::Pig, [2.5, 4.0, 2.5]));
    env.step(&Action::noop());
    assert!(env.mobs[0].uid > d);
}

#[test]
fn hostile_mobs_spawn_from_the_config() {
    let env = Env::new(
        4,
        EnvConfig {
            mobs: 2,
            hostile_mobs: 3,
            ..EnvConfig::flat()
        },
    );
    let kinds: Vec<MobKind> = env.mobs.iter().map(|m| m.kind).collect();
    assert_eq!(kinds.len(), 5);
    assert_eq!(kinds.iter().filter(|k| k.is_hostile()).count(), 3);
}

#[test]
fn same_seed_with_hostile_mobs_gives_identical_states() {
    let cfg = EnvConfig {
        mobs: 3,
        hostile_mobs: 6,
        spawn_radius: 4.0,
        ..EnvConfig::flat()
    };
    let acts: Vec<Action> = {
        let mut r = Rng::new(3);
        (0..300)
            .map(|_| Action {
                forward: r.below(3) == 0,
                jump: r.below(10) == 0,
                attack: r.below(2) == 0,
                use_: r.below(30) > 3,
                camera: [0.0, r.range_f64(-10.0, 10.0) as f32],
                ..Action::noop()
            })
            .collect()
    };
    let mut envs = [Env::new(7, cfg), Env::new(7, cfg)];
    for e in &mut envs {
        e.give(Item::Bow, 1);
        e.give(Item::Arrow, 64);
    }
    let mut hurt = 0;
    let mut arrows = 0;
    for a in &acts {
        let [x, y] = &mut envs;
        let (rx, ry) = (x.step(a), y.step(a));
        assert_eq!(rx, ry);
        assert_eq!(x.state_hash(), y.state_hash());
        hurt += rx
            .info
            .events
            .iter()
            .filter(|e| matches!(e, Event::PlayerHurt { .. } | Event::EntityHurt { .. }))
            .count();
        arrows = arrows.max(x.projectiles().len());
    }
    assert!(hurt > 0 && arrows > 0, "hurt {hurt}, arrows {arrows}");
    // Another seed differs.
    let mut other = Env::new(8, cfg);
    for a in &acts {
        other.step(a);
    }
    assert_ne!(other.state_hash(), envs[0].state_hash());
}

/// Arrows are drawn: in flight, seen by the player's own view through `Env::observe`, and
/// stuck in a wall, seen from the side, with their own pixel ids.
#[test]
fn arrows_are_rendered_with_their_own_ids() {
    use voxel_sim::render::{projectile_id, Camera, PixelId, Renderer, View};
    let mut env = archer();
    let mut r = Renderer::new(Camera::minerl(224, 224));
    let arrow_pixels = |r: &Renderer| {
        r.ids
            .iter()
            .filter(|&&i| matches!(PixelId::decode(i), PixelId::Projectile(_)))
            .count()
    };
    // Into a wall 6 blocks ahead; on the tick after release the arrow flies ahead of the eye.
    env.fill([-3, 4, 7], [3, 8, 7], Block::Stone);
    draw_and_release(&mut env, 20, 0);
    assert_eq!(env.projectiles().len(), 1);
    env.observe(&mut r);
    assert!(arrow_pixels(&r) > 0, "the arrow in flight is in view");
    for _ in 0..5 {
        env.step(&Action::noop());
    }
    let a = env.projectiles()[0];
    assert!(a.stuck_in.is_some(), "stuck in the wall by now");
    assert!(
        a.facing[2] > 0.9,
        "it points the way it flew: {:?}",
        a.facing
    );
    // From the side, two blocks off, level with it: a long thin shape with the arrow's id.
    let view = View {
        eye: [a.pos[0] + 2.0, a.pos[1], a.pos[2] - 0.25],
        yaw: 90.0,
        pitch: 0.0,
    };
    let (mut rgb, mut ids) = (vec![0u8; 3 * 224 * 224], vec![0u32; 224 * 224]);
    r.render_with_arrows(
        &env.world,
        &view,
        &[],
        env.projectiles(),
        &mut rgb,
        &mut ids,
    );
    let mine: Vec<usize> = (0..ids.len())
        .filter(|&k| ids[k] == projectile_id(0))
        .collect();
    assert!(mine.len() > 30, "{} arrow pixels", mine.len());
    let (cols, rows): (Vec<usize>, Vec<usize>) = mine.iter().map(|&k| (k % 224, k / 224)).unzip();
    let span = |v: &[usize]| v.iter().max().unwrap() - v.iter().min().unwrap();
    assert!(
        span(&cols) > 2 * span(&rows),
        "long and thin: {} × {}",
        span(&cols),
        span(&rows)
    );
    // Without the arrow those pixels show something else.
    r.render(&env.world, &view, &[], &mut rgb, &mut ids);
    assert!(mine.iter().all(|&k| ids[k] != projectile_id(0)));
}

/// Top horizontal speed (blocks/s) of mob `uid` over `ticks`, stepping with no-op actions.
fn top_speed(env: &mut Env, uid: u32, ticks: usize) -> f64 {
    let mut best = 0.0f64;
    for _ in 0..ticks {
        let Some(before) = env.mob(uid).map(|m| m.body.pos) else {
            break;
        };
        env.step(&Action::noop());
        let Some(after) = env.mob(uid).map(|m| m.body.pos) else {
            break;
        };
        best = best.max((after[0] - before[0]).hypot(after[2] - before[2]) * 20.0);
    }
    best
}

/// Mobs walk at vanilla speed: the player's 4.317 b/s scaled by speed² / 0.1 (mob input is
/// the speed attribute): a wandering cow 1.73 b/s, a chasing zombie 2.28 b/s.
#[test]
fn mobs_walk_at_vanilla_speed() {
    let vanilla = |k: MobKind| 4.317 * k.speed() * k.speed() / 0.1;
    let mut env = flat_env();
    let cow = env.summon(MobKind::Cow, [20.5, 4.0, 20.5]);
    let v = top_speed(&mut env, cow, 1200);
    assert!(
        (v / vanilla(MobKind::Cow) - 1.0).abs() < 0.03,
        "cow {v:.3} b/s"
    );

    let mut env = flat_env();
    let zombie = env.summon(MobKind::Zombie, [0.5, 4.0, 30.5]);
    env.mob_mut(zombie).unwrap().wander = false;
    let v = top_speed(&mut env, zombie, 200);
    assert!(
        (v / vanilla(MobKind::Zombie) - 1.0).abs() < 0.03,
        "zombie {v:.3} b/s"
    );
}

/// A flower only stops the crosshair where its small box is: a cow behind a poppy's cell is
/// hit past it, and looking at the poppy itself targets the poppy.
#[test]
fn the_crosshair_passes_beside_a_flower() {
    let mut env = flat_env();
    env.setblock(0, 4, 1, Block::Poppy);
    let uid = still_cow(&mut env, 2.0);
    look_at(&mut env, [0.5, 4.7, 2.5]);
    let hit = env.player.target(&mut env.world);
    assert_ne!(
        hit.map(|h| h.pos),
        Some([0, 4, 1]),
        "the ray misses the poppy's box"
    );
    let r = env.step(&Action {
        attack: true,
        ..Action::noop()
    });
    assert!(cow_hit(&r.info.events), "{:?}", r.info.events);
    assert!(env.mob(uid).unwrap().health < MobKind::Cow.max_health());
    look_at(&mut env, [0.5, 4.3, 1.5]);
    assert_eq!(
        env.player.target(&mut env.world).map(|h| h.pos),
        Some([0, 4, 1])
    );
}
