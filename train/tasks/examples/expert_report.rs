//! Development aid: the expert's success on the first N tasks of each family × difficulty
//! cell of a store. `cargo run -p rocket-tasks --release --example expert_report -- STORE N
//! [SIZE] [EPSILON] [search|gaze|search+gaze|-] [FAMILY]`.

use rocket_tasks::expert::{run_episode, Expert, ExpertConfig};
use rocket_tasks::{TaskEnv, TaskStore};
use voxel_sim::pixel_env::ObsConfig;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let store = TaskStore::open(std::path::Path::new(&args[1])).unwrap();
    let n: usize = args[2].parse().unwrap();
    let size: usize = args.get(3).map_or(64, |s| s.parse().unwrap());
    let epsilon: f64 = args.get(4).map_or(0.0, |s| s.parse().unwrap());
    let search = args.get(5).is_some_and(|s| s.contains("search"));
    let gaze = args.get(5).is_some_and(|s| s.contains("gaze"));
    let only = args.get(6).cloned();
    let mut cells: std::collections::BTreeMap<(String, String), Vec<rocket_tasks::Task>> =
        Default::default();
    for t in store
        .tasks
        .iter()
        .filter(|t| only.as_deref().is_none_or(|f| t.family.name() == f))
    {
        let k = (format!("{:?}", t.family), format!("{:?}", t.difficulty));
        let v = cells.entry(k).or_default();
        if v.len() < n {
            v.push(t.clone());
        }
    }
    let jobs: Vec<_> = cells.into_iter().collect();
    let t0 = std::time::Instant::now();
    let results: Vec<_> = std::thread::scope(|s| {
        let hs: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || {
                    let mut env = TaskEnv::new(ObsConfig {
                        width: size,
                        height: size,
                        ids: true,
                    });
                    let mut out = Vec::new();
                    for (k, tasks) in chunk {
                        let mut ok = 0;
                        let mut steps = 0;
                        let mut fails = Vec::new();
                        for t in tasks {
                            let mut ex = Expert::new(ExpertConfig {
                                epsilon,
                                seed: t.id,
                                search,
                                gaze,
                                ..Default::default()
                            });
                            let mut died = false;
                            let ep = run_episode(&mut env, t, &mut ex, |_, _, s| {
                                died |= s.terminated && !s.success
                            })
                            .unwrap();
                            if ep.success {
                                ok += 1;
                                steps += ep.steps;
                            } else {
                                // `d`: the agent died; `t`: the time ran out.
                                fails.push(format!("{}{}", t.id, if died { "d" } else { "t" }));
                            }
                        }
                        out.push((k.clone(), ok, tasks.len(), steps, fails));
                    }
                    out
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    for ((f, d), ok, n, steps, fails) in results {
        println!(
            "{f:>10} {d:>6}: {ok:>3}/{n:<3} mean steps {:>5.0}  fails {:?}",
            steps as f64 / ok.max(1) as f64,
            &fails[..fails.len().min(12)]
        );
    }
    eprintln!("{:.1} s", t0.elapsed().as_secs_f64());
}
