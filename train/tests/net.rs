//! The networked trainer against a real `nats-server` (JetStream, file storage in a temp
//! dir, a random port on 127.0.0.1), with real `rocket-train trainer` and `rocket-train
//! worker` processes and a directory object store:
//!
//! * exactly once: every fragment a worker published is trained on at most `max_reuse` (1)
//!   times, and is either consumed or still waiting in the stream: none is lost;
//! * a worker killed with SIGKILL: its lease expires, the others go on, a new one joins;
//! * the trainer killed with SIGKILL and resumed: it continues from its checkpoint, gets the
//!   unacked fragments, trains on none twice; meanwhile the bounded stream stops the workers;
//! * the trainer aborted after pulling fragments and before recording or acking them: the
//!   server redelivers them to the resumed trainer;
//! * the server restarted mid-run: everyone reconnects, no acked fragment is lost;
//! * corrupt fragment objects: detected by checksum, counted, skipped.
//!
//! The tests run one at a time (each starts five processes on a small machine).

use std::collections::{BTreeMap, BTreeSet};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tch::{nn, Device};

static SERIAL: Mutex<()> = Mutex::new(());

fn rt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rocket-train"))
}

/// A nats-server with JetStream on 127.0.0.1, stopped on drop.
struct Nats {
    child: Option<Child>,
    port: u16,
    dir: PathBuf,
}

impl Nats {
    fn start(dir: &Path) -> Nats {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut n = Nats {
            child: None,
            port,
            dir: dir.to_path_buf(),
        };
        n.spawn();
        n
    }

    fn spawn(&mut self) {
        std::fs::create_dir_all(self.dir.join("js")).unwrap();
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("nats.log"))
            .unwrap();
        let child = Command::new(nats_server())
            .args([
                "-a",
                "127.0.0.1",
                "-p",
                &self.port.to_string(),
                "-js",
                "-sd",
            ])
            .arg(self.dir.join("js"))
            .stdout(Stdio::null())
            .stderr(Stdio::from(log))
            .spawn()
            .expect("nats-server on PATH (scripts/setup.sh installs it)");
        self.child = Some(child);
        let t0 = Instant::now();
        while TcpStream::connect(("127.0.0.1", self.port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "nats-server did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn url(&self) -> String {
        format!("nats://127.0.0.1:{}", self.port)
    }

    /// SIGTERM (a clean shutdown that flushes the file store), then wait.
    fn stop(&mut self) {
        if let Some(mut c) = self.child.take() {
            signal(c.id(), "-TERM");
            let _ = c.wait();
        }
    }
}

impl Drop for Nats {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `$NATS_SERVER`, else `nats-server` on PATH, else Debian's /usr/sbin/nats-server (not on
/// every user's PATH).
fn nats_server() -> PathBuf {
    if let Some(p) = std::env::var_os("NATS_SERVER") {
        return PathBuf::from(p);
    }
    let on_path = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join("nats-server").is_file()))
        .unwrap_or(false);
    if on_path || !Path::new("/usr/sbin/nats-server").is_file() {
        PathBuf::from("nats-server")
    } else {
        PathBuf::from("/usr/sbin/nats-server")
    }
}

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Processes killed on drop.
struct Procs(Vec<Child>);

impl Drop for Procs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

struct Run {
    dir: PathBuf,
    nats: Nats,
    config: PathBuf,
    init: PathBuf,
    tasks: PathBuf,
    store: PathBuf,
    out: PathBuf,
}

const MAX_REUSE: u32 = 1;

fn setup(d: &Path, iterations: u64) -> Run {
    let tasks = d.join("tasks");
    let ok = rt()
        .args([
            "synth",
            "--toy",
            "--count",
            "8",
            "--seed",
            "2",
            "--time-limit",
            "30",
            "--quiet",
            "--out",
        ])
        .arg(&tasks)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());
    let cfg = export::model_config::ModelConfig::preset("rocket2-tiny").unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let _m = train::model::Rocket2::new(&vs, &cfg);
    let init = d.join("init.safetensors");
    train::checkpoint::save(&vs, &init).unwrap();
    let config = d.join("rl.toml");
    std::fs::write(
        &config,
        format!(
            "model = \"rocket2-tiny\"\niterations = {iterations}\nenvs = 2\nfragment_len = 8\n\
             fragments_per_update = 3\ncheckpoint_every = 2\nseed = 5\n\
             [ppo]\nminibatch = 3\nlr = 1e-4\n\
             [replay]\ncapacity = 100000\nmax_staleness = 1000000\nmax_reuse = {MAX_REUSE}\n"
        ),
    )
    .unwrap();
    Run {
        dir: d.to_path_buf(),
        nats: Nats::start(&d.join("nats")),
        config,
        init,
        tasks,
        store: d.join("store"),
        out: d.join("run"),
    }
}

