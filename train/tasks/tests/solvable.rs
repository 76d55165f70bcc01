//! Every family is solvable and its success detector fires: the privileged cheat controller
//! (teleport next to the target, face it, act through the normal action interface) gets
//! reward 1 on at least 95% of 200 tasks per family.
mod common;
use rocket_tasks::{cheat, Family, TaskEnv};
use voxel_sim::pixel_env::ObsConfig;

fn solve_rate(family: Family) -> (usize, usize, Vec<u64>) {
    let tasks = common::family_tasks(family, 200, 1000 + family as u64);
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let mut failed = Vec::new();
    let mut wins = 0;
    for t in &tasks {
        assert_eq!(t.family, family);
        env.reset(t).unwrap();
        let last = cheat::run(&mut env).expect("the episode ran");
        assert!(last.terminated || last.truncated);
        if last.success {
            assert_eq!(last.reward, 1.0);
            assert!(last.terminated && !last.truncated);
            wins += 1;
        } else {
            assert_eq!(last.reward, 0.0);
            failed.push(t.id);
        }
    }
    (wins, tasks.len(), failed)
}

fn check(family: Family) {
    let (wins, n, failed) = solve_rate(family);
    println!(
        "{}: cheat solved {wins}/{n}; failed ids {failed:?}",
        family.name()
    );
    assert_eq!(n, 200);
    assert!(
        wins * 100 >= 95 * n,
        "{}: {wins}/{n} (failed: {failed:?})",
        family.name()
    );
}

#[test]
fn approach_is_solvable() {
    check(Family::Approach);
}

#[test]
fn break_is_solvable() {
    check(Family::Break);
}

#[test]
fn interact_is_solvable() {
    check(Family::Interact);
}

#[test]
fn melee_hunt_is_solvable() {
    check(Family::MeleeHunt);
}

#[test]
fn archery_is_solvable() {
    check(Family::Archery);
}
