//! Development aid: one task's expert episode, every K steps. `-- STORE TASK_ID [K] [search]`.
use rocket_tasks::expert::{run_episode, Expert, ExpertConfig};
use rocket_tasks::{TaskEnv, TaskStore};
use voxel_sim::pixel_env::ObsConfig;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let store = TaskStore::open(std::path::Path::new(&a[1])).unwrap();
    let id: u64 = a[2].parse().unwrap();
    let k: u32 = a.get(3).map_or(10, |s| s.parse().unwrap());
    let t = store.tasks.iter().find(|t| t.id == id).unwrap().clone();
    println!(
        "task {} {:?} {:?} dist {:.1} target {:?}",
        t.id, t.family, t.difficulty, t.distance, t.target
    );
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let search = a.get(4).is_some_and(|s| s == "search");
    let mut ex = Expert::new(ExpertConfig {
        search,
        ..Default::default()
    });
    let mut n = 0;
    let ep = run_episode(&mut env, &t, &mut ex, |env, act, step| {
        n += 1;
        if n % k == 0 || step.success || step.terminated {
            let b = &env.env().player.body;
            let p = ex_path(env);
            let e = act.executed;
            println!(
                "{n:>4} pos [{:.1} {:.1} {:.1}] yaw {:.0} pitch {:.0} fwd {} jump {} att {} use {} cam [{:.1} {:.1}] {p} {}",
                b.pos[0], b.pos[1], b.pos[2], b.yaw, b.pitch, e.forward as u8, e.jump as u8, e.attack as u8, e.use_ as u8, e.camera[0], e.camera[1],
                if step.success { "SUCCESS" } else if step.terminated { "DEAD" } else { "" }
            );
        }
    })
    .unwrap();
    let _ = &mut ex;
    println!("{ep:?}");
}

/// The player's health and the target mob's health and distance, if it is a mob.
fn ex_path(env: &TaskEnv) -> String {
    let e = env.env();
    let mut out = format!("hp {:.0}", e.player.health);
    if let Some(rocket_tasks::Target::Mob { uid, .. }) = env.task().map(|t| t.target) {
        if let Some(m) = e.mob(uid) {
            let d = ((m.body.pos[0] - e.player.body.pos[0]).powi(2)
                + (m.body.pos[2] - e.player.body.pos[2]).powi(2))
            .sqrt();
            out += &format!(" mob hp {:.0} d {:.1}", m.health, d);
        }
    }
    let near = e
        .mobs
        .iter()
        .filter(|m| m.kind.is_hostile())
        .map(|m| {
            (
                ((m.body.pos[0] - e.player.body.pos[0]).powi(2)
                    + (m.body.pos[2] - e.player.body.pos[2]).powi(2))
                .sqrt(),
                m.kind,
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((d, k)) = near {
        out += &format!(" hostile {k:?} {d:.1}");
    }
    out
}
