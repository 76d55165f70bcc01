//! The acceptance checks on a 1,000-task store, the paper's projection, determinism, and
//! the store's handling of bad input.
mod common;
use rocket_tasks::store::{to_jsonl, Manifest, TASKS_FILE};
use rocket_tasks::task::horizontal_distance;
use rocket_tasks::{
    projection, synthesize, Difficulty, Entity, Family, GoalRenderer, StoreError, SynthConfig,
    Target, Task, TaskEnv, TaskStore, GOAL_REF_SIZE,
};
use std::collections::BTreeMap;
use voxel_sim::pixel_env::ObsConfig;
use voxel_sim::render::PixelId;
use voxel_sim::Block;

fn thousand() -> Vec<Task> {
    common::tasks(&Family::ALL.map(|f| (f, 1.0)), &Difficulty::ALL, 1000, 42)
}

#[test]
fn every_task_of_a_thousand_task_store_passes_the_checks() {
    let tasks = thousand();
    assert_eq!(tasks.len(), 1000);
    let min_pixels = SynthConfig::default().min_pixels;
    let (w, h) = GOAL_REF_SIZE;
    let mut renderer = GoalRenderer::new();
    let mut env = TaskEnv::new(ObsConfig {
        width: 32,
        height: 32,
        ids: true,
    });
    let mut per_family = BTreeMap::new();
    let mut kinds = BTreeMap::new();
    let mut projected = 0;
    for t in &tasks {
        *per_family.entry(t.family).or_insert(0) += 1;
        *kinds.entry((t.goal.view, t.spawn_at)).or_insert(0) += 1;
        assert_eq!(t.obj_id, t.family.obj_id());
        // The mask: re-rendered from the record, above the floor, the same pixel count as
        // synthesis measured, and every pixel decodes to the target.
        let goal = renderer.goal(t, w, h).unwrap();
        let stats = goal
            .stats
            .unwrap_or_else(|| panic!("task {}: empty mask", t.id));
        assert!(
            stats.pixels >= min_pixels,
            "task {}: {} px",
            t.id,
            stats.pixels
        );
        assert_eq!(
            stats.pixels, t.goal.pixels,
            "task {}: re-render differs",
            t.id
        );
        let mobs = rocket_tasks::scene::spawn_mobs(&t.entities);
        let mut n = 0;
        for (i, &m) in goal.mask.iter().enumerate() {
            if m == 0 {
                continue;
            }
            n += 1;
            match (PixelId::decode(goal.ids[i]), t.target) {
                (PixelId::Block { block, x, y, z }, Target::Block { block: b, pos }) => {
                    assert_eq!(block, b);
                    assert_eq!(
                        [x, y, z],
                        [pos[0] as u32 & 511, pos[1] as u32, pos[2] as u32 & 511]
                    );
                }
                (PixelId::Entity(k), Target::Mob { uid, mob }) => {
                    assert_eq!(mobs[k as usize].uid, uid);
                    assert_eq!(mobs[k as usize].kind, mob);
                }
                (p, target) => panic!("task {}: mask pixel {p:?} for {target:?}", t.id),
            }
        }
        assert_eq!(n, stats.pixels);
        // The paper's projection of a block target's centre lands in the mask's box; the
        // formula as printed lands at the mirror image.
        if let Some(Entity::Block { .. }) = t.target_entity() {
            let c = t.target_entity().unwrap().centre();
            let eye = t.goal.pose.eye();
            let [u, v] =
                projection::project(c, eye, t.goal.pose.yaw, t.goal.pose.pitch, w, h, 70.0)
                    .unwrap_or_else(|| panic!("task {}: target behind the camera", t.id));
            let b = stats.bbox;
            assert!(
                u >= b[0] && u <= b[2] && v >= b[1] && v <= b[3],
                "task {}: ({u}, {v}) outside {b:?}",
                t.id
            );
            let [up, vp] = projection::project_as_printed(
                c,
                eye,
                t.goal.pose.yaw,
                t.goal.pose.pitch,
                w,
                h,
                70.0,
            )
            .unwrap();
            assert!((up - (w as f64 - u)).abs() < 1e-6 && (vp - v).abs() < 1e-9);
            projected += 1;
        }
        // The record's normalised centroid and box are the mask's.
        let (c, b) = stats.normalised(w, h);
        for (a, e) in c
            .iter()
            .chain(&b)
            .zip(t.goal.centroid.iter().chain(&t.goal.bbox))
        {
            assert!((a - e).abs() <= 5e-5 + 1e-9, "task {}: {a} vs {e}", t.id);
        }
        // The target exists after reset, and the start is solid, dry and standable.
        env.reset(t).unwrap();
        let sim = env.env_mut();
        match t.target {
            Target::Block { block, pos } => {
                assert_eq!(
                    sim.world.get_loaded(pos[0], pos[1], pos[2]),
                    Some(block),
                    "task {}",
                    t.id
                )
            }
            Target::Mob { uid, mob } => {
                assert_eq!(sim.mob(uid).map(|m| m.kind), Some(mob), "task {}", t.id)
            }
        }
        let p = sim.player.body.pos;
        assert_eq!(p, t.start.pos);
        let (x, y, z) = (p[0].floor() as i32, p[1] as i32, p[2].floor() as i32);
        assert_eq!(p[1], y as f64, "feet on a block top");
        let ground = sim.world.get(x, y - 1, z);
        assert!(
            ground.is_solid() && !ground.is_liquid(),
            "task {}: ground {ground:?}",
            t.id
        );
        for dy in 0..2 {
            assert_eq!(sim.world.get(x, y + dy, z), Block::Air, "task {}", t.id);
        }
        // The start-to-target distance is recorded and in the difficulty's band.
        let target = t.target_entity().unwrap().centre();
        let d = horizontal_distance(t.start.pos, target);
        assert!(
            (d - t.distance).abs() <= 5e-4,
            "task {}: {d} vs {}",
            t.id,
            t.distance
        );
        assert!(
            t.difficulty.in_band(d),
            "task {}: {d} for {:?}",
            t.id,
            t.difficulty
        );
    }
    println!(
        "families {per_family:?}; views × spawn {kinds:?}; {projected} block targets projected"
    );
    for f in Family::ALL {
        assert!(per_family[&f] >= 150, "{f:?}: {}", per_family[&f]);
    }
    // Both view kinds and both spawn modes occur.
    assert_eq!(kinds.len(), 4, "{kinds:?}");
    assert!(projected >= 300);
}

