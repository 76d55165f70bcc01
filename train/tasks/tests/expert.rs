//! The scripted expert's observable search (`ExpertConfig::search`): until the target shows
//! in the agent's own frame it only turns in place, and the search costs at most one turn.
mod common;
use rocket_tasks::demo::target_mask;
use rocket_tasks::expert::{Expert, ExpertConfig, SEARCH_YAW, SEEN_PIXELS};
use rocket_tasks::{Difficulty, Family, TaskEnv};
use voxel_sim::pixel_env::ObsConfig;

/// Runs the search expert with the sighting threshold `pixels` on 16 easy approach tasks,
/// asserting it only turns until the target shows `pixels` pixels; returns (tasks that needed a
/// search, search steps in all, successes, tasks).
fn search_run(pixels: usize) -> (usize, usize, usize, usize) {
    let tasks = common::tasks(&[(Family::Approach, 1.0)], &[Difficulty::Easy], 16, 77);
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let (mut searched, mut steps, mut wins) = (0, 0, 0);
    for t in &tasks {
        let mut ex = Expert::new(ExpertConfig {
            search: true,
            search_pixels: pixels,
            seed: t.id,
            ..Default::default()
        });
        env.reset(t).unwrap();
        ex.reset();
        let mut turning = true;
        let mut turns = 0;
        while !env.done() {
            let seen = {
                let ids = env.obs().ids.expect("ids drawn");
                let px: usize = target_mask(t, &env.env().mobs, ids)
                    .iter()
                    .map(|&m| m as usize)
                    .sum();
                px >= pixels
            };
            turning &= !seen && turns < 36;
            let a = ex.act(&mut env).executed;
            if turning {
                // Before the sighting: a pure yaw turn of the largest bin, nothing else.
                assert!(
                    !(a.forward || a.back || a.left || a.right || a.jump || a.attack || a.use_),
                    "task {}: moved while searching",
                    t.id
                );
                assert_eq!(a.camera[1], SEARCH_YAW, "task {}: search turn", t.id);
                turns += 1;
            }
            let (_, step) = env.step(&a);
            wins += usize::from(step.success);
        }
        assert!(turns <= 36, "task {}: searched {turns} steps", t.id);
        searched += usize::from(turns > 0);
        steps += turns;
    }
    (searched, steps, wins, tasks.len())
}

/// The search with the default sighting, then with `ExpertConfig::search_pixels`
/// (`--search-pixels`) at 24: the larger threshold keeps the expert turning until the target is
/// that large, so it searches longer in all. One test, so the default run serves both.
#[test]
fn search_turns_in_place_until_the_target_shows() {
    let (searched, short, wins, n) = search_run(SEEN_PIXELS);
    // Most easy starts do not face the target (the synthesizer draws the start yaw freely),
    // and the search must not cost the expert its success.
    assert!(
        searched >= 4,
        "only {searched} of {n} tasks needed a search"
    );
    assert!(wins * 100 >= 85 * n, "search expert solved {wins}/{n}");

    let (searched, long, wins, n) = search_run(24);
    assert!(
        long > short,
        "24-pixel sightings searched {long} steps, {SEEN_PIXELS}-pixel ones {short}"
    );
    assert!(
        searched >= 4,
        "only {searched} of {n} tasks needed a search"
    );
    assert!(
        wins * 100 >= 75 * n,
        "search expert (24 px) solved {wins}/{n}"
    );
}

/// Runs the search expert with or without [`ExpertConfig::gaze`] on 16 easy approach tasks:
/// (successes, steps after the first sighting, of them steps with the target in the frame,
/// steps that pressed a strafe or back key).
fn gaze_run(gaze: bool) -> (usize, usize, usize, usize) {
    let tasks = common::tasks(&[(Family::Approach, 1.0)], &[Difficulty::Easy], 16, 77);
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let (mut wins, mut after, mut shown, mut sideways) = (0, 0, 0, 0);
    for t in &tasks {
        let mut ex = Expert::new(ExpertConfig {
            search: true,
            gaze,
            seed: t.id,
            ..Default::default()
        });
        env.reset(t).unwrap();
        ex.reset();
        let mut sighted = false;
        while !env.done() {
            let px: usize = {
                let ids = env.obs().ids.expect("ids drawn");
                target_mask(t, &env.env().mobs, ids)
                    .iter()
                    .map(|&m| m as usize)
                    .sum()
            };
            sighted |= px > 0;
            if sighted {
                after += 1;
                shown += usize::from(px > 0);
            }
            let a = ex.act(&mut env).executed;
            sideways += usize::from(a.left || a.right || a.back);
            let (_, step) = env.step(&a);
            wins += usize::from(step.success);
        }
    }
    (wins, after, shown, sideways)
}

/// Gaze-locked walking keeps the target in the frame on a larger share of the steps after the
/// first sighting than turning towards each waypoint does, walks with strafe / back keys where
/// the path bends away from the gaze (the plain expert never presses them), and still solves
/// the tasks.
#[test]
fn gaze_keeps_the_target_in_view_and_still_solves() {
    let (wins_p, after_p, shown_p, side_p) = gaze_run(false);
    let (wins_g, after_g, shown_g, side_g) = gaze_run(true);
    assert!(wins_g >= 14, "gaze expert solved {wins_g}/16");
    assert!(wins_p >= 14, "plain expert solved {wins_p}/16");
    assert_eq!(side_p, 0, "the plain expert pressed strafe/back keys");
    assert!(side_g > 0, "the gaze expert never strafed");
    eprintln!(
        "plain: {wins_p}/16 solved, target shown {shown_p}/{after_p} after the sighting; \
         gaze: {wins_g}/16, {shown_g}/{after_g}, {side_g} strafe/back steps"
    );
    let (fp, fg) = (
        shown_p as f64 / after_p.max(1) as f64,
        shown_g as f64 / after_g.max(1) as f64,
    );
    assert!(
        fg > fp,
        "target in view after the sighting: gaze {shown_g}/{after_g}, plain {shown_p}/{after_p}"
    );
}
