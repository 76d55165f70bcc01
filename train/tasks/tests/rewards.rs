//! The outcome reward is not trivial: a random policy rarely succeeds on easy tasks, and
//! breaking or killing an entity that is not the target gives 0 without ending the episode.
mod common;
use rocket_tasks::synth::look_at;
use rocket_tasks::{Difficulty, Entity, Family, TaskEnv, TaskStep};
use voxel_sim::physics::EYE_HEIGHT;
use voxel_sim::pixel_env::ObsConfig;
use voxel_sim::rng::Rng;
use voxel_sim::{Action, Event};

fn random_action(rng: &mut Rng) -> Action {
    let mut hotbar = [false; 9];
    if rng.below(10) == 0 {
        hotbar[rng.below(9) as usize] = true;
    }
    let b = |rng: &mut Rng| rng.below(2) == 0;
    Action {
        forward: b(rng),
        back: b(rng),
        left: b(rng),
        right: b(rng),
        jump: b(rng),
        sneak: b(rng),
        sprint: b(rng),
        attack: b(rng),
        use_: b(rng),
        drop: rng.below(20) == 0,
        inventory: rng.below(20) == 0,
        hotbar,
        camera: [
            rng.range_f64(-10.0, 10.0) as f32,
            rng.range_f64(-10.0, 10.0) as f32,
        ],
    }
}

#[test]
fn a_random_policy_rarely_succeeds_on_easy_tasks() {
    let tasks = common::tasks(&Family::ALL.map(|f| (f, 1.0)), &[Difficulty::Easy], 200, 31);
    let mut env = TaskEnv::new(ObsConfig {
        width: 32,
        height: 32,
        ids: true,
    });
    let mut rng = Rng::new(4);
    let (mut wins, mut steps) = (0, 0);
    for t in &tasks {
        env.reset(t).unwrap();
        let mut last: Option<TaskStep> = None;
        while !env.done() {
            last = Some(env.step(&random_action(&mut rng)).1);
            steps += 1;
        }
        let last = last.unwrap();
        assert!(last.terminated || last.info.step == t.time_limit);
        wins += last.success as usize;
    }
    println!(
        "random policy: {wins}/{} easy tasks, {steps} steps",
        tasks.len()
    );
    assert!(wins * 100 <= 5 * tasks.len(), "{wins}/{}", tasks.len());
    assert!(
        steps > 100 * tasks.len(),
        "episodes ran to their time limit"
    );
}

/// Stands next to `cell`'s column (the nearest standable spot) and faces `point`.
fn stand_facing(env: &mut TaskEnv, cell: [i32; 3], point: [f64; 3]) {
    let sim = env.env_mut();
    let spot = [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (2, 0),
        (-2, 0),
        (0, 2),
        (0, -2),
    ]
    .iter()
    .find_map(|&(dx, dz)| {
        let (x, z) = (cell[0] + dx, cell[2] + dz);
        let y = sim.world.safe_spot(x, z)?;
        ((y - cell[1]).abs() <= 1).then_some([x as f64 + 0.5, y as f64, z as f64 + 0.5])
    })
    .expect("a spot beside the entity");
    let (yaw, pitch) = look_at([spot[0], spot[1] + EYE_HEIGHT, spot[2]], point);
    assert!(sim.teleport(spot[0], spot[1], spot[2], yaw, pitch));
}

