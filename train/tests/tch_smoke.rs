//! Smoke tests that libtorch is linked and usable: an optimiser step moves parameters the
//! right way, and a VarStore survives a safetensors round trip under the same names.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// Snapshot of every variable, detached from the graph and from later in-place updates.
fn snapshot(vs: &nn::VarStore) -> Vec<(String, Tensor)> {
    let mut vars: Vec<_> = vs
        .variables()
        .into_iter()
        .map(|(name, t)| (name, t.detach().copy()))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}

#[test]
fn adamw_steps_decrease_the_loss_of_a_linear_model() {
    tch::manual_seed(0);
    let device = train::device();
    let vs = nn::VarStore::new(device);
    let model = nn::linear(vs.root() / "fc", 3, 1, Default::default());
    let mut opt = nn::AdamW::default().build(&vs, 0.05).unwrap();

    // A noiseless linear target: y = x · w + b.
    let x = Tensor::randn([64, 3], (Kind::Float, device)); // [N, 3]
    let w = Tensor::from_slice(&[1.5f32, -2.0, 0.5])
        .view([3, 1])
        .to_device(device); // [3, 1]
    let y = x.matmul(&w) + 0.25; // [N, 1]

    let loss = |model: &nn::Linear| model.forward(&x).mse_loss(&y, tch::Reduction::Mean);
    let before = snapshot(&vs);
    let initial = tch::no_grad(|| loss(&model)).double_value(&[]);
    for _ in 0..100 {
        opt.backward_step(&loss(&model));
    }
    let last = tch::no_grad(|| loss(&model)).double_value(&[]);

    assert!(last < 0.1 * initial, "loss went from {initial} to {last}");
    let after = snapshot(&vs);
    let names: Vec<_> = after.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["fc.bias", "fc.weight"]);
    for ((name, b), (_, a)) in before.iter().zip(&after) {
        assert!(!a.equal(b), "{name} did not change");
    }
}

#[test]
fn varstore_safetensors_round_trip_restores_identical_tensors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.safetensors");

    let build = |seed: i64| {
        tch::manual_seed(seed);
        let vs = nn::VarStore::new(Device::Cpu);
        let root = vs.root();
        let _fc = nn::linear(&root / "head" / "fc", 4, 2, Default::default());
        let _scale = root.var("scale", &[3], nn::Init::Uniform { lo: -1.0, up: 1.0 });
        vs
    };
    let saved = build(1);
    saved.save(&path).unwrap();

    let mut loaded = build(2);
    let (want, fresh) = (snapshot(&saved), snapshot(&loaded));
    assert!(
        want.iter().zip(&fresh).any(|((_, a), (_, b))| !a.equal(b)),
        "the two seeds gave the same values, so the test would prove nothing"
    );
    loaded.load(&path).unwrap();

    let got = snapshot(&loaded);
    assert_eq!(want.len(), 3);
    assert_eq!(want.len(), got.len());
    for ((wn, w), (gn, g)) in want.iter().zip(&got) {
        assert_eq!(wn, gn);
        assert_eq!(w.size(), g.size(), "{wn}");
        assert_eq!(w.kind(), g.kind(), "{wn}");
        assert!(w.equal(g), "{wn} differs after load");
    }
}
