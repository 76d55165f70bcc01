//! The imitation pipeline at CI size: a few synthesized tasks, expert demonstrations written
//! and read back, a few hundred training steps of rocket2-tiny. The training loss falls, a
//! checkpoint round-trips to identical logits, and `--resume` continues from the saved step to
//! the same weights as an uninterrupted run.

use export::model_config::ModelConfig;
use rocket_tasks::demo::{record_episode, DemoConfig, DemoSet, DemoWriter};
use rocket_tasks::expert::{Expert, ExpertConfig};
use rocket_tasks::{synthesize, Difficulty, GoalRenderer, SynthConfig, TaskEnv};
use std::path::Path;
use tch::{nn, Device, Kind, Tensor};
use train::checkpoint;
use train::il::{self, IlOptions, Metrics};
use train::model::{PolicyInput, PolicyState, Rocket2};
use voxel_sim::pixel_env::ObsConfig;

/// A small demonstration set: 10 easy tasks of 80 steps, the expert with perturbations, with
/// scene labels.
fn demos(dir: &Path) {
    demos_with(dir, true)
}

fn demos_with(dir: &Path, scene: bool) {
    let config = SynthConfig {
        seed: 5,
        difficulties: vec![Difficulty::Easy],
        time_limit: 80,
        ..SynthConfig::default()
    };
    let (tasks, _) = synthesize(&config, 10, 2, &()).unwrap();
    let mut w = DemoWriter::create(
        dir,
        DemoConfig {
            image_size: 64,
            shard_frames: 300,
            scene,
            ..DemoConfig::default()
        },
        Default::default(),
    )
    .unwrap();
    let mut env = TaskEnv::new(ObsConfig {
        width: 64,
        height: 64,
        ids: true,
    });
    let mut goals = GoalRenderer::new();
    for t in &tasks {
        let mut ex = Expert::new(ExpertConfig {
            epsilon: 0.05,
            seed: t.id,
            ..ExpertConfig::default()
        });
        let rec = record_episode(&mut env, t, &mut ex, &mut goals, 8).unwrap();
        assert_eq!(rec.frames.len(), rec.steps.len() * 64 * 64 * 3);
        w.add(&rec).unwrap();
    }
    let m = w.finish().unwrap();
    assert_eq!(m.episodes, 10);
    assert!(m.shards.len() >= 2, "several shards: {:?}", m.shards);
    // Read back: every shard, and the segments point inside them.
    let set = DemoSet::open(dir).unwrap();
    let mut frames = 0;
    for i in 0..set.manifest.shards.len() {
        let s = set.shard(i).unwrap();
        frames += s.len();
        assert!(s
            .segments
            .iter()
            .all(|g| g[0] >= 0 && (g[0] + g[1]) as usize <= s.len()));
        assert!(s.label_camera.iter().all(|&c| (c as usize) < 121));
        assert_eq!(s.scene.len(), if scene { s.len() * 64 } else { 0 });
    }
    assert_eq!(frames, m.frames);
    assert!(
        m.segments > m.episodes,
        "relabelled segments were added: {}",
        m.segments
    );
}

fn options(data: &Path, out: &Path, steps: u64) -> IlOptions {
    IlOptions {
        data: vec![data.to_path_buf()],
        out: out.to_path_buf(),
        steps,
        batch: 4,
        seq_len: 32,
        lr: 1e-3,
        warmup: 20,
        log_every: 10,
        val_every: 100,
        checkpoint_every: 50,
        val_windows: 8,
        quiet: true,
        ..IlOptions::default()
    }
}

fn history(run: &Path) -> Vec<Metrics> {
    train::il::plot::read_history(&run.join("metrics.jsonl"))
}