#[test]
fn breaking_or_killing_the_wrong_entity_gives_nothing_and_the_episode_goes_on() {
    // Break: mine another block of the task, then the target.
    let tasks = common::family_tasks(Family::Break, 60, 8);
    let t = tasks
        .iter()
        .find(|t| {
            t.entities
                .iter()
                .filter(|e| matches!(e, Entity::Block { .. }))
                .count()
                >= 2
        })
        .expect("a break task with two blocks");
    let mut env = TaskEnv::new(ObsConfig {
        width: 32,
        height: 32,
        ids: true,
    });
    assert_eq!(env.target_distance(), None, "no task yet");
    env.reset(t).unwrap();
    // Far from the block the approach rule does not hold (tasks start 8+ blocks off).
    let start = env.step(&Action::noop()).1;
    let d0 = env.target_distance().unwrap();
    assert!(d0 > rocket_tasks::env::APPROACH_DISTANCE, "{d0}");
    assert!(!start.reached && !start.success);
    let target = *t.target_entity().unwrap();
    let other = *t
        .entities
        .iter()
        .find(|e| matches!(e, Entity::Block { .. }) && **e != target)
        .unwrap();
    // Use a diamond pickaxe so the other block breaks whatever it is.
    let pick = voxel_sim::Item::Tool(voxel_sim::ToolKind::Pickaxe, voxel_sim::Tier::Diamond);
    env.env_mut().player.inventory.slots[t.selected as usize] = Some(voxel_sim::item::Stack {
        item: pick,
        count: 1,
        damage: 0,
    });
    let mine = |env: &mut TaskEnv, e: Entity| -> TaskStep {
        stand_facing(env, e.cell(), e.centre());
        for _ in 0..300 {
            let s = env
                .step(&Action {
                    attack: true,
                    ..Action::noop()
                })
                .1;
            let pos = e.cell();
            if s.info
                .events
                .iter()
                .any(|ev| matches!(*ev, Event::MineBlock { pos: p, .. } if p == pos))
            {
                return s;
            }
        }
        panic!("{e:?} did not break");
    };
    let wrong = mine(&mut env, other);
    assert!(wrong.wrong_target);
    assert_eq!(wrong.reward, 0.0);
    assert!(!wrong.terminated && !wrong.truncated && !env.done());
    // The privileged distance the RL progress reward reads: from the eye to the target's
    // box, small beside it, gone with the block.
    let far = env.target_distance().expect("the target block stands");
    stand_facing(&mut env, target.cell(), target.centre());
    let near = env.target_distance().unwrap();
    assert!(near < 2.0, "beside the target: {near} blocks (from {far})");
    // Beside it and facing it: reached, though not broken, so a break episode that gets
    // here and stops counts as reached and failed.
    let beside = env.step(&Action::noop()).1;
    assert!(beside.reached, "{:?}", env.target_distance());
    assert!(!beside.success && !beside.terminated);
    let right = mine(&mut env, target);
    assert_eq!(right.reward, 1.0);
    assert!(right.success && right.terminated && !right.wrong_target);
    assert_eq!(env.target_distance(), None, "the target block is broken");

    // Melee: kill another mob of the task first.
    let tasks = common::family_tasks(Family::MeleeHunt, 60, 9);
    let t = tasks
        .iter()
        .find(|t| t.entities.len() >= 2)
        .expect("a hunt with two mobs");
    env.reset(t).unwrap();
    let Entity::Mob {
        uid: target_uid, ..
    } = *t.target_entity().unwrap()
    else {
        unreachable!()
    };
    let Some(&Entity::Mob { uid: other_uid, .. }) = t
        .entities
        .iter()
        .find(|e| matches!(e, Entity::Mob { uid, .. } if *uid != target_uid))
    else {
        unreachable!()
    };
    let kill = |env: &mut TaskEnv, uid: u32| -> TaskStep {
        for k in 0..400 {
            let Some(m) = env.env().mob(uid) else {
                panic!("mob {uid} vanished without a kill event");
            };
            let p = m.body.pos;
            let (c, h) = ([p[0], p[1], p[2]], m.body.height);
            let point = [c[0], c[1] + 0.8 * h, c[2]];
            if k % 20 == 0 {
                stand_facing(env, c.map(|v| v.floor() as i32), point);
            }
            let s = env.step(&Action {
                attack: k % 2 == 0,
                camera: rocket_tasks::cheat::face(env, point),
                ..Action::noop()
            });
            if s.1
                .info
                .events
                .iter()
                .any(|e| matches!(*e, Event::KillEntity { uid: u, .. } if u == uid))
            {
                return s.1;
            }
        }
        panic!("mob {uid} was not killed");
    };
    let wrong = kill(&mut env, other_uid);
    assert!(wrong.wrong_target && wrong.reward == 0.0 && !env.done());
    let right = kill(&mut env, target_uid);
    assert!(right.success && right.reward == 1.0 && right.terminated);
}
