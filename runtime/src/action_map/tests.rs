use super::*;
// The map's plans run on the car through the edge loop's executor.
use crate::edge::execute;

fn map(text: &str) -> ActionMap {
    ActionMap::from_toml_str(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> String {
    match ActionMap::from_toml_str(text, Path::new("configs/action_maps/broken.toml")) {
        Ok(m) => panic!("accepted: {m:?}"),
        Err(e) => e.to_string(),
    }
}

fn car() -> CarActionMap {
    ActionMap::robot_car_default()
}

fn no_pitch() -> CarActionMap {
    map(ROBOT_CAR_NO_PITCH_TOML).into_car().unwrap()
}

fn dmlab() -> DmlabActionMap {
    map(DMLAB_TOML).into_dmlab().unwrap()
}

fn unreal() -> UnrealActionMap {
    map(UNREAL_TOML).into_unreal().unwrap()
}

fn with(f: impl FnOnce(&mut EnvAction)) -> EnvAction {
    let mut a = EnvAction::noop();
    f(&mut a);
    a
}

fn camera(pitch: f32, yaw: f32) -> EnvAction {
    with(|a| a.camera = [pitch, yaw])
}

fn cmds(m: &CarActionMap, a: &EnvAction) -> Vec<CarCommand> {
    m.car_commands(a, 0.0).as_slice().to_vec()
}

/// A car map header with the given extra top-level lines and actions.
fn car_map(top: &str, actions: &str) -> String {
    format!(
        "target = \"robot_car\"\ncomposite = \"sequential\"\ncamera_deadband_deg = 0.5\n\
         {top}\n[actions]\n{actions}\n"
    )
}

const FORWARD_01: &str =
    "forward = { to = \"translate\", direction = \"forward\", distance_m = 0.1 }";

#[test]
fn shipped_maps_load_with_their_targets() {
    assert_eq!(map(ROBOT_CAR_TOML).target(), Target::RobotCar);
    assert_eq!(map(ROBOT_CAR_NO_PITCH_TOML).target(), Target::RobotCar);
    assert_eq!(map(DMLAB_TOML).target(), Target::Dmlab);
    assert_eq!(map(UNREAL_TOML).target(), Target::Unreal);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/action_maps");
    let from_disk = ActionMap::from_file(dir.join("robot_car.toml"))
        .unwrap()
        .into_car()
        .unwrap();
    assert_eq!(from_disk.steps, car().steps);
    assert!(from_disk.origin().ends_with("robot_car.toml"));
}

#[test]
fn shipped_car_map_is_the_papers_protocol() {
    let m = car();
    let names: Vec<&str> = m.order().map(MinecraftAction::name).collect();
    assert_eq!(
        names,
        ["yaw", "pitch", "forward", "back", "left", "right", "attack"]
    );
    assert!(!m.pitch_masked());
    assert!(!m.combine_translations());
    assert_eq!(m.camera_deadband_deg(), 0.5);
}

// --- the table's "Robot Car" column, row by row ---

#[test]
fn car_forward_is_a_tenth_of_a_metre_forward() {
    let plan = cmds(&car(), &with(|a| a.forward = true));
    assert_eq!(
        plan,
        [CarCommand::Translate {
            dx_m: 0.1,
            dy_m: 0.0
        }]
    );
}

#[test]
fn car_back_is_a_tenth_of_a_metre_backward() {
    let plan = cmds(&car(), &with(|a| a.back = true));
    assert_eq!(
        plan,
        [CarCommand::Translate {
            dx_m: -0.1,
            dy_m: 0.0
        }]
    );
}

#[test]
fn car_left_is_plus_y() {
    let plan = cmds(&car(), &with(|a| a.left = true));
    assert_eq!(
        plan,
        [CarCommand::Translate {
            dx_m: 0.0,
            dy_m: 0.1
        }]
    );
}

#[test]
fn car_right_is_minus_y() {
    let plan = cmds(&car(), &with(|a| a.right = true));
    assert_eq!(
        plan,
        [CarCommand::Translate {
            dx_m: 0.0,
            dy_m: -0.1
        }]
    );
}

#[test]
fn car_attack_triggers_the_beeper() {
    let plan = cmds(&car(), &with(|a| a.attack = true));
    assert_eq!(
        plan,
        [CarCommand::Beep {
            freq_hz: 880,
            duration_ms: 200
        }]
    );
}

#[test]
fn car_yaw_right_is_a_clockwise_rotate() {
    assert_eq!(
        cmds(&car(), &camera(0.0, 10.0)),
        [CarCommand::Rotate { deg: -10.0 }]
    );
    let left = cmds(&car(), &camera(0.0, -3.215_369));
    assert_eq!(
        left,
        [CarCommand::Rotate {
            deg: f64::from(3.215_369f32)
        }]
    );
}

#[test]
fn car_pitch_down_lowers_the_camera_from_where_it_is() {
    let m = car();
    assert_eq!(
        m.car_commands(&camera(10.0, 0.0), 0.0).as_slice(),
        [CarCommand::CameraPitch { abs_deg: -10.0 }]
    );
    // Looking up 5 degrees from a camera already 12 degrees up: 17 up.
    assert_eq!(
        m.car_commands(&camera(-5.0, 0.0), 12.0).as_slice(),
        [CarCommand::CameraPitch { abs_deg: 17.0 }]
    );
    // No known present pitch, no absolute target.
    assert!(m.car_commands(&camera(5.0, 0.0), f64::NAN).is_empty());
}

#[test]
fn car_masked_actions_give_nothing() {
    let m = car();
    let masked: [fn(&mut EnvAction); 7] = [
        |a| a.jump = true,
        |a| a.use_ = true,
        |a| a.sneak = true,
        |a| a.sprint = true,
        |a| a.drop = true,
        |a| a.inventory = true,
        |a| a.hotbar = [true; 9],
    ];
    for f in masked {
        let a = with(f);
        assert!(m.car_commands(&a, 0.0).is_empty(), "{a:?}");
    }
    assert!(m.car_commands(&EnvAction::noop(), 0.0).is_empty());
}

#[test]
fn car_composite_is_sequential_in_the_maps_order() {
    let a = with(|a| {
        a.attack = true;
        a.left = true;
        a.forward = true;
        a.jump = true;
        a.camera = [-1.609_498_6, 5.809_483];
    });
    let plan = car().car_commands(&a, 3.0);
    assert_eq!(
        plan.as_slice(),
        [
            CarCommand::Rotate {
                deg: -f64::from(5.809_483f32)
            },
            CarCommand::CameraPitch {
                abs_deg: 3.0 + f64::from(1.609_498_6f32)
            },
            CarCommand::Translate {
                dx_m: 0.1,
                dy_m: 0.0
            },
            CarCommand::Translate {
                dx_m: 0.0,
                dy_m: 0.1
            },
            CarCommand::Beep {
                freq_hz: 880,
                duration_ms: 200
            },
        ]
    );
}

#[test]
fn car_order_key_decides_the_order() {
    let text = car_map(
        "order = [\"attack\", \"forward\", \"yaw\"]",
        &format!(
            "{FORWARD_01}\nattack = {{ to = \"beep\", freq_hz = 440, duration_ms = 50 }}\n\
             yaw = {{ to = \"rotate\", scale = 2.0 }}"
        ),
    );
    let m = map(&text).into_car().unwrap();
    let a = with(|a| {
        a.forward = true;
        a.attack = true;
        a.camera = [0.0, -1.0];
    });
    assert_eq!(
        cmds(&m, &a),
        [
            CarCommand::Beep {
                freq_hz: 440,
                duration_ms: 50
            },
            CarCommand::Translate {
                dx_m: 0.1,
                dy_m: 0.0
            },
            CarCommand::Rotate { deg: 2.0 },
        ]
    );
}

#[test]
fn camera_deadband_ignores_small_moves() {
    let m = car();
    assert!(cmds(&m, &camera(0.4, -0.49)).is_empty());
    assert_eq!(
        cmds(&m, &camera(0.0, 0.5)),
        [CarCommand::Rotate { deg: -0.5 }]
    );
    // The smallest VPT bin passes a 0.5 deadband and not a 1.0 one.
    assert_eq!(cmds(&m, &camera(0.0, 0.615_394_3)).len(), 1);
    let wide =
        map(&ROBOT_CAR_TOML.replace("camera_deadband_deg = 0.5", "camera_deadband_deg = 1.0"))
            .into_car()
            .unwrap();
    assert!(cmds(&wide, &camera(-0.615_394_3, 0.615_394_3)).is_empty());
    assert_eq!(cmds(&wide, &camera(0.0, 1.609_498_6)).len(), 1);
    // Not finite: nothing rather than a NaN command.
    assert!(cmds(&m, &camera(f32::NAN, f32::INFINITY)).is_empty());
}

#[test]
fn conflicting_keys_cancel() {
    let m = car();
    assert!(cmds(
        &m,
        &with(|a| {
            a.forward = true;
            a.back = true;
        })
    )
    .is_empty());
    assert!(cmds(
        &m,
        &with(|a| {
            a.left = true;
            a.right = true;
        })
    )
    .is_empty());
    let only_left = with(|a| {
        a.forward = true;
        a.back = true;
        a.left = true;
    });
    assert_eq!(
        cmds(&m, &only_left),
        [CarCommand::Translate {
            dx_m: 0.0,
            dy_m: 0.1
        }]
    );
    // The same rule for the simultaneous targets.
    let all = with(|a| {
        a.forward = true;
        a.back = true;
        a.left = true;
        a.right = true;
    });
    assert_eq!(dmlab().dmlab_action(&all), [0; 7]);
    assert_eq!(unreal().unreal_action(&all), UnrealAction::default());
}

#[test]
fn combined_translations_make_one_diagonal_at_the_first_translations_place() {
    let text = ROBOT_CAR_TOML.replace(
        "combine_translations = false",
        "combine_translations = true",
    );
    let m = map(&text).into_car().unwrap();
    let a = with(|a| {
        a.forward = true;
        a.right = true;
        a.attack = true;
        a.camera = [0.0, 2.0];
    });
    assert_eq!(
        cmds(&m, &a),
        [
            CarCommand::Rotate { deg: -2.0 },
            CarCommand::Translate {
                dx_m: 0.1,
                dy_m: -0.1
            },
            CarCommand::Beep {
                freq_hz: 880,
                duration_ms: 200
            },
        ]
    );
    let cancelled = with(|a| {
        a.forward = true;
        a.back = true;
    });
    assert!(cmds(&m, &cancelled).is_empty());
}

#[test]
fn no_pitch_map_masks_pitch_only() {
    let m = no_pitch();
    assert!(m.pitch_masked());
    assert!(m.car_commands(&camera(10.0, 0.0), 0.0).is_empty());
    let a = with(|a| {
        a.forward = true;
        a.camera = [10.0, 10.0];
    });
    assert_eq!(
        cmds(&m, &a),
        [
            CarCommand::Rotate { deg: -10.0 },
            CarCommand::Translate {
                dx_m: 0.1,
                dy_m: 0.0
            },
        ]
    );
    assert!(!m.order().any(|a| a == MinecraftAction::Pitch));
    // A masked pitch entry is still checked.
    let e = err(&ROBOT_CAR_NO_PITCH_TOML.replace("to = \"camera_pitch\"", "to = \"rotate\""));
    assert!(e.contains("key `actions.pitch.to` is \"rotate\""), "{e}");
    // Everything but pitch equals the shipped map.
    let full = car();
    let mut no_pitch_steps = full.steps.clone();
    no_pitch_steps.retain(|s| !matches!(s, CarStep::CameraPitch { .. }));
    assert_eq!(m.steps, no_pitch_steps);
}

#[test]
fn car_plan_holds_the_worst_case_of_the_shipped_map() {
    let every_key = with(|a| {
        a.forward = true;
        a.left = true;
        a.attack = true;
        a.jump = true;
        a.sneak = true;
        a.use_ = true;
        a.camera = [10.0, -10.0];
    });
    assert_eq!(car().car_commands(&every_key, 0.0).len(), 5);
    assert_eq!(car().max_commands(), 5);
}

// --- the table's "DeepMind Lab" column ---

#[test]
fn dmlab_rows() {
    /// Press some keys, expect this DMLab action.
    type Row = (fn(&mut EnvAction), [i32; 7]);
    let m = dmlab();
    let rows: [Row; 8] = [
        (|a| a.forward = true, [0, 0, 0, 1, 0, 0, 0]),
        (|a| a.back = true, [0, 0, 0, -1, 0, 0, 0]),
        (|a| a.left = true, [0, 0, -1, 0, 0, 0, 0]),
        (|a| a.right = true, [0, 0, 1, 0, 0, 0, 0]),
        (|a| a.attack = true, [0, 0, 0, 0, 1, 0, 0]),
        (|a| a.sneak = true, [0, 0, 0, 0, 0, 0, 1]),
        (|a| a.jump = true, [0; 7]),
        (|a| a.use_ = true, [0; 7]),
    ];
    for (f, want) in rows {
        let a = with(f);
        assert_eq!(m.dmlab_action(&a), want, "{a:?}");
    }
    // yaw = x -> a[0] = round(4.75 x); pitch = x -> a[1] = round(2.78 x), no sign flip.
    assert_eq!(m.dmlab_action(&camera(0.0, 10.0)), [48, 0, 0, 0, 0, 0, 0]); // 47.5
    assert_eq!(
        m.dmlab_action(&camera(0.0, -1.609_498_6)),
        [-8, 0, 0, 0, 0, 0, 0]
    ); // -7.645
    assert_eq!(m.dmlab_action(&camera(10.0, 0.0)), [0, 28, 0, 0, 0, 0, 0]); // 27.8
    assert_eq!(
        m.dmlab_action(&camera(-5.809_483, 0.0)),
        [0, -16, 0, 0, 0, 0, 0]
    ); // -16.15
    assert_eq!(m.dmlab_action(&camera(0.3, -0.3)), [0; 7]); // deadband
    assert_eq!(m.dmlab_action(&EnvAction::noop()), [0; 7]);
}

#[test]
fn dmlab_composite_is_simultaneous_and_clamped() {
    let a = with(|a| {
        a.forward = true;
        a.right = true;
        a.attack = true;
        a.sneak = true;
        a.camera = [-3.215_369, 0.615_394_3];
    });
    assert_eq!(dmlab().dmlab_action(&a), [3, -9, 1, 1, 1, 0, 1]);
    // Two keys on one entry add, then clamp to its range.
    let text = "target = \"dmlab\"\ncomposite = \"simultaneous\"\ncamera_deadband_deg = 0\n\
                [actions]\nforward = { to = \"axis\", index = 3, value = 1 }\n\
                jump = { to = \"axis\", index = 3, value = 1 }\n\
                yaw = { to = \"axis\", index = 0, scale = 100.0 }\n";
    let m = map(text).into_dmlab().unwrap();
    let both = with(|a| {
        a.forward = true;
        a.jump = true;
        a.camera = [0.0, -10.0];
    });
    assert_eq!(m.dmlab_action(&both), [-512, 0, 0, 1, 0, 0, 0]);
}

// --- the table's "Unreal" column ---

#[test]
fn unreal_rows() {
    let m = unreal();
    let act = |f: fn(&mut EnvAction)| m.unreal_action(&with(f));
    let none = UnrealAction::default();
    assert_eq!(
        act(|a| a.forward = true),
        UnrealAction {
            velocity: 100.0,
            ..none
        }
    );
    assert_eq!(
        act(|a| a.right = true),
        UnrealAction {
            velocity: -100.0,
            ..none
        }
    );
    assert_eq!(act(|a| a.back = true), none);
    assert_eq!(act(|a| a.left = true), none);
    assert_eq!(act(|a| a.use_ = true), none);
    assert_eq!(act(|a| a.jump = true), none);
    assert_eq!(act(|a| a.sneak = true), none);
    assert_eq!(
        act(|a| a.attack = true),
        UnrealAction { pick: true, ..none }
    );
    assert_eq!(
        m.unreal_action(&camera(-1.5, 3.0)),
        UnrealAction {
            angular: 3.0,
            viewport: -1.5,
            ..none
        }
    );
    // The same time: forward and right both drive velocity and add up.
    let both = with(|a| {
        a.forward = true;
        a.right = true;
        a.attack = true;
    });
    assert_eq!(
        m.unreal_action(&both),
        UnrealAction {
            velocity: 0.0,
            pick: true,
            ..none
        }
    );
}

// --- refused maps ---

#[test]
fn unknown_action_is_named_with_the_file_and_the_choices() {
    let text = car_map(
        "order = [\"fly\"]",
        "fly = { to = \"translate\", direction = \"forward\", distance_m = 0.1 }",
    );
    let e = err(&text);
    assert!(
        e.starts_with(
            "unknown Minecraft action `fly` (key `actions.fly`) in \
             configs/action_maps/broken.toml, expected one of forward, back, left, right,"
        ),
        "{e}"
    );
    assert!(e.contains("\"hotbar.1\"") || e.contains("hotbar.1"), "{e}");
    // As a table header too, and even when the body is bad.
    let e = err(&car_map("order = []", "[actions.fly]\nto = \"soar\""));
    assert!(e.contains("unknown Minecraft action `fly`"), "{e}");
    // In `order`.
    let e = err(&car_map("order = [\"forward\", \"walk\"]", FORWARD_01));
    assert!(
        e.contains("unknown Minecraft action `walk` (key `order[1]`)"),
        "{e}"
    );
}

#[test]
fn negative_distance_names_the_key() {
    let text = ROBOT_CAR_TOML.replace(
        "direction = \"backward\", distance_m = 0.1",
        "direction = \"backward\", distance_m = -0.1",
    );
    let e = err(&text);
    assert_eq!(
        e,
        "action map configs/action_maps/broken.toml: key `actions.back.distance_m` is -0.1, \
         expected a finite distance in metres > 0 (`direction` gives the sense)"
    );
}

#[test]
fn bad_values_name_the_key() {
    let cases: [(String, &str); 12] = [
        (
            ROBOT_CAR_TOML.replace("to = \"rotate\"", "to = \"translate\""),
            "key `actions.yaw.to` is \"translate\", expected rotate or masked",
        ),
        (
            ROBOT_CAR_TOML.replace("to = \"beep\"", "to = \"pick\""),
            "key `actions.attack.to` is \"pick\", expected translate, beep or masked \
             (for `attack` in a robot_car map)",
        ),
        (
            ROBOT_CAR_TOML.replace("rotate\", scale = 1.0", "rotate\", scale = -1.0"),
            "key `actions.yaw.scale` is -1, expected a finite number > 0",
        ),
        (
            ROBOT_CAR_TOML.replace("freq_hz = 880", "freq_hz = 5"),
            "key `actions.attack.freq_hz` is 5, expected an integer in 20..=20000",
        ),
        (
            ROBOT_CAR_TOML.replace(", duration_ms = 200", ""),
            "key `actions.attack.duration_ms` is missing, expected present",
        ),
        (
            ROBOT_CAR_TOML.replace("distance_m = 0.1 }", "distance_m = 0.1, scale = 2.0 }"),
            "key `actions.forward.scale` is present, expected absent: \
             `to = \"translate\"` takes direction, distance_m",
        ),
        (
            ROBOT_CAR_TOML.replace("camera_deadband_deg = 0.5", "camera_deadband_deg = -1.0"),
            "key `camera_deadband_deg` is -1, expected a finite number of degrees >= 0",
        ),
        (
            ROBOT_CAR_TOML.replace("\"sequential\"", "\"simultaneous\""),
            "key `composite` is \"simultaneous\", expected \"sequential\" for a robot_car map",
        ),
        (
            ROBOT_CAR_TOML.replace("\"left\", \"right\", ", ""),
            "key `order` is missing `left`, expected every mapped action",
        ),
        (
            ROBOT_CAR_TOML.replace("\"yaw\", \"pitch\"", "\"yaw\", \"yaw\""),
            "key `order[1]` is a second `yaw`, expected each action once",
        ),
        (
            DMLAB_TOML.replace("index = 4, value = 1", "index = 4, value = -1"),
            "key `actions.attack.value` is -1, expected a nonzero integer in 0..=1 \
             (the range of FIRE)",
        ),
        (
            DMLAB_TOML.replace("index = 1, scale = 2.78", "index = 3, scale = 2.78"),
            "key `actions.pitch.index` is 3, expected an integer in 0..=1",
        ),
    ];
    for (text, want) in cases {
        let e = err(&text);
        assert!(
            e.starts_with("action map configs/action_maps/broken.toml: ") && e.contains(want),
            "want {want:?}\n got {e:?}"
        );
    }
}

#[test]
fn unknown_keys_and_kinds_are_parse_errors() {
    let e = err(&ROBOT_CAR_TOML.replace("pitch_masked = false", "pitch_mask = false"));
    assert!(
        e.starts_with("parsing action map configs/action_maps/broken.toml:")
            && e.contains("unknown field `pitch_mask`"),
        "{e}"
    );
    let e = err(&ROBOT_CAR_TOML.replace("to = \"masked\"", "to = \"ignored\""));
    assert!(e.contains("unknown variant `ignored`"), "{e}");
    let e = err(&ROBOT_CAR_TOML.replace("distance_m = 0.1 }", "distance = 0.1 }"));
    assert!(e.contains("unknown field `distance`"), "{e}");
    let e = err(&ROBOT_CAR_TOML.replace("target = \"robot_car\"", "target = \"drone\""));
    assert!(e.contains("unknown variant `drone`"), "{e}");
}

#[test]
fn structural_mistakes_are_refused() {
    let e = err(&car_map("", FORWARD_01));
    assert!(e.contains("key `order` is missing"), "{e}");
    let e = err(&DMLAB_TOML.replace(
        "camera_deadband_deg = 0.5",
        "camera_deadband_deg = 0.5\norder = [\"forward\"]",
    ));
    assert!(e.contains("key `order` is present, expected absent"), "{e}");
    let e = err(&DMLAB_TOML.replace(
        "camera_deadband_deg = 0.5",
        "camera_deadband_deg = 0.5\ncombine_translations = true",
    ));
    assert!(e.contains("key `combine_translations` is present"), "{e}");
    // More possible commands than a CarPlan holds.
    let beeps: String = (1..=9)
        .map(|i| format!("\"hotbar.{i}\" = {{ to = \"beep\", freq_hz = 440, duration_ms = 10 }}\n"))
        .collect();
    let order: Vec<String> = (1..=9).map(|i| format!("\"hotbar.{i}\"")).collect();
    let e = err(&car_map(&format!("order = [{}]", order.join(", ")), &beeps));
    assert!(
        e.contains(
            "key `actions` is a map that can emit 9, expected at most 8 car commands per step"
        ),
        "{e}"
    );
}

#[test]
fn wrong_target_and_missing_file_name_the_path() {
    let e = map(DMLAB_TOML).into_car().unwrap_err().to_string();
    assert_eq!(
        e,
        "action map test.toml is a dmlab map, expected a robot_car map"
    );
    let err = ActionMap::from_file("/nonexistent/robot_car.toml").unwrap_err();
    assert_eq!(
        err.to_string(),
        "reading action map /nonexistent/robot_car.toml"
    );
    // The cause is the source (the error chain prints it once).
    let cause = std::error::Error::source(&err)
        .expect("the io error")
        .to_string();
    assert!(cause.contains("No such file"), "{cause}");
}

#[test]
fn minecraft_action_names_round_trip() {
    for (i, a) in MinecraftAction::ALL.into_iter().enumerate() {
        assert_eq!(a.index(), i);
        assert_eq!(MinecraftAction::from_name(a.name()), Some(a));
    }
    assert_eq!(MinecraftAction::from_name("use_"), None);
    let hotbar9 = MinecraftAction::Button(export::vpt::Button::Hotbar9);
    assert!(hotbar9.is_down(&with(|a| a.hotbar[8] = true)));
    assert_eq!(hotbar9.name(), "hotbar.9");
}

// --- execution on the in-memory mock car ---

#[test]
fn execute_runs_the_plan_in_order_on_the_mock_car() {
    use car_protocol::Msg;
    use firmware_bridge::{open_endpoint, CarConfig, CarLink, Endpoint};

    let cfg = CarConfig::embedded_default();
    let (transport, server) = open_endpoint(&Endpoint::Mock, &cfg).unwrap();
    let server = server.expect("the mock endpoint serves a mock car");
    let link = CarLink::connect(transport, cfg).unwrap();
    link.record_sent();

    let a = with(|a| {
        a.forward = true;
        a.attack = true;
        a.camera = [10.0, 10.0];
    });
    let plan = car().car_commands(&a, 0.0);
    execute(&plan, &link).unwrap();

    let sent: Vec<Msg> = link.sent_log().into_iter().map(|(_, m)| m).collect();
    assert_eq!(
        sent,
        [
            Msg::Rotate { yaw_deg: -10.0 },
            Msg::CameraPitch { pitch_deg: -10.0 },
            Msg::Translate {
                dx_m: 0.1,
                dy_m: 0.0
            },
            Msg::Beep {
                freq_hz: 880,
                duration_ms: 200
            },
        ]
    );
    let car = server.car();
    // The camera reached its target before the translation started.
    assert!((car.camera_pitch_deg() + 10.0).abs() < 1e-6);
    assert_eq!(car.events().beeps, 1);
    // Turned 10 degrees clockwise, then 0.1 m forward in the turned body frame.
    let pose = car.pose();
    let yaw = (-10f64).to_radians();
    assert!((pose.yaw - yaw).abs() < 0.01, "{pose:?}");
    assert!((pose.x - 0.1 * yaw.cos()).abs() < 0.005, "{pose:?}");
    assert!((pose.y - 0.1 * yaw.sin()).abs() < 0.005, "{pose:?}");
}