fn weights(path: &Path) -> Vec<(String, Tensor)> {
    let mut v = Tensor::read_safetensors(path).unwrap();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// The largest |Δ| between two runs' checkpoints over the weights whose key starts with
/// `prefix` (0 when none moved).
fn max_change(a: &Path, b: &Path, prefix: &str) -> f64 {
    let (wa, wb) = (
        weights(&a.join("checkpoint.safetensors")),
        weights(&b.join("checkpoint.safetensors")),
    );
    wa.iter()
        .zip(&wb)
        .filter(|((n, _), _)| n.starts_with(prefix))
        .map(|((_, x), (_, y))| (x - y).abs().max().double_value(&[]))
        .fold(0f64, f64::max)
}

#[test]
fn imitation_learns_checkpoints_round_trip_and_resume_continues() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("demos");
    demos(&data);
    tch::set_num_threads(2);

    // The loss falls.
    let run = tmp.path().join("run");
    il::train(&options(&data, &run, 150), false).unwrap();
    let h = history(&run);
    assert_eq!(h.len(), 15);
    let mean = |m: &[Metrics]| m.iter().map(|x| x.loss).sum::<f64>() / m.len() as f64;
    let (first, last) = (mean(&h[..3]), mean(&h[h.len() - 3..]));
    assert!(last < 0.7 * first, "loss {first:.4} → {last:.4}");
    for f in ["loss.png", "accuracy.png"] {
        image::open(run.join("plots").join(f)).unwrap();
    }
    // A second run into the same directory without --resume is refused.
    let e = il::train(&options(&data, &run, 150), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--resume"), "{e}");

    // Save → load → identical logits.
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let load = |path: &Path| {
        let mut vs = nn::VarStore::new(Device::Cpu);
        let m = Rocket2::new(&vs, &cfg);
        checkpoint::load_into(&mut vs, &checkpoint::StateDict::read(path).unwrap()).unwrap();
        (vs, m)
    };
    let (vs_a, a) = load(&run.join("checkpoint.safetensors"));
    checkpoint::save(&vs_a, tmp.path().join("again.safetensors")).unwrap();
    let (_vs_b, b) = load(&tmp.path().join("again.safetensors"));
    let _g = tch::no_grad_guard();
    tch::manual_seed(3);
    let img = Tensor::randint(256, [2, 3, 64, 64, 3], (Kind::Uint8, Device::Cpu));
    let goal = Tensor::randint(256, [2, 64, 64, 3], (Kind::Uint8, Device::Cpu));
    let mask = Tensor::randint(2, [2, 64, 64], (Kind::Uint8, Device::Cpu));
    let obj = Tensor::full([2, 3], 6, (Kind::Int64, Device::Cpu));
    let pb = Tensor::zeros([2, 3, 19], (Kind::Int64, Device::Cpu));
    let pc = Tensor::zeros([2, 3, 2], (Kind::Float, Device::Cpu));
    let logits = |m: &Rocket2| {
        let cross = m.encode_goal(&goal, &mask);
        let input = PolicyInput {
            image: &img,
            obj_id: &obj,
            prev_buttons: &pb,
            prev_camera: &pc,
        };
        m.forward(
            &input,
            &cross,
            &mut PolicyState::initial(&cfg, 2, Device::Cpu),
        )
        .buttons_logp
    };
    assert!(
        logits(&a).equal(&logits(&b)),
        "logits differ after a round trip"
    );
    drop(_g);

    // --resume: 30 steps, then resume to 50, equals 50 straight.
    let straight = tmp.path().join("straight");
    il::train(&options(&data, &straight, 50), false).unwrap();
    let resumed = tmp.path().join("resumed");
    il::train(&options(&data, &resumed, 30), false).unwrap();
    let st: il::TrainState =
        serde_json::from_str(&std::fs::read_to_string(resumed.join("train_state.json")).unwrap())
            .unwrap();
    assert_eq!(st.step, 30);
    // As if it had been killed at step 45, between checkpoints: it had logged step 40 and
    // torn the next line; the resumed run trains 31–50 again and logs each step once.
    let log = resumed.join("metrics.jsonl");
    let text = std::fs::read_to_string(&log).unwrap();
    let last = text
        .lines()
        .last()
        .unwrap()
        .replacen("\"step\":30", "\"step\":40", 1);
    assert!(last.contains("\"step\":40"), "{last}");
    std::fs::write(&log, format!("{text}{last}\n{{\"step\":5")).unwrap();
    il::train(&options(&data, &resumed, 50), true).unwrap();
    let st: il::TrainState =
        serde_json::from_str(&std::fs::read_to_string(resumed.join("train_state.json")).unwrap())
            .unwrap();
    assert_eq!(st.step, 50);
    let h = history(&resumed);
    let steps: Vec<u64> = h.iter().map(|m| m.step).collect();
    assert_eq!(
        steps,
        (1..=5).map(|k| k * 10).collect::<Vec<_>>(),
        "the log continues from step 30"
    );
    let (ws, wr) = (
        weights(&straight.join("checkpoint.safetensors")),
        weights(&resumed.join("checkpoint.safetensors")),
    );
    assert_eq!(ws.len(), wr.len());
    let mut worst = 0f64;
    for ((n1, t1), (n2, t2)) in ws.iter().zip(&wr) {
        assert_eq!(n1, n2);
        worst = worst.max((t1 - t2).abs().max().double_value(&[]));
    }
    assert!(
        worst < 1e-5,
        "resumed weights differ from the straight run by {worst}"
    );
}

#[test]
fn sets_aggregate_with_a_frame_cap_and_init_starts_from_given_weights() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    demos(&a);
    demos(&b);
    tch::set_num_threads(2);
    let one = il::data::Demos::load(&a).unwrap();
    let two = il::data::Demos::load_sets(&[a.clone(), b.clone()], None).unwrap();
    assert_eq!(two.frames, 2 * one.frames);
    assert_eq!(two.train_segments(), 2 * one.train_segments());
    // A cap below the first shard keeps the first shard of each set.
    let first = DemoSet::open(&a).unwrap().manifest.shards[0].frames;
    assert!(first < one.frames);
    let capped = il::data::Demos::load_sets(&[a.clone(), b.clone()], Some(first)).unwrap();
    assert_eq!(capped.frames, 2 * first);
    // Sets at different frame sizes are refused, naming both.
    let c = tmp.path().join("c");
    DemoWriter::create(
        &c,
        DemoConfig {
            image_size: 32,
            ..DemoConfig::default()
        },
        Default::default(),
    )
    .unwrap()
    .finish()
    .unwrap();
    let e = il::data::Demos::load_sets(&[a.clone(), c.clone()], None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("32×32") && e.contains("64×64"), "{e}");

    // Train on both sets, then --init from that run: one step at a negligible learning rate
    // stays at its weights; a fresh model does not.
    let run = tmp.path().join("run");
    let mut o = options(&a, &run, 20);
    o.data.push(b.clone());
    il::train(&o, false).unwrap();
    let tuned = tmp.path().join("tuned");
    let mut o = options(&a, &tuned, 1);
    o.lr = 1e-12;
    o.warmup = 1;
    o.init = Some(run.clone());
    il::train(&o, false).unwrap();
    let fresh = tmp.path().join("fresh");
    let mut o = options(&a, &fresh, 1);
    o.lr = 1e-12;
    o.warmup = 1;
    il::train(&o, false).unwrap();
    let dist = |x: &Path, y: &Path| {
        weights(&x.join("checkpoint.safetensors"))
            .iter()
            .zip(&weights(&y.join("checkpoint.safetensors")))
            .map(|((_, s), (_, t))| (s - t).abs().max().double_value(&[]))
            .fold(0f64, f64::max)
    };
    assert!(dist(&run, &tuned) < 1e-6, "--init moved the weights");
    assert!(
        dist(&run, &fresh) > 1e-3,
        "a fresh model equals the trained one"
    );
    // --init naming a directory without a checkpoint is an error naming the flag.
    let mut o = options(&a, &tmp.path().join("bad"), 1);
    o.init = Some(tmp.path().join("nothing"));
    let e = format!("{:#}", il::train(&o, false).unwrap_err());
    assert!(e.contains("--init"), "{e}");
    // A --goal-dropout that is not a share of the windows is refused, naming the flag.
    for bad in [1.0, -0.1, f64::NAN] {
        let mut o = options(&a, &tmp.path().join("bad-dropout"), 1);
        o.goal_dropout = bad;
        let e = format!("{:#}", il::train(&o, false).unwrap_err());
        assert!(
            e.contains("--goal-dropout") && e.contains("below 1"),
            "{bad}: {e}"
        );
    }
    // So is a --goal-negatives share outside [0, 1).
    for bad in [1.0, -0.5, f64::INFINITY] {
        let mut o = options(&a, &tmp.path().join("bad-negatives"), 1);
        o.goal_negatives = bad;
        let e = format!("{:#}", il::train(&o, false).unwrap_err());
        assert!(
            e.contains("--goal-negatives") && e.contains("below 1"),
            "{bad}: {e}"
        );
    }
    // A run with goal negatives: the log counts them, and validation measures the
    // visibility head under the windows' own goals and under other tasks' goals.
    let neg = tmp.path().join("negatives");
    let mut o = options(&a, &neg, 20);
    o.goal_negatives = 0.5;
    o.val_every = 20;
    il::train(&o, false).unwrap();
    let h = history(&neg);
    let n: f64 = h.iter().map(|m| m.negatives).sum();
    // 20 steps of 4 windows, each a negative with probability 0.5 (given another task).
    assert!(n > 10.0 && n < 60.0, "negatives logged: {n}");
    let val: Vec<Metrics> = train::il::plot::read_history(&neg.join("val.jsonl"));
    let v = val.last().expect("a validation line");
    assert!(
        v.vis_p > 0.0 && v.vis_p < 1.0 && v.vis_frames > 0.0,
        "{v:?}"
    );
    // This set's validation windows are all task 0's (ids 0–9, every 20th held out), so no
    // window has another task's goal to be shown: the measure says it measured nothing.
    assert_eq!((v.neg_frames, v.neg_vis_p), (0.0, 0.0), "{v:?}");
}

