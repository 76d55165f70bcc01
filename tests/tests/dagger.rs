//! DAgger through `rocket-train expert --policy`: an exported model drives, the scripted expert
//! labels. With `beta = 1` the expert drives every step and the set equals a plain expert
//! run; with `beta = 0` every step is the learner's (marked perturbed), labelled with what the
//! expert would do there; in between, about `beta` of the steps are the expert's. The set
//! does not depend on the thread count.

use export::graph::{Precision, Weights};
use export::model_config::ModelConfig;
use export::package::export_policy;
use rocket_tasks::demo::{DemoSet, Shard};
use rocket_tasks::store::Manifest;
use rocket_tasks::{synthesize, Difficulty, SynthConfig, TaskStore};
use std::path::{Path, PathBuf};
use train::expert_cmd::{expert, ExpertArgs};
use train::model::Rocket2;
use train::tch::{nn, Device};

fn args(
    tasks: &Path,
    out: PathBuf,
    policy: Option<PathBuf>,
    beta: f64,
    threads: usize,
) -> ExpertArgs {
    ExpertArgs {
        tasks: tasks.to_path_buf(),
        episodes: 4,
        out,
        search: true,
        seed: 3,
        threads,
        policy,
        beta,
        quiet: true,
        ..ExpertArgs::default()
    }
}

/// Every shard of a set, concatenated.
fn read(dir: &Path) -> Vec<Shard> {
    let set = DemoSet::open(dir).unwrap();
    (0..set.manifest.shards.len())
        .map(|i| set.shard(i).unwrap())
        .collect()
}

#[test]
fn dagger_sets_record_the_learner_with_expert_labels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A fresh rocket2-tiny, exported: a learner that knows nothing.
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    train::tch::manual_seed(5);
    let vs = nn::VarStore::new(Device::Cpu);
    let _model = Rocket2::new(&vs, &cfg);
    let ckpt = d.join("checkpoint.safetensors");
    train::checkpoint::save(&vs, &ckpt).unwrap();
    let onnx = d.join("onnx");
    export_policy(
        &cfg,
        &Weights::from_safetensors(&ckpt).unwrap(),
        Precision::F32,
        &onnx,
        "test",
    )
    .unwrap();

    let config = SynthConfig {
        seed: 21,
        difficulties: vec![Difficulty::Easy],
        time_limit: 50,
        ..SynthConfig::default()
    };
    let (tasks, _) = synthesize(&config, 4, 2, &()).unwrap();
    let store = d.join("tasks");
    TaskStore::write(
        &store,
        &tasks,
        &Manifest::new(&config, &tasks, Default::default()),
    )
    .unwrap();

    // The expert alone, and the expert with beta = 1: the same set.
    expert(&args(&store, d.join("plain"), None, 0.0, 2)).unwrap();
    expert(&args(&store, d.join("beta1"), Some(onnx.clone()), 1.0, 2)).unwrap();
    let (plain, beta1) = (read(&d.join("plain")), read(&d.join("beta1")));
    assert_eq!(plain.len(), beta1.len());
    for (a, b) in plain.iter().zip(&beta1) {
        assert!(
            a.frames == b.frames,
            "beta = 1 saw other frames than the expert"
        );
        assert_eq!(a.label_camera, b.label_camera);
        assert_eq!(a.exec_buttons, b.exec_buttons);
        assert!(b.perturbed.iter().all(|&p| p == 0));
    }

    // beta = 0: the learner drives every step; the labels are the expert's.
    expert(&args(&store, d.join("beta0"), Some(onnx.clone()), 0.0, 2)).unwrap();
    let beta0 = read(&d.join("beta0"));
    let n: usize = beta0.iter().map(Shard::len).sum();
    assert!(
        (100..=4 * 50).contains(&n),
        "{n} steps in 4 episodes of at most 50"
    );
    assert!(beta0.iter().all(|s| s.perturbed.iter().all(|&p| p == 1)));
    let differ: usize = beta0
        .iter()
        .map(|s| {
            (0..s.len())
                .filter(|&t| {
                    s.exec_camera[t] != s.label_camera[t] || s.exec_buttons[t] != s.label_buttons[t]
                })
                .count()
        })
        .sum();
    assert!(
        differ * 2 > n,
        "an untrained learner acts as the expert would on {} of {n} steps",
        n - differ
    );
    // The expert's label on the learner's states is not the plain run's label sequence.
    assert!(beta0[0].frames != plain[0].frames);

    // In between: about beta of the steps are the expert's; the set is the same on 1 thread.
    expert(&args(&store, d.join("half2"), Some(onnx.clone()), 0.5, 2)).unwrap();
    expert(&args(&store, d.join("half1"), Some(onnx), 0.5, 1)).unwrap();
    let (h2, h1) = (read(&d.join("half2")), read(&d.join("half1")));
    let steps: usize = h2.iter().map(Shard::len).sum();
    let learner: usize = h2
        .iter()
        .map(|s| s.perturbed.iter().filter(|&&p| p == 1).count())
        .sum();
    let share = learner as f64 / steps as f64;
    assert!(
        (0.35..=0.65).contains(&share),
        "the learner drove {learner} of {steps} steps with beta 0.5"
    );
    assert_eq!(h1.len(), h2.len());
    for (a, b) in h1.iter().zip(&h2) {
        assert!(a.frames == b.frames, "the set depends on the thread count");
        assert_eq!(a.label_buttons, b.label_buttons);
        assert_eq!(a.exec_camera, b.exec_camera);
    }

    // Bad input names the flag.
    let e = format!(
        "{:#}",
        expert(&args(&store, d.join("bad"), None, 0.5, 1)).unwrap_err()
    );
    assert!(e.contains("--policy"), "{e}");
    let mut a = args(&store, d.join("bad"), Some(d.join("onnx")), 0.0, 1);
    a.size = 96;
    let e = format!("{:#}", expert(&a).unwrap_err());
    assert!(e.contains("--size 64"), "{e}");
    a.size = 64;
    a.beta = 1.5;
    let e = format!("{:#}", expert(&a).unwrap_err());
    assert!(e.contains("--beta 1.5"), "{e}");
}