#[test]
fn records_are_compact_and_round_trip_through_the_store() {
    let tasks = thousand();
    let text = to_jsonl(&tasks);
    let longest = text.lines().map(str::len).max().unwrap();
    assert!(longest <= 1024, "longest record {longest} bytes");
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        seed: 42,
        ..SynthConfig::default()
    };
    let manifest = Manifest::new(&config, &tasks, Default::default());
    TaskStore::write(dir.path(), &tasks, &manifest).unwrap();
    let store = TaskStore::open(dir.path()).unwrap();
    assert_eq!(store.tasks, tasks, "records survive their text bit for bit");
    assert_eq!(
        store.manifest.as_ref().unwrap().families["approach"],
        manifest.families["approach"]
    );
    assert_eq!(store.get(500).unwrap().id, 500);
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    for key in ["id", "family", "difficulty"] {
        assert!(first.get(key).is_some(), "{key}");
    }
    assert!(!dir.path().join("tasks.tmp").exists());
}

#[test]
fn same_seed_and_arguments_give_the_same_store_and_images_on_any_thread_count() {
    let config = SynthConfig {
        seed: 9,
        tasks_per_site: 8,
        ..SynthConfig::default()
    };
    let (a, ra) = synthesize(&config, 60, 1, &()).unwrap();
    let (b, rb) = synthesize(&config, 60, 2, &()).unwrap();
    assert_eq!(to_jsonl(&a).as_bytes(), to_jsonl(&b).as_bytes());
    assert_eq!(ra, rb);
    let (c, _) = synthesize(
        &SynthConfig {
            seed: 10,
            ..config.clone()
        },
        60,
        2,
        &(),
    )
    .unwrap();
    assert_ne!(to_jsonl(&a), to_jsonl(&c), "another seed, other tasks");
    // Goal images: a warm renderer (tasks in a row) and a cold one per task agree.
    use std::hash::{Hash, Hasher};
    let hash = |g: &rocket_tasks::GoalView| {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        g.rgb.hash(&mut h);
        g.mask.hash(&mut h);
        h.finish()
    };
    let mut warm = GoalRenderer::new();
    for t in a.iter().step_by(4) {
        let w1 = hash(&warm.goal(t, 224, 224).unwrap());
        let c1 = hash(&GoalRenderer::new().goal(t, 224, 224).unwrap());
        assert_eq!(w1, c1, "task {}", t.id);
    }
}

