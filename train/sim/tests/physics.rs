//! Player physics against Minecraft's reference numbers.
mod common;
use common::{distance, flat_env};
use voxel_sim::{Action, Block};

fn within(got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= want * rel,
        "got {got}, want {want} ±{}%",
        rel * 100.0
    );
}

#[test]
fn walking_covers_4_317_blocks_per_second() {
    // Warm up to terminal speed first: from rest the first second covers only ~4.06 blocks.
    within(distance(Action::forward(), 40, 20), 4.317, 0.02);
}

#[test]
fn sprinting_covers_5_612_blocks_per_second() {
    let a = Action {
        sprint: true,
        ..Action::forward()
    };
    within(distance(a, 40, 20), 5.612, 0.02);
}

#[test]
fn sneaking_covers_1_295_blocks_per_second() {
    let a = Action {
        sneak: true,
        ..Action::forward()
    };
    within(distance(a, 40, 20), 1.295, 0.02);
}

#[test]
fn from_rest_the_first_second_is_slower() {
    let d = distance(Action::forward(), 0, 20);
    assert!(d > 3.9 && d < 4.2, "{d}");
}

#[test]
fn yaw_zero_walks_south_and_yaw_90_walks_west() {
    let mut env = flat_env();
    for _ in 0..10 {
        env.step(&Action::forward());
    }
    let p = env.player.body.pos;
    assert!(p[2] > 1.0 && (p[0] - 0.5).abs() < 1e-9, "{p:?}");
    let mut env = flat_env();
    let turn = Action {
        camera: [0.0, 90.0],
        ..Action::noop()
    };
    env.step(&turn);
    for _ in 0..10 {
        env.step(&Action::forward());
    }
    let p = env.player.body.pos;
    assert!(p[0] < -0.5 && (p[2] - 0.5).abs() < 1e-9, "{p:?}");
}

#[test]
fn standing_jump_peaks_at_1_25_blocks() {
    let mut env = flat_env();
    let y0 = env.player.body.pos[1];
    env.step(&Action {
        jump: true,
        ..Action::noop()
    });
    let mut peak: f64 = 0.0;
    for _ in 0..30 {
        env.step(&Action::noop());
        peak = peak.max(env.player.body.pos[1] - y0);
    }
    assert!((peak - 1.249).abs() <= 0.01, "peak {peak}");
    assert!(env.player.body.on_ground);
    assert!((env.player.body.pos[1] - y0).abs() < 1e-9);
}

#[test]
fn walking_into_a_wall_stops_at_the_wall() {
    let mut env = flat_env();
    env.fill([-5, 4, 5], [5, 6, 5], Block::Stone);
    for _ in 0..100 {
        env.step(&Action::forward());
        let front = env.player.body.pos[2] + 0.3;
        assert!(front <= 5.0 + 1e-9, "box entered the wall: {front}");
    }
    let front = env.player.body.pos[2] + 0.3;
    assert!(front > 5.0 - 1e-6, "stopped short: {front}");
    assert_eq!(env.player.body.vel[2], 0.0);
    // Still free to slide sideways along it.
    let x0 = env.player.body.pos[0];
    for _ in 0..10 {
        env.step(&Action {
            left: true,
            ..Action::forward()
        });
    }
    assert!(env.player.body.pos[0] > x0 + 0.5);
}

#[test]
fn falling_lands_on_the_ground() {
    let mut env = flat_env();
    env.teleport(3.5, 40.0, 3.5, 0.0, 0.0);
    let mut ticks = 0;
    while !env.player.body.on_ground {
        env.step(&Action::noop());
        ticks += 1;
        assert!(ticks < 200, "never landed");
    }
    assert!(
        (env.player.body.pos[1] - 4.0).abs() < 1e-9,
        "{:?}",
        env.player.body.pos
    );
    assert_eq!(
        env.player.body.vel[1],
        -0.08 * 0.98,
        "gravity applied after the landing tick"
    );
    // ~36 blocks falls in ~ 3 s (terminal velocity 3.92 blocks/tick).
    assert!((30..80).contains(&ticks), "{ticks}");
}

#[test]
fn ceiling_stops_a_jump() {
    let mut env = flat_env();
    env.setblock(0, 6, 0, Block::Stone); // two-block gap: head at 5.8, ceiling at 6
    env.step(&Action {
        jump: true,
        ..Action::noop()
    });
    for _ in 0..20 {
        env.step(&Action::noop());
        assert!(env.player.body.pos[1] + 1.8 <= 6.0 + 1e-9);
    }
}

#[test]
fn pitch_is_clamped() {
    let mut env = flat_env();
    env.step(&Action {
        camera: [200.0, 0.0],
        ..Action::noop()
    });
    assert_eq!(env.player.body.pitch, 90.0);
    env.step(&Action {
        camera: [-500.0, 0.0],
        ..Action::noop()
    });
    assert_eq!(env.player.body.pitch, -90.0);
}

#[test]
fn sneaking_stops_at_the_edge_walking_falls_off() {
    for sneak in [true, false] {
        let mut env = flat_env();
        env.fill([-5, 1, 3], [5, 3, 12], Block::Air); // a pit starting at z = 3
        for _ in 0..80 {
            env.step(&Action {
                sneak,
                ..Action::forward()
            });
        }
        let p = env.player.body.pos;
        if sneak {
            assert!(
                (p[1] - 4.0).abs() < 1e-9 && env.player.body.on_ground,
                "{p:?}"
            );
            // Still supported: the back of the box overlaps the last ground block.
            assert!(p[2] - 0.3 < 3.0 && p[2] - 0.3 > 2.8, "{p:?}");
        } else {
            assert!(p[1] < 2.0, "should have fallen in: {p:?}");
        }
    }
}

#[test]
fn water_slows_falling_and_jump_swims_up() {
    let mut env = flat_env();
    env.fill([-4, 4, -4], [4, 30, 4], Block::Water);
    env.teleport(0.5, 20.0, 0.5, 0.0, 0.0);
    for _ in 0..40 {
        env.step(&Action::noop());
        assert!(env.player.body.vel[1] > -0.11, "{:?}", env.player.body.vel);
    }
    let y0 = env.player.body.pos[1];
    assert!(y0 < 20.0 && y0 > 10.0, "{y0}");
    for _ in 0..40 {
        env.step(&Action {
            jump: true,
            ..Action::noop()
        });
    }
    assert!(env.player.body.pos[1] > y0 + 1.0);
}

/// Minecraft 1.16 resolves y, then the larger horizontal axis first: a diagonal move past a
/// block's corner slides along the major axis and is stopped on the minor one.
#[test]
fn collision_resolves_the_larger_horizontal_axis_first() {
    use voxel_sim::physics::{move_and_collide, Body};
    let mut env = common::flat_env();
    env.world.set(1, 4, 1, voxel_sim::Block::Stone);
    for (d, want) in [([0.3, 0.0, 0.5], [0.2, 0.5]), ([0.5, 0.0, 0.3], [0.5, 0.2])] {
        let mut b = Body::player([0.5, 4.0, 0.5]);
        move_and_collide(&mut env.world, &mut b, d);
        let moved = [b.pos[0] - 0.5, b.pos[2] - 0.5];
        assert!(
            (moved[0] - want[0]).abs() < 1e-9 && (moved[1] - want[1]).abs() < 1e-9,
            "move {d:?}: got {moved:?}, want {want:?}"
        );
    }
}
