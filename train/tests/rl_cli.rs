//! `rocket-train rl` end to end at test size: a run killed with SIGKILL mid-way and started
//! again with `--resume` continues from its last checkpoint, logs every iteration once, and
//! leaves a checkpoint `export` can read. Bad configs are refused with the key named.

use export::model_config::ModelConfig;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tch::{nn, Device};
use train::model::Rocket2;

fn rt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rocket-train"))
}

fn iteration(state: &Path) -> u64 {
    std::fs::read_to_string(state)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["iteration"].as_u64())
        .unwrap_or(0)
}

/// The last iteration in a run's metrics.jsonl (0 before the first).
fn logged(metrics: &Path) -> u64 {
    std::fs::read_to_string(metrics)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["iteration"].as_u64())
        .max()
        .unwrap_or(0)
}

/// Waits (at most 4 minutes) until the run's state records `it` iterations.
fn wait_for_checkpoint(child: &mut std::process::Child, state: &Path, it: u64) {
    let t0 = Instant::now();
    while iteration(state) < it {
        assert!(
            t0.elapsed() < Duration::from_secs(240),
            "no checkpoint at iteration {it} in time"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A random-init rocket2-tiny standing in for the imitation checkpoint: `dir/init.safetensors`.
fn fresh_init(dir: &Path) -> (ModelConfig, PathBuf) {
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let _model = Rocket2::new(&vs, &cfg);
    let init = dir.join("init.safetensors");
    train::checkpoint::save(&vs, &init).unwrap();
    (cfg, init)
}

/// A run's inputs in `dir`: a task store from `synth SYNTH_ARGS`, a fresh init checkpoint
/// and the config `rl.toml`. Returns (model config, init, config path, task store).
fn setup(
    dir: &Path,
    synth_args: &[&str],
    config_text: &str,
) -> (ModelConfig, PathBuf, PathBuf, PathBuf) {
    let tasks = dir.join("tasks");
    let ok = rt()
        .arg("synth")
        .args(synth_args)
        .arg("--out")
        .arg(&tasks)
        .arg("--quiet")
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());
    let (cfg, init) = fresh_init(dir);
    let config = dir.join("rl.toml");
    std::fs::write(&config, config_text).unwrap();
    (cfg, init, config, tasks)
}

#[test]
fn a_killed_run_resumes_from_its_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (cfg, init, config, tasks) = setup(
        d,
        &["--count", "12", "--seed", "4"],
        "model = \"rocket2-tiny\"\niterations = 1000\nenvs = 2\nfragment_len = 16\nfragments_per_update = 2\ncheckpoint_every = 2\nseed = 3\n[ppo]\nminibatch = 2\nlr = 1e-4\n",
    );
    let run = d.join("run");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "rl",
            "--config",
            config.to_str().unwrap(),
            "--init",
            init.to_str().unwrap(),
            "--tasks",
            tasks.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let mut child = rt()
        .args(args(&[]))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let state = run.join("rl_state.json");
    wait_for_checkpoint(&mut child, &state, 4);
    // Kill between two checkpoints, once an iteration after the checkpoint has sampled the
    // replay (and so let fragments go): the checkpoint's replay must still find them all.
    let t0 = Instant::now();
    while logged(&run.join("metrics.jsonl")) <= iteration(&state) {
        assert!(
            t0.elapsed() < Duration::from_secs(240),
            "no iteration after the checkpoint"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at_kill = iteration(&state);
    assert!(at_kill >= 4 && at_kill % 2 == 0, "checkpoint at {at_kill}");
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    for e in st["replay"]["entries"].as_array().unwrap() {
        let k: train::rl::fragment::FragmentKey =
            serde_json::from_value(e["meta"]["key"].clone()).unwrap();
        let file = format!("{}.safetensors", k.id());
        assert!(
            run.join("fragments").join("frags").join(&file).exists(),
            "the checkpoint's replay holds {file}, which is not on disk"
        );
    }
    // Without --resume the directory is refused.
    let r = rt().args(args(&[])).output().unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--resume"));
    // Resume to two checkpoints later.
    let target = (at_kill + 4).to_string();
    let r = rt()
        .args(args(&["--resume", "--iterations", &target]))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(iteration(&state), at_kill + 4);
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let its: Vec<u64> = text
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["iteration"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(
        its,
        (1..=at_kill + 4).collect::<Vec<_>>(),
        "every iteration logged once"
    );
    // The optimizer continued: its step count is one per update (one minibatch each).
    let opt = tch::Tensor::read_safetensors(run.join("optimizer.safetensors")).unwrap();
    let t = opt
        .iter()
        .find(|(n, _)| n == "t")
        .map(|(_, t)| t.int64_value(&[0]))
        .unwrap();
    assert_eq!(t as u64, at_kill + 4);
    // The replay's fragments are on disk, checksummed; nothing else is.
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    let held = st["replay"]["entries"].as_array().unwrap().len();
    let files = std::fs::read_dir(run.join("fragments").join("frags"))
        .unwrap()
        .count();
    assert_eq!(held, files);
    assert!(run.join("plots").join("rl.png").exists());
    assert!(run.join("plots").join("rl-families.png").exists());
    // `rl-plots` redraws them from metrics.jsonl; a directory without one is refused.
    std::fs::remove_dir_all(run.join("plots")).unwrap();
    let r = rt()
        .args(["rl-plots", run.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(run.join("plots").join("rl.png").exists());
    assert!(run.join("plots").join("rl-families.png").exists());
    let r = rt()
        .args(["rl-plots", run.join("fragments").to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && !err.contains("panicked"), "{err}");
    assert!(
        err.contains("metrics.jsonl") && err.contains("not an RL run"),
        "{err}"
    );
    // The checkpoint has the reference key names: it loads into a fresh model.
    let sd = train::checkpoint::StateDict::read(run.join("checkpoint.safetensors")).unwrap();
    let mut vs2 = nn::VarStore::new(Device::Cpu);
    let _m2 = Rocket2::new(&vs2, &cfg);
    train::checkpoint::load_into(&mut vs2, &sd).unwrap();
}

/// Every config under configs/train and every documented run's config (docs/results/rl)
/// loads and validates, and a config written with the queue deadline's old name
/// (`reset_deadline_ms`) still reads.
#[test]
fn shipped_rl_configs_load() {
    use train::rl::run::RlConfig;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (mut n, mut shaped) = (0, 0);
    for dir in ["configs/train", "docs/results/rl"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let c = RlConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
                c.validate().unwrap();
                assert!(c.batch_deadline_ms.is_some(), "{}", p.display());
                shaped += usize::from(c.reward.progress > 0.0);
                n += 1;
            }
        }
    }
    assert!(n >= 8, "{n} configs");
    assert!(shaped >= 1, "a run config with a progress reward");
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("old.toml");
    std::fs::write(
        &p,
        "model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\nreset_deadline_ms = 7\n",
    )
    .unwrap();
    assert_eq!(RlConfig::load(&p).unwrap().batch_deadline_ms, Some(7));
}

#[test]
fn bad_rl_configs_name_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("model = \"rocket2-tiny\"\niterations = 1\nenvs = 0\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n", "`envs`"),
        ("model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n[families]\nfishing = 1.0\n", "families.fishing"),
        ("model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n[ppo]\nclipp = 0.1\n", "clipp"),
        ("model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n[reward]\nprogress = -0.5\n", "reward.progress"),
        ("model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n[reward]\nshaping = 0.5\n", "shaping"),
    ];
    for (text, needle) in cases {
        let p = tmp.path().join("c.toml");
        std::fs::write(&p, text).unwrap();
        let r = rt()
            .args([
                "rl",
                "--config",
                p.to_str().unwrap(),
                "--init",
                "x",
                "--tasks",
                "y",
                "--out",
                "z",
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && !err.contains("panicked"), "{err}");
        assert!(
            err.contains(needle) && err.contains("c.toml"),
            "{needle:?} missing from {err}"
        );
    }
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
        && !std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|s| s.contains(") Z "))
            .unwrap_or(true)
}

/// `--workers 2`: the experience comes from two `rl-worker` processes. One is killed with
/// SIGKILL mid-run: the run restarts it, counts it, and still finishes every iteration;
/// when the run ends its workers end too.
#[test]
fn worker_processes_feed_the_trainer_and_a_killed_one_is_restarted() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (_, init, config, tasks) = setup(
        d,
        &["--toy", "--count", "8", "--seed", "2", "--time-limit", "30"],
        "model = \"rocket2-tiny\"\niterations = 14\nenvs = 2\nfragment_len = 8\nfragments_per_update = 2\ncheckpoint_every = 2\nseed = 5\nworkers = 2\n[ppo]\nminibatch = 2\nlr = 1e-4\n",
    );
    let run = d.join("run");
    let mut child = rt()
        .arg("rl")
        .arg("--config")
        .arg(&config)
        .arg("--init")
        .arg(&init)
        .arg("--tasks")
        .arg(&tasks)
        .arg("--out")
        .arg(&run)
        .args(["--quiet", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let state = run.join("rl_state.json");
    wait_for_checkpoint(&mut child, &state, 4);
    let pids: Vec<u32> =
        serde_json::from_str(&std::fs::read_to_string(run.join("workers/pids.json")).unwrap())
            .unwrap();
    assert_eq!(pids.len(), 2);
    assert!(pids.iter().all(|&p| alive(p) && p != child.id()));
    let killed = Command::new("kill")
        .args(["-9", &pids[0].to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("worker 0 stopped"), "{err}");
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let ms: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let its: Vec<u64> = ms
        .iter()
        .map(|m| m["iteration"].as_u64().unwrap())
        .collect();
    assert_eq!(its, (1..=14).collect::<Vec<_>>());
    let last = ms.last().unwrap();
    assert_eq!(last["worker_restarts"].as_u64(), Some(1), "{last}");
    assert!(last["env_steps"].as_u64().unwrap() >= 14 * 2 * 8);
    // Updates mix fragments of both worker processes.
    let most = ms
        .iter()
        .map(|m| m["update_workers"].as_u64().unwrap())
        .max()
        .unwrap();
    assert_eq!(most, 2, "fragments of both workers in one update");
    // The run's workers are gone with it.
    let now: Vec<u32> =
        serde_json::from_str(&std::fs::read_to_string(run.join("workers/pids.json")).unwrap())
            .unwrap();
    assert_ne!(now[0], pids[0], "worker 0 was replaced");
    std::thread::sleep(Duration::from_millis(200));
    for p in now.iter().chain(&pids) {
        assert!(!alive(*p), "worker {p} outlived the run");
    }
}

/// A worker that dies before delivering anything, again and again, stops the run with its
/// log named, instead of restarting forever.
#[test]
fn a_crash_looping_worker_stops_the_run() {
    use train::rl::worker::{WorkerPool, WorkerSpec};
    let tmp = tempfile::tempdir().unwrap();
    let config: train::rl::run::RlConfig = toml::from_str(
        "model = \"rocket2-tiny\"\niterations = 1\nenvs = 1\nfragment_len = 4\nfragments_per_update = 1\ncheckpoint_every = 1\nseed = 0\n",
    )
    .unwrap();
    let spec = WorkerSpec {
        config,
        tasks: tmp.path().join("tasks"),
        reference: tmp.path().join("init.safetensors"),
        broadcast: tmp.path().join("broadcast"),
        device: "cpu".into(),
        threads: 1,
    };
    // `false` exits at once: every start of the slot ends without a fragment.
    let mut pool = WorkerPool::start(Path::new("/bin/false"), tmp.path(), &spec, 1, 7).unwrap();
    let mut err = None;
    for _ in 0..20 {
        if let Err(e) = pool.collect(8) {
            err = Some(e.to_string());
            break;
        }
    }
    let err = err.expect("the pool gave up");
    assert!(
        err.contains("5 times in a row") && err.contains("worker-0.log"),
        "{err}"
    );
    assert_eq!(pool.restarts, 5);
}