impl Run {
    fn trainer(&self, extra: &[&str], log: &str) -> Child {
        let err = std::fs::File::create(self.dir.join(log)).unwrap();
        rt().arg("trainer")
            .args(["--nats", &self.nats.url(), "--store"])
            .arg(&self.store)
            .args(["--run", "t1", "--config"])
            .arg(&self.config)
            .arg("--init")
            .arg(&self.init)
            .arg("--tasks")
            .arg(&self.tasks)
            .arg("--out")
            .arg(&self.out)
            .args([
                "--quiet",
                "--threads",
                "1",
                "--ack-wait",
                "3",
                "--lease-ttl",
                "3",
            ])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::from(err))
            .spawn()
            .unwrap()
    }

    fn worker(&self, i: usize, extra: &[&str]) -> Child {
        let err = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join(format!("worker-{i}.log")))
            .unwrap();
        rt().arg("worker")
            .args(["--nats", &self.nats.url(), "--store"])
            .arg(&self.store)
            .args([
                "--run",
                "t1",
                "--threads",
                "1",
                "--seed",
                &i.to_string(),
                "--ledger",
            ])
            .arg(self.ledger(i))
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::from(err))
            .spawn()
            .unwrap()
    }

    fn ledger(&self, i: usize) -> PathBuf {
        self.dir.join(format!("ledger-{i}.txt"))
    }

    fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(name)).unwrap_or_default()
    }

    /// Every id the workers' ledgers list (published and acked by the server).
    fn produced(&self, workers: usize) -> Vec<String> {
        (0..workers)
            .flat_map(|i| {
                std::fs::read_to_string(self.ledger(i))
                    .unwrap_or_default()
                    .lines()
                    .map(|l| l.to_string())
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    fn net_state(&self) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(self.out.join("net_state.json")).unwrap())
            .unwrap()
    }

    fn status(&self) -> serde_json::Value {
        let out = rt()
            .args(["net-status", "--nats", &self.nats.url(), "--run", "t1"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    }

    fn iteration(&self) -> u64 {
        std::fs::read_to_string(self.out.join("rl_state.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["iteration"].as_u64())
            .unwrap_or(0)
    }

    /// Waits (at most `secs`) until `done` holds, the trainer still running meanwhile.
    fn wait_for(&self, trainer: &mut Child, secs: u64, what: &str, done: impl Fn(&Run) -> bool) {
        let t0 = Instant::now();
        while !done(self) {
            assert!(
                t0.elapsed() < Duration::from_secs(secs),
                "no {what} in time:\n{}",
                self.log("trainer.log")
            );
            assert!(
                trainer.try_wait().unwrap().is_none(),
                "the trainer ended before {what}:\n{}",
                self.log("trainer.log")
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits for the trainer (its log `log`), then for every worker still running, all to
    /// exit successfully.
    fn finish(&self, trainer: &mut Child, log: &str, ws: &mut Procs, skip: usize) {
        wait_exit(trainer, 300, log, self.dir.join(log));
        for (i, w) in ws.0.iter_mut().enumerate().skip(skip) {
            wait_exit(w, 90, "a worker", self.dir.join(format!("worker-{i}.log")));
        }
    }

    fn wait_iteration(&self, trainer: &mut Child, it: u64) {
        self.wait_for(
            trainer,
            300,
            &format!("checkpoint at iteration {it}"),
            |r| r.iteration() >= it,
        );
    }

    /// Checks the books: no id published twice, every consumed id was published, none trained
    /// on beyond `max_reuse`, and each published id consumed, dropped as corrupt, or still in
    /// the stream. Returns the consumed map.
    fn audit(&self, workers: usize) -> BTreeMap<String, u64> {
        let produced = self.produced(workers);
        let ids: BTreeSet<String> = produced
            .iter()
            .map(|l| l.split('\t').next().unwrap().to_string())
            .collect();
        assert_eq!(ids.len(), produced.len(), "an id published twice");
        let corrupt: BTreeSet<String> = produced
            .iter()
            .filter(|l| l.ends_with("\tcorrupt"))
            .map(|l| l.split('\t').next().unwrap().to_string())
            .collect();
        let st = self.net_state();
        let consumed: BTreeMap<String, u64> = st["consumed"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
            .collect();
        for (id, uses) in &consumed {
            assert!(ids.contains(id), "{id} consumed but never published");
            assert!(!corrupt.contains(id), "{id} was corrupt and still consumed");
            assert!(
                *uses <= u64::from(MAX_REUSE),
                "{id} trained on {uses} times"
            );
        }
        let status = self.status();
        let waiting = status["messages"].as_u64().unwrap();
        let corrupt_n = st["counts"]["corrupt"].as_u64().unwrap();
        // Corrupted objects are skipped as they arrive (some may still be waiting).
        assert!(corrupt_n <= corrupt.len() as u64, "{st}");
        assert_eq!(
            ids.len() as u64,
            consumed.len() as u64 + corrupt_n + waiting,
            "published = consumed + corrupt + waiting in the stream ({status})"
        );
        consumed
    }
}

/// Waits for `c` to exit successfully; the log file is shown on failure.
fn wait_exit(c: &mut Child, secs: u64, what: &str, log: PathBuf) {
    let t0 = Instant::now();
    let show = || std::fs::read_to_string(&log).unwrap_or_default();
    loop {
        if let Some(s) = c.try_wait().unwrap() {
            assert!(s.success(), "{what} failed ({s}):\n{}", show());
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(secs),
            "{what} did not end:\n{}",
            show()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn metrics(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn every_fragment_is_trained_at_most_max_reuse_times_and_none_is_lost() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let r = setup(tmp.path(), 6);
    let mut trainer = r.trainer(&[], "trainer.log");
    let mut ws = Procs((0..3).map(|i| r.worker(i, &[])).collect());
    r.finish(&mut trainer, "trainer.log", &mut ws, 0);
    let consumed = r.audit(3);
    let trained: u64 = consumed.values().sum();
    assert_eq!(trained, 6 * 3, "6 updates of 3 fragments, each used once");
    let ms = metrics(&r.out);
    assert_eq!(
        ms.iter()
            .map(|m| m["iteration"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        (1..=6).collect::<Vec<_>>()
    );
    // All three workers fed the run.
    let workers: BTreeSet<&str> = consumed
        .keys()
        .map(|k| k.split('-').next().unwrap())
        .collect();
    assert_eq!(workers.len(), 3, "{workers:?}");
    let log = r.log("trainer.log");
    assert_eq!(log.matches("joined").count(), 3, "{log}");
    let st = r.net_state();
    assert_eq!(st["counts"]["corrupt"], 0);
}

#[test]
fn a_killed_worker_loses_its_lease_and_a_new_one_joins() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    // Long enough for a lease to expire and a replacement to contribute.
    let r = setup(tmp.path(), 40);
    let mut trainer = r.trainer(&[], "trainer.log");
    let mut ws = Procs((0..3).map(|i| r.worker(i, &[])).collect());
    r.wait_iteration(&mut trainer, 2);
    signal(ws.0[0].id(), "-KILL");
    let _ = ws.0[0].wait();
    r.wait_for(&mut trainer, 60, "lease expiry", |r| {
        r.log("trainer.log").contains("lease expired")
    });
    // The replacement joins (slot 3) while the run goes on.
    ws.0.push(r.worker(3, &[]));
    r.finish(&mut trainer, "trainer.log", &mut ws, 1);
    let log = r.log("trainer.log");
    assert_eq!(log.matches("lease expired").count(), 1, "{log}");
    assert_eq!(log.matches("joined").count(), 4, "{log}");
    let consumed = r.audit(4);
    // The killed worker's fragments before it died count; the new worker contributed.
    let first = |i: usize| -> String {
        std::fs::read_to_string(r.ledger(i))
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .split('-')
            .next()
            .unwrap()
            .to_string()
    };
    let (dead, fresh) = (first(0), first(3));
    assert_ne!(dead, fresh, "a restarted worker takes a new id");
    assert!(
        consumed.keys().any(|k| k.starts_with(&format!("{fresh}-"))),
        "the new worker fed the trainer"
    );
    let ms = metrics(&r.out);
    let last = ms.last().unwrap();
    assert_eq!(last["iteration"], 40);
    assert_eq!(last["net"]["lost_workers"], 1, "{last}");
    assert_eq!(last["net"]["joined_workers"], 4, "{last}");
}

#[test]
fn a_killed_trainer_resumes_and_the_bounded_stream_holds_the_workers() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let r = setup(tmp.path(), 8);
    let bound = ["--stream-max-msgs", "12"];
    let mut trainer = r.trainer(&bound, "trainer.log");
    let mut ws = Procs((0..3).map(|i| r.worker(i, &[])).collect());
    r.wait_iteration(&mut trainer, 2);
    signal(trainer.id(), "-KILL");
    let _ = trainer.wait();
    // No trainer: the stream fills to its bound and the workers wait.
    let t0 = Instant::now();
    loop {
        let s = r.status();
        let n = s["messages"].as_u64().unwrap();
        assert!(n <= 12, "the stream grew past its bound: {s}");
        if n == 12 {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the stream never filled: {s}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let before = r.produced(3).len();
    std::thread::sleep(Duration::from_secs(2));
    let s = r.status();
    assert_eq!(s["messages"], 12, "{s}");
    assert_eq!(
        r.produced(3).len(),
        before,
        "workers published into a full stream"
    );
    let blocked: u64 = s["workers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["blocked_ms"].as_u64().unwrap())
        .sum();
    assert!(
        blocked > 0,
        "the workers' heartbeats report waiting on the full stream: {s}"
    );
    let mut trainer = r.trainer(&[&bound[..], &["--resume"]].concat(), "trainer2.log");
    r.finish(&mut trainer, "trainer2.log", &mut ws, 0);
    r.audit(3);
    let its: Vec<u64> = metrics(&r.out)
        .iter()
        .map(|m| m["iteration"].as_u64().unwrap())
        .collect();
    assert_eq!(
        its,
        (1..=8).collect::<Vec<_>>(),
        "each iteration logged once"
    );
    let st = r.net_state();
    assert!(
        st["counts"]["redelivered"].as_u64().unwrap() + st["counts"]["received"].as_u64().unwrap()
            > 0,
        "{st}"
    );
}

/// The trainer dies after it pulled fragments and before it recorded or acked them: the
/// resumed trainer gets them again from the server (redelivered after `--ack-wait`).
#[test]
fn unacked_fragments_come_back_after_a_trainer_crash() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let r = setup(tmp.path(), 6);
    let mut trainer = r.trainer(&["--fault-abort-before-ack", "4"], "trainer.log");
    let mut ws = Procs((0..2).map(|i| r.worker(i, &[])).collect());
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = trainer.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "{}",
            r.log("trainer.log")
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(!status.success(), "the hook aborts the trainer");
    assert!(r.log("trainer.log").contains("aborting before the ack"));
    // Past the 3 s ack wait: the server redelivers what the dead trainer held.
    std::thread::sleep(Duration::from_secs(4));
    let mut trainer = r.trainer(&["--resume"], "trainer2.log");
    r.finish(&mut trainer, "trainer2.log", &mut ws, 0);
    r.audit(2);
    let st = r.net_state();
    assert!(st["counts"]["redelivered"].as_u64().unwrap() >= 1, "{st}");
    let its: Vec<u64> = metrics(&r.out)
        .iter()
        .map(|m| m["iteration"].as_u64().unwrap())
        .collect();
    assert_eq!(its, (1..=6).collect::<Vec<_>>());
}

#[test]
fn a_restarted_server_loses_no_acked_fragment() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let mut r = setup(tmp.path(), 8);
    let mut trainer = r.trainer(&[], "trainer.log");
    let mut ws = Procs((0..3).map(|i| r.worker(i, &[])).collect());
    r.wait_iteration(&mut trainer, 2);
    let before = r.produced(3).len();
    r.nats.stop();
    std::thread::sleep(Duration::from_secs(1));
    r.nats.spawn();
    r.finish(&mut trainer, "trainer.log", &mut ws, 0);
    assert!(
        r.produced(3).len() > before,
        "workers published after the restart"
    );
    r.audit(3);
    assert_eq!(metrics(&r.out).last().unwrap()["iteration"], 8);
}

#[test]
fn corrupt_fragment_objects_are_counted_and_skipped() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let r = setup(tmp.path(), 4);
    let mut trainer = r.trainer(&[], "trainer.log");
    let mut ws = Procs(vec![r.worker(0, &["--fault-corrupt-every", "3"])]);
    r.finish(&mut trainer, "trainer.log", &mut ws, 0);
    let consumed = r.audit(1);
    assert_eq!(consumed.values().sum::<u64>(), 4 * 3);
    let st = r.net_state();
    assert!(st["counts"]["corrupt"].as_u64().unwrap() >= 1, "{st}");
    let log = r.log("trainer.log");
    assert!(log.contains("truncated"), "{log}");
}
