//! Bad input to the public API is refused or contained: no panic, no hang, no NaN state.

mod common;
use common::flat_env;
use voxel_sim::mob::MobKind;
use voxel_sim::physics::raycast;
use voxel_sim::{Action, Item};

#[test]
fn teleport_refuses_non_finite_and_out_of_border_positions() {
    let mut env = flat_env();
    let before = env.player.body;
    for (x, y, z) in [
        (f64::NAN, 4.0, 0.0),
        (0.0, f64::INFINITY, 0.0),
        (3.1e7, 4.0, 0.0),
        (0.0, 4.0, -3.1e7),
    ] {
        assert!(!env.teleport(x, y, z, 0.0, 0.0), "{x} {y} {z}");
    }
    assert!(!env.teleport(0.5, 4.0, 0.5, f64::NAN, 0.0));
    assert_eq!(env.player.body, before);
    assert!(env.teleport(2.5, 4.0, 2.5, 90.0, 10.0));
    assert_eq!(env.player.body.pos, [2.5, 4.0, 2.5]);
}

#[test]
fn summon_contains_bad_positions() {
    let mut env = flat_env();
    assert_eq!(env.summon_named("zombie", [f64::NAN, 4.0, 0.0]), None);
    assert_eq!(env.summon_named("creeper", [0.5, 4.0, 0.5]), None);
    let uid = env.summon(MobKind::Pig, [f64::INFINITY, 0.0, 0.0]);
    let pig = env.mob(uid).unwrap();
    assert_eq!(
        pig.body.pos, env.player.body.pos,
        "spawned at the player instead"
    );
    for _ in 0..20 {
        env.step(&Action::noop());
    }
    assert!(env.mob(uid).unwrap().body.pos.iter().all(|v| v.is_finite()));
}

#[test]
fn raycast_with_a_bad_ray_returns_at_once() {
    let mut env = flat_env();
    let w = &mut env.world;
    let solid = |b: voxel_sim::Block| b.is_solid();
    assert!(raycast(w, [0.5, 10.0, 0.5], [0.0, -1.0, 0.0], f64::INFINITY, solid).is_none());
    assert!(raycast(w, [0.5, 10.0, 0.5], [0.0, 0.0, 0.0], 10.0, solid).is_none());
    assert!(raycast(w, [0.5, 10.0, 0.5], [f64::NAN, -1.0, 0.0], 10.0, solid).is_none());
    assert!(raycast(w, [0.5, 10.0, 0.5], [0.0, -1.0, 0.0], 10.0, solid).is_some());
}

#[test]
fn a_selected_slot_outside_the_hotbar_holds_nothing() {
    let mut env = flat_env();
    env.give(Item::Arrow, 3);
    env.player.inventory.selected = 40;
    assert_eq!(env.player.inventory.held(), None);
    for a in [
        Action {
            drop: true,
            use_: true,
            attack: true,
            ..Action::noop()
        },
        Action::noop(),
    ] {
        env.step(&a);
    }
    assert_eq!(env.player.inventory.count(Item::Arrow), 3);
}

#[test]
fn absurd_velocities_are_limited_not_fatal() {
    let mut env = flat_env();
    env.player.body.vel = [1e300, f64::NAN, -1e300];
    env.step(&Action::noop());
    let p = env.player.body.pos;
    assert!(p.iter().all(|v| v.is_finite()), "{p:?}");
    assert!((p[0] - 0.5).abs() <= 64.0 + 1.0 && (p[2] - 0.5).abs() <= 64.0 + 1.0);
    assert!(
        env.player.body.vel.iter().all(|v| v.is_finite()),
        "no NaN velocity left"
    );
}

#[test]
fn a_nan_corner_selects_no_mobs() {
    let mut env = flat_env();
    env.summon(MobKind::Cow, [0.5, 4.0, 3.5]);
    let half_nan = ([f64::NAN, 0.0, 0.0], [10.0, 10.0, 10.0]);
    assert_eq!(env.mobs_in_box(half_nan.0, half_nan.1).count(), 0);
    assert_eq!(env.kill(None, Some(half_nan)), 0);
    assert_eq!(env.mobs.len(), 1);
    assert_eq!(
        env.mobs_in_box([-5.0, 0.0, -5.0], [5.0, 10.0, 5.0]).count(),
        1
    );
}
