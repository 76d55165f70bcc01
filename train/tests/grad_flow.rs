//! A freshly built model must be trainable end to end: the behaviour-cloning loss sends a
//! gradient into every parameter on the path from the camera frame and the goal to the
//! action heads. (It once did not: the visual path started at zero, so no gradient reached
//! it and imitation learned only the label priors.)

use export::model_config::ModelConfig;
use tch::{nn, Device, Kind, Tensor};
use train::model::{PolicyInput, PolicyState, Rocket2};

/// Parameters that get no BC gradient at initialisation, and why.
fn exempt(name: &str) -> bool {
    // Unused without prev-action dropout (kept for the state dict).
    name == "dropout_embedding"
        // The value and aux heads are not in the BC loss.
        || name.starts_with("value_head.")
        || name.starts_with("aux_vis_head.")
        // The relative-position basis `b_nd` starts at zero, as in the reference, so
        // `r_layer` (its coefficients) gets a gradient only once `b_nd` has moved.
        || name.contains(".r_layer.")
}

#[test]
fn bc_loss_reaches_every_parameter_of_a_fresh_model() {
    tch::manual_seed(3);
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let (b, t) = (2i64, 4i64);
    let s = cfg.image_size() as i64;
    let image = Tensor::randint(256, [b, t, s, s, 3], (Kind::Uint8, Device::Cpu));
    let goal = Tensor::randint(256, [b, s, s, 3], (Kind::Uint8, Device::Cpu));
    let mask = Tensor::zeros([b, s, s], (Kind::Uint8, Device::Cpu));
    let _ = mask.narrow(1, 16, 16).narrow(2, 16, 16).fill_(1);
    let obj_id = Tensor::from_slice(&[3i64, 3, 3, 3, 5, 5, 5, 5]).view([b, t]);
    let prev_buttons = Tensor::zeros([b, t, 19], (Kind::Int64, Device::Cpu));
    let prev_camera = Tensor::zeros([b, t, 2], (Kind::Float, Device::Cpu));
    let cross = model.encode_goal(&goal, &mask);
    let mut state = PolicyState::initial(&cfg, b as usize, Device::Cpu);
    let out = model.forward(
        &PolicyInput {
            image: &image,
            obj_id: &obj_id,
            prev_buttons: &prev_buttons,
            prev_camera: &prev_camera,
        },
        &cross,
        &mut state,
    );
    let lb = Tensor::randint(8641, [b, t, 1], (Kind::Int64, Device::Cpu));
    let lc = Tensor::randint(121, [b, t, 1], (Kind::Int64, Device::Cpu));
    let loss = -(out.buttons_logp.gather(-1, &lb, false).sum(Kind::Float)
        + out.camera_logp.gather(-1, &lc, false).sum(Kind::Float));
    loss.backward();

    let mut dead = Vec::new();
    let mut checked = 0;
    for (name, p) in vs.variables() {
        if !p.requires_grad() || exempt(&name) {
            continue;
        }
        let g = p.grad();
        let norm = if g.defined() {
            g.norm().double_value(&[])
        } else {
            0.0
        };
        checked += 1;
        if norm.is_nan() || norm <= 1e-10 {
            dead.push(format!("{name} (|grad| = {norm:e})"));
        }
    }
    assert!(checked > 50, "only {checked} parameters checked");
    assert!(
        dead.is_empty(),
        "no BC gradient reaches {} parameter(s): {}",
        dead.len(),
        dead.join(", ")
    );
}

/// The policy's action distribution depends on what the camera sees, at initialisation:
/// two different frames (same goal, same interaction id) give different log-probabilities,
/// by more than numerical noise.
#[test]
fn a_fresh_policy_depends_on_the_frame() {
    tch::manual_seed(4);
    let cfg = ModelConfig::preset("rocket2-tiny").unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let model = Rocket2::new(&vs, &cfg);
    let s = cfg.image_size() as i64;
    let goal = Tensor::randint(256, [1, s, s, 3], (Kind::Uint8, Device::Cpu));
    let mask = Tensor::ones([1, s, s], (Kind::Uint8, Device::Cpu));
    let cross = model.encode_goal(&goal, &mask);
    let run = |img: &Tensor| {
        let _g = tch::no_grad_guard();
        let mut st = PolicyState::initial(&cfg, 1, Device::Cpu);
        model
            .forward(
                &PolicyInput {
                    image: img,
                    obj_id: &Tensor::from_slice(&[2i64]).view([1, 1]),
                    prev_buttons: &Tensor::zeros([1, 1, 19], (Kind::Int64, Device::Cpu)),
                    prev_camera: &Tensor::zeros([1, 1, 2], (Kind::Float, Device::Cpu)),
                },
                &cross,
                &mut st,
            )
            .buttons_logp
    };
    let a = run(&Tensor::zeros([1, 1, s, s, 3], (Kind::Uint8, Device::Cpu)));
    let b = run(&Tensor::full(
        [1, 1, s, s, 3],
        255,
        (Kind::Uint8, Device::Cpu),
    ));
    let diff = (a - b).abs().max().double_value(&[]);
    assert!(
        diff > 1e-3,
        "black and white frames differ by only {diff:e} in log-prob"
    );
}