#[test]
fn streamed_shards_read_the_same_frames_and_a_truncated_one_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("demos");
    demos(&dir);
    let set = DemoSet::open(&dir).unwrap();
    let fr = 64 * 64 * 3;
    for i in 0..set.manifest.shards.len() {
        let full = set.shard(i).unwrap();
        let (lazy, frames) = set.shard_streamed(i).unwrap();
        assert!(lazy.frames.is_empty(), "a streamed shard holds no frames");
        assert_eq!(lazy.label_camera, full.label_camera);
        assert_eq!(lazy.segments, full.segments);
        assert_eq!(lazy.goal_masks, full.goal_masks);
        assert_eq!(frames.len(), full.len());
        // Every frame, read in uneven pieces.
        let mut got = vec![0u8; full.len() * fr];
        let mut t = 0;
        while t < full.len() {
            let n = (t % 7 + 1).min(full.len() - t);
            frames.read(t, &mut got[t * fr..(t + n) * fr]).unwrap();
            t += n;
        }
        assert!(got == full.frames, "shard {i}: streamed frames differ");
        // Past the end: an error, not a short read.
        let e = frames
            .read(full.len() - 1, &mut vec![0u8; 2 * fr])
            .unwrap_err();
        assert!(e.to_string().contains("of a shard of"), "{e}");
    }
    // A shard cut short names its file.
    let f = dir.join(&set.manifest.shards[0].file);
    let len = std::fs::metadata(&f).unwrap().len();
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..(len / 2) as usize]).unwrap();
    let e = set.shard_streamed(0).unwrap_err().to_string();
    assert!(
        e.contains(&set.manifest.shards[0].file) && e.contains("truncated"),
        "{e}"
    );
    let e = format!("{:#}", il::data::Demos::load(&dir).err().unwrap());
    assert!(e.contains("truncated"), "{e}");
}

