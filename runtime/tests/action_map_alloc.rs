//! The per-step action mapping does not allocate (STYLE rule 5): a counting global allocator
//! counts the allocations this thread makes while mapping many env actions.

use export::vpt::EnvAction;
use runtime::action_map::{ActionMap, CarPlan, DMLAB_TOML, UNREAL_TOML};
use std::hint::black_box;
use std::path::Path;

mod common;
use common::alloc::{allocations_in, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A spread of env actions: every button pattern of the mapped keys, cameras at every VPT bin
/// centre and some off-grid and non-finite values.
fn env_action(i: usize) -> EnvAction {
    const CAMERA: [f32; 14] = [
        -10.0,
        -5.809_483,
        -3.215_369,
        -1.609_498_6,
        -0.615_394_3,
        0.0,
        0.615_394_3,
        1.609_498_6,
        3.215_369,
        5.809_483,
        10.0,
        0.3,
        25.0,
        f32::NAN,
    ];
    let bit = |k: usize| (i >> k) & 1 == 1;
    let mut a = EnvAction::noop();
    a.forward = bit(0);
    a.back = bit(1);
    a.left = bit(2);
    a.right = bit(3);
    a.attack = bit(4);
    a.jump = bit(5);
    a.sneak = bit(6);
    a.use_ = bit(7);
    a.camera = [CAMERA[i % CAMERA.len()], CAMERA[(i / 3) % CAMERA.len()]];
    a
}

#[test]
fn mapping_an_action_does_not_allocate() {
    // Loading allocates; that happens before counting starts.
    let car = ActionMap::robot_car_default();
    let dmlab = ActionMap::from_toml_str(DMLAB_TOML, Path::new("dmlab.toml"))
        .unwrap()
        .into_dmlab()
        .unwrap();
    let unreal = ActionMap::from_toml_str(UNREAL_TOML, Path::new("unreal.toml"))
        .unwrap()
        .into_unreal()
        .unwrap();
    let actions: Vec<EnvAction> = (0..2048).map(env_action).collect();

    // The counter does count: a plain allocation shows up.
    assert!(allocations_in(|| drop(black_box(vec![0u8; 16]))) >= 1);

    let mut commands = 0;
    let n = allocations_in(|| {
        let mut pitch = 0.0;
        for a in &actions {
            let plan: CarPlan = car.car_commands(black_box(a), pitch);
            commands += plan.len();
            pitch = (pitch - f64::from(a.camera[0])).clamp(-30.0, 30.0);
            black_box(&plan);
            black_box(dmlab.dmlab_action(black_box(a)));
            black_box(unreal.unreal_action(black_box(a)));
        }
    });
    assert_eq!(
        n,
        0,
        "mapping {} env actions allocated {n} times",
        actions.len()
    );
    // The loop did real work.
    assert!(commands > actions.len(), "only {commands} car commands");
}