#[test]
fn replaying_a_task_gives_bit_identical_frames() {
    let tasks = common::family_tasks(Family::MeleeHunt, 20, 77);
    let mut env = TaskEnv::new(ObsConfig {
        width: 48,
        height: 48,
        ids: true,
    });
    let mut run = |t: &Task| {
        env.reset(t).unwrap();
        let mut frames = vec![env.obs().rgb.to_vec()];
        let mut rng = voxel_sim::rng::Rng::new(3);
        for _ in 0..60 {
            let a = voxel_sim::Action {
                forward: rng.below(2) == 0,
                attack: rng.below(2) == 0,
                jump: rng.below(4) == 0,
                camera: [
                    rng.range_f64(-5.0, 5.0) as f32,
                    rng.range_f64(-10.0, 10.0) as f32,
                ],
                ..voxel_sim::Action::noop()
            };
            frames.push(env.step(&a).0.rgb.to_vec());
        }
        frames
    };
    let first = run(&tasks[3]);
    let _other = run(&tasks[11]);
    assert_eq!(first, run(&tasks[3]));
    assert!(first.windows(2).any(|w| w[0] != w[1]), "the frames change");
}

fn write_lines(lines: &[String]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(TASKS_FILE), lines.join("\n") + "\n").unwrap();
    dir
}

#[test]
fn bad_records_are_named_by_file_line_and_field() {
    let tasks = common::family_tasks(Family::Break, 3, 5);
    let good: Vec<String> = tasks
        .iter()
        .map(|t| serde_json::to_string(t).unwrap())
        .collect();

    let mut lines = good.clone();
    lines[1] = lines[1].replace("\"family\":\"break\"", "\"family\":\"dance\"");
    let err = TaskStore::open(write_lines(&lines).path()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, StoreError::Parse { line: 2, .. }), "{msg}");
    assert!(
        msg.contains("tasks.jsonl:2") && msg.contains("dance") && msg.contains("melee_hunt"),
        "{msg}"
    );

    let mut lines = good.clone();
    lines[2] = lines[2].replacen("\"obj_id\":2", "\"obj_id\":6", 1);
    let msg = TaskStore::open(write_lines(&lines).path())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("tasks.jsonl:3") && msg.contains("`obj_id`"),
        "{msg}"
    );

    let mut lines = good.clone();
    lines[0] = lines[0].replacen("\"block\":\"", "\"block\":\"unobtainium_", 1);
    let msg = TaskStore::open(write_lines(&lines).path())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("tasks.jsonl:1") && msg.contains("unknown block"),
        "{msg}"
    );

    let mut lines = good.clone();
    lines.swap(0, 1);
    let msg = TaskStore::open(write_lines(&lines).path())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("tasks.jsonl:2") && msg.contains("ids increase"),
        "{msg}"
    );

    let missing = tempfile::tempdir().unwrap();
    let msg = TaskStore::open(missing.path()).unwrap_err().to_string();
    assert!(msg.contains("tasks.jsonl"), "{msg}");

    // A record whose target is not among its entities cannot be replayed.
    let mut t = tasks[0].clone();
    t.target = Target::Block {
        block: Block::Chest,
        pos: [0, 200, 0],
    };
    let mut env = TaskEnv::new(ObsConfig::default());
    let msg = env.reset(&t).unwrap_err().to_string();
    assert!(msg.contains("`target`"), "{msg}");
}