/// `--patch-weight`: the training-only patch head learns where the target is, better than
/// the best fixed patch; it is saved beside the checkpoint, which keeps exactly the model's
/// keys (so `export` reads it unchanged), and `--resume` restores it.
#[test]
fn patch_head_learns_where_the_target_is_and_stays_out_of_the_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("demos");
    demos(&data);
    tch::set_num_threads(2);

    // The best constant guess: the patch that holds the target on most visible frames.
    let set = DemoSet::open(&data).unwrap();
    let mut aux = Vec::new();
    for i in 0..set.manifest.shards.len() {
        aux.extend(set.shard(i).unwrap().aux);
    }
    let n = aux.len() as i64 / 7;
    let targets = il::patch_targets(&Tensor::from_slice(&aux).view([n, 7]), 4);
    let visible = targets.sum_dim_intlist(-1, false, Kind::Float).gt(0.0);
    let seen = visible.sum(Kind::Float).double_value(&[]);
    assert!(seen > 100.0, "the target is visible on {seen} frames");
    let best_fixed = targets
        .sum_dim_intlist(0, false, Kind::Float)
        .max()
        .double_value(&[])
        / seen;

    let opts = |out: &Path, steps: u64| IlOptions {
        patch_weight: 0.05,
        ..options(&data, out, steps)
    };
    let run = tmp.path().join("run");
    il::train(&opts(&run, 200), false).unwrap();
    let h = history(&run);
    let mean =
        |m: &[Metrics], f: fn(&Metrics) -> f64| m.iter().map(f).sum::<f64>() / m.len() as f64;
    let (first, last) = (
        mean(&h[..3], |m| m.patch),
        mean(&h[h.len() - 3..], |m| m.patch),
    );
    assert!(last < 0.6 * first, "patch loss {first:.3} → {last:.3}");
    let hit = mean(&h[h.len() - 5..], |m| m.patch_hit);
    eprintln!("patch loss {first:.3} → {last:.3}, hit {hit:.3}, best fixed patch {best_fixed:.3}");
    assert!(
        hit > best_fixed + 0.1,
        "patch hit {hit:.3} against the best fixed patch's {best_fixed:.3}"
    );

    // The checkpoint loads strictly into a fresh model (no extra keys); the head is apart.
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let mut vs = nn::VarStore::new(Device::Cpu);
    let _m = Rocket2::new(&vs, &cfg);
    checkpoint::load_into(
        &mut vs,
        &checkpoint::StateDict::read(run.join("checkpoint.safetensors")).unwrap(),
    )
    .unwrap();
    let head: Vec<String> = weights(&run.join(il::PATCH_HEAD_FILE))
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    assert_eq!(head, ["aux_patch_head.bias", "aux_patch_head.weight"]);

    // --resume with the head: 10 then 20 equals 20 straight, model and head alike.
    let straight = tmp.path().join("straight");
    il::train(&opts(&straight, 20), false).unwrap();
    let resumed = tmp.path().join("resumed");
    il::train(&opts(&resumed, 10), false).unwrap();
    il::train(&opts(&resumed, 20), true).unwrap();
    for f in ["checkpoint.safetensors", il::PATCH_HEAD_FILE] {
        let (ws, wr) = (weights(&straight.join(f)), weights(&resumed.join(f)));
        assert_eq!(ws.len(), wr.len());
        for ((n1, t1), (n2, t2)) in ws.iter().zip(&wr) {
            assert_eq!(n1, n2);
            let d = (t1 - t2).abs().max().double_value(&[]);
            assert!(d < 1e-5, "{f} {n1}: resumed differs from straight by {d}");
        }
    }
    // --stage perception trains the perception path alone: the view ViT moves, the
    // recurrent stack and the policy heads stay at their (seeded) initialisation; the loss
    // falls; `il --init` from it takes the patch head along.
    let perc = |out: &Path, steps: u64, lr: f64| IlOptions {
        stage: il::Stage::Perception,
        lr,
        ..opts(out, steps)
    };
    let p = tmp.path().join("perception");
    il::train(&perc(&p, 60, 1e-3), false).unwrap();
    let h = history(&p);
    let (first, last) = (
        mean(&h[..2], |m| m.patch),
        mean(&h[h.len() - 2..], |m| m.patch),
    );
    assert!(
        last < 0.7 * first,
        "perception patch loss {first:.3} → {last:.3}"
    );
    assert!(h.iter().all(|m| m.bc == 0.0));
    let p0 = tmp.path().join("perception0");
    il::train(&perc(&p0, 1, 1e-12), false).unwrap();
    let moved = |prefix: &str| max_change(&p, &p0, prefix);
    assert!(moved("view_backbone.") > 1e-3, "the view ViT did not train");
    assert!(
        moved("view_resampler.") > 1e-3,
        "the resampler did not train"
    );
    for still in ["recurrent.", "pi_head.", "lastlayer.", "aux_vis_head."] {
        assert_eq!(moved(still), 0.0, "{still} moved in the perception stage");
    }
    let tuned = tmp.path().join("tuned");
    il::train(
        &IlOptions {
            init: Some(p.clone()),
            lr: 1e-12,
            warmup: 1,
            ..opts(&tuned, 1)
        },
        false,
    )
    .unwrap();
    for ((n, a), (_, b)) in weights(&p.join(il::PATCH_HEAD_FILE))
        .iter()
        .zip(&weights(&tuned.join(il::PATCH_HEAD_FILE)))
    {
        let d = (a - b).abs().max().double_value(&[]);
        assert!(
            d < 1e-6,
            "--init did not carry the patch head: {n} moved {d}"
        );
    }

    // Resuming with the head asked for but its file gone names the file.
    std::fs::remove_file(resumed.join(il::PATCH_HEAD_FILE)).unwrap();
    let e = format!("{:#}", il::train(&opts(&resumed, 30), true).unwrap_err());
    assert!(e.contains(il::PATCH_HEAD_FILE), "{e}");
}

/// `--scene-weight`: the scene labels are every object of the frame, the training-only scene
/// head learns them (in the perception stage on the view ViT alone, and beside imitation),
/// stays out of the checkpoint, and a set without labels is refused by name.
#[test]
fn scene_head_learns_the_frames_classes_and_needs_labelled_data() {
    use rocket_tasks::demo::{SCENE_CLASSES, SCENE_OBJECTS};
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("demos");
    demos(&data);
    tch::set_num_threads(2);

    // The labels: 8×8 cells of 64-px frames; the target shows in its own frames' labels.
    let set = DemoSet::open(&data).unwrap();
    let (mut frames, mut labelled, mut with_object) = (0usize, 0usize, 0usize);
    for i in 0..set.manifest.shards.len() {
        let sh = set.shard(i).unwrap();
        for (f, cells) in sh.scene.chunks_exact(64).enumerate() {
            frames += 1;
            let all = cells.iter().fold(0u64, |a, &c| a | c);
            assert_eq!(all >> SCENE_CLASSES, 0, "a class past {SCENE_CLASSES}");
            labelled += usize::from(all != 0);
            // A frame that shows the target shows one of the task-object classes.
            if sh.aux[f * 7] > 0.5 {
                assert!(
                    all & SCENE_OBJECTS != 0,
                    "frame {f} shows the target but no object class"
                );
                with_object += 1;
            }
        }
    }
    assert!(
        labelled * 10 >= frames * 9,
        "{labelled} of {frames} frames have labels"
    );
    assert!(with_object > 100, "{with_object} frames show the target");

    let mean =
        |m: &[Metrics], f: fn(&Metrics) -> f64| m.iter().map(f).sum::<f64>() / m.len() as f64;
    // The perception stage with the scene loss alone trains the view ViT and nothing else.
    let perc = |out: &Path, steps: u64, lr: f64| IlOptions {
        stage: il::Stage::Perception,
        scene_weight: 0.05,
        lr,
        ..options(&data, out, steps)
    };
    let p = tmp.path().join("perception");
    il::train(&perc(&p, 150, 2e-3), false).unwrap();
    let h = history(&p);
    let (first, last) = (
        mean(&h[..2], |m| m.scene),
        mean(&h[h.len() - 2..], |m| m.scene),
    );
    let f1 = mean(&h[h.len() - 3..], |m| m.scene_f1);
    eprintln!("scene loss {first:.2} → {last:.2}, object F1 {f1:.3}");
    assert!(last < 0.5 * first, "scene loss {first:.3} → {last:.3}");
    assert!(f1 > 0.2, "object-class F1 {f1:.3}");
    assert!(h.iter().all(|m| m.bc == 0.0 && m.patch == 0.0));
    let p0 = tmp.path().join("perception0");
    il::train(&perc(&p0, 1, 1e-12), false).unwrap();
    let moved = |prefix: &str| max_change(&p, &p0, prefix);
    assert!(moved("view_backbone.") > 1e-3, "the view ViT did not train");
    for still in [
        "view_resampler.",
        "mask_backbone.",
        "recurrent.",
        "pi_head.",
    ] {
        assert_eq!(
            moved(still),
            0.0,
            "{still} moved in the scene-only perception stage"
        );
    }
    let head: Vec<String> = weights(&p.join(il::PATCH_HEAD_FILE))
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    assert_eq!(head, ["aux_scene_head.bias", "aux_scene_head.weight"]);

    // Imitation from it with the scene loss beside BC: the head comes along, both train, and
    // the checkpoint loads strictly into a fresh model.
    let run = tmp.path().join("policy");
    il::train(
        &IlOptions {
            init: Some(p.clone()),
            scene_weight: 0.05,
            ..options(&data, &run, 60)
        },
        false,
    )
    .unwrap();
    let h = history(&run);
    assert!(h.iter().all(|m| m.scene > 0.0 && m.bc > 0.0));
    let start = mean(&h[..1], |m| m.scene);
    assert!(
        start < first,
        "--init carried the scene head: {start:.3} against a fresh {first:.3}"
    );
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let mut vs = nn::VarStore::new(Device::Cpu);
    let _m = Rocket2::new(&vs, &cfg);
    checkpoint::load_into(
        &mut vs,
        &checkpoint::StateDict::read(run.join("checkpoint.safetensors")).unwrap(),
    )
    .unwrap();

    // A set recorded without scene labels is refused, by name.
    let bare = tmp.path().join("bare");
    demos_with(&bare, false);
    let e = format!(
        "{:#}",
        il::train(
            &IlOptions {
                scene_weight: 0.05,
                ..options(&bare, &tmp.path().join("refused"), 5)
            },
            false
        )
        .unwrap_err()
    );
    assert!(e.contains("bare") && e.contains("scene"), "{e}");
}
