//! Action maps: how a VPT env action ([`EnvAction`], what ROCKET-2 emits through MineStudio)
//! becomes an action of another embodiment. Three targets, one file format:
//!
//! * **robot car** ([`CarActionMap`]): a [`CarPlan`], a fixed-capacity sequence of
//!   [`CarCommand`]s that [`execute`] runs one after another on a [`CarLink`];
//! * **DeepMind Lab** ([`DmlabActionMap`]): the 7-integer DMLab action;
//! * **Unreal** ([`UnrealActionMap`]): an [`UnrealAction`] (velocity, angular, viewport, pick).
//!
//! # Source
//!
//! The paper's Table "Bridging the Minecraft Action Space and Other 3D Games" ("/" = masked):
//!
//! ```text
//! Minecraft   DeepMind Lab   Robot Car             Unreal
//! forward=1   a[3]=1         0.1 meters forward    velocity=+100
//! back=1      a[3]=-1        0.1 meters backward   /
//! left=1      a[2]=-1        0.1 meters left       /
//! right=1     a[2]=1         0.1 meters right      velocity=-100
//! use=1       /              /                     /
//! attack=1    a[4]=1         trigger beeper        pick=1
//! yaw=x       a[0]=4.75x     yaw by wheels=x       angular=x
//! pitch=x     a[1]=2.78x     pitch for camera=x    viewport=x
//! jump=1      /              /                     /
//! sneak=1     a[6]=1         /                     /
//! composite   the same time  sequential            the same time
//! ```
//!
//! and its real-world protocol: the actions of one step ("yaw, pitch, forward") are executed
//! sequentially, each after the previous one completed; the car experiment masked pitch. The
//! shipped maps are `configs/action_maps/{robot_car, robot_car_no_pitch, dmlab, unreal}.toml`.
//!
//! # Sign conventions pinned here
//!
//! ```text
//! Minecraft (VPT env)                target                      conversion
//! yaw = camera[1], + turns right     car rotate(), + is CCW      deg = -scale * yaw
//! pitch = camera[0], + looks down    car camera, + is up, abs    abs = now - scale * pitch
//! left: strafe left                  car translate, y is left    dy = +distance_m
//! right: strafe right                car translate, y is left    dy = -distance_m
//! yaw, + turns right                 DMLab a[0], + turns right   a[0] = round(4.75 * yaw)
//! pitch, + looks down                DMLab a[1], + looks down    a[1] = round(2.78 * pitch)
//! ```
//!
//! * VPT env camera: `[pitch, yaw]` in degrees (`export::vpt`, `EnvAction::camera`). The signs
//!   are Minecraft's entity rotation, which MineRL/VPT camera deltas add to: pitch runs from
//!   −90 (straight up) to +90 (straight down), yaw grows clockwise seen from above (0 faces
//!   south, 90 west; wiki.vg "Player Rotation"), so `+` yaw turns right. `export::vpt` itself
//!   does not state the signs.
//! * Car: `firmware-bridge/src/host.rs` (`CarLink::rotate`, counter-clockwise positive;
//!   `CarLink::translate`, body frame x forward, y left; `CarLink::camera_pitch`, absolute) and
//!   `car-protocol` `Telemetry::camera_pitch_deg` ("positive = up"); REP-103 axes, as
//!   `configs/car/default.toml` says.
//! * DMLab: `deepmind/lab` `engine/code/deepmind/dmlab_connect.c`, `dmlab_act_discrete`:
//!   `yaw = -a[0] * k` and `pitch = +a[1] * k` into Quake III view angles, whose yaw is
//!   counter-clockwise positive and whose pitch is positive looking down. So `a[0] > 0` turns
//!   right and `a[1] > 0` looks down: the table's factors apply without a sign flip. (Several
//!   public agents label `(0, 10, ...)` "look_up"; the engine code says otherwise.) DMLab wants
//!   integers: `round` is half away from zero, then each entry is clamped to its range.
//! * Unreal: the table maps yaw to `angular` and pitch to `viewport` with factor 1 and no sign
//!   change; we pass the values through in Minecraft's sense. `right` → `velocity = -100` is
//!   reproduced as printed.
//!
//! # Rules common to all targets
//!
//! * forward+back pressed together mean neither; left+right likewise (the VPT rule of
//!   `ActionTransformer`/`from_factored`, applied before mapping);
//! * a camera component is ignored when `|x| < camera_deadband_deg`, when it is 0 and when it is
//!   not finite;
//! * masked actions, and actions the file does not name, produce nothing;
//! * `pitch_masked = true` masks pitch whatever `[actions.pitch]` says (the paper's car run).
//!
//! # File format
//!
//! ```toml
//! target = "robot_car"            # robot_car | dmlab | unreal
//! composite = "sequential"        # robot_car: sequential; dmlab, unreal: simultaneous
//! order = ["yaw", "pitch", "forward", "back", "left", "right", "attack"]  # sequential only
//! camera_deadband_deg = 0.5       # >= 0
//! pitch_masked = false            # optional, default false
//! combine_translations = false    # optional, robot_car only, default false
//!
//! [actions]                       # Minecraft action -> { to = <kind>, parameters }
//! forward = { to = "translate", direction = "forward", distance_m = 0.1 }
//! attack = { to = "beep", freq_hz = 880, duration_ms = 200 }
//! yaw = { to = "rotate", scale = 1.0 }
//! pitch = { to = "camera_pitch", scale = 1.0 }
//! jump = { to = "masked" }
//! ```
//!
//! Action names ([`MinecraftAction`]): `forward back left right jump sneak sprint attack use
//! drop inventory "hotbar.1"` … `"hotbar.9" yaw pitch`. Kinds per target (anything else is an
//! error naming the key):
//!
//! ```text
//! target     Minecraft action  kind          parameters
//! any        any               masked        -
//! robot_car  button            translate     direction = forward|backward|left|right,
//!                                            distance_m > 0
//! robot_car  button            beep          freq_hz in 20..=20000, duration_ms in 1..=10000
//! robot_car  yaw               rotate        scale > 0
//! robot_car  pitch             camera_pitch  scale > 0
//! dmlab      button            axis          index in 0..=6,
//!                                            value = nonzero integer in a[index]'s range
//! dmlab      yaw, pitch        axis          index in 0..=1, scale > 0
//! unreal     button            velocity      value = finite, nonzero
//! unreal     button            pick          -
//! unreal     yaw, pitch        angular       scale > 0
//! unreal     yaw, pitch        viewport      scale > 0
//! ```
//!
//! `order` (sequential maps) lists Minecraft actions in execution order: every mapped action
//! exactly once; masked ones may stay listed (so flipping `pitch_masked` needs no other edit).
//!
//! **Translations** (`combine_translations`): `false` (shipped, the paper's "sequential") gives
//! one `Translate` per pressed translation key, each at its own place in `order`; `true` sums
//! the pressed keys' moves into one `Translate` (a diagonal for the Mecanum base) at the place
//! of the first translation action in `order`.
//!
//! **Simultaneous maps** (dmlab, unreal): contributions to one field add up (for DMLab then
//! clamped to the field's range), so two keys driving one field do not overwrite each other.
//!
//! # Hot path
//!
//! Loading allocates; the per-step calls ([`CarActionMap::car_commands`],
//! [`DmlabActionMap::dmlab_action`], [`UnrealActionMap::unreal_action`]) do not (proved with a
//! counting allocator in `runtime/tests/action_map_alloc.rs`). [`CarPlan`] is an array of
//! [`CAR_PLAN_CAPACITY`] commands; loading refuses a car map that could need more.

use export::vpt::EnvAction;
use firmware_bridge::{CarLink, LinkError, LinkStatus};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The shipped car map, the paper's "Robot Car" column with pitch enabled.
pub const ROBOT_CAR_TOML: &str = include_str!("../../configs/action_maps/robot_car.toml");
/// The car map of the paper's experiment: as [`ROBOT_CAR_TOML`] with `pitch_masked = true`.
pub const ROBOT_CAR_NO_PITCH_TOML: &str =
    include_str!("../../configs/action_maps/robot_car_no_pitch.toml");
/// The paper's "DeepMind Lab" column.
pub const DMLAB_TOML: &str = include_str!("../../configs/action_maps/dmlab.toml");
/// The paper's "Unreal" column.
pub const UNREAL_TOML: &str = include_str!("../../configs/action_maps/unreal.toml");

// ---------------------------------------------------------------------------------------------
// Minecraft actions
// ---------------------------------------------------------------------------------------------

/// Number of [`MinecraftAction`]s.
pub const NUM_MINECRAFT_ACTIONS: usize = 22;

/// A Minecraft action a map can name: the env buttons (MineRL keys) and the two camera axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MinecraftAction {
    Forward,
    Back,
    Left,
    Right,
    Jump,
    Sneak,
    Sprint,
    Attack,
    Use,
    Drop,
    Inventory,
    Hotbar1,
    Hotbar2,
    Hotbar3,
    Hotbar4,
    Hotbar5,
    Hotbar6,
    Hotbar7,
    Hotbar8,
    Hotbar9,
    /// `camera[1]`, degrees, `+` = turn right.
    Yaw,
    /// `camera[0]`, degrees, `+` = look down.
    Pitch,
}

impl MinecraftAction {
    /// All actions; `ALL[a as usize] == a`.
    pub const ALL: [MinecraftAction; NUM_MINECRAFT_ACTIONS] = {
        use MinecraftAction::*;
        [
            Forward, Back, Left, Right, Jump, Sneak, Sprint, Attack, Use, Drop, Inventory, Hotbar1,
            Hotbar2, Hotbar3, Hotbar4, Hotbar5, Hotbar6, Hotbar7, Hotbar8, Hotbar9, Yaw, Pitch,
        ]
    };

    /// The name in map files (the MineRL key; `yaw`/`pitch` for the camera axes).
    pub const fn name(self) -> &'static str {
        use MinecraftAction::*;
        match self {
            Forward => "forward",
            Back => "back",
            Left => "left",
            Right => "right",
            Jump => "jump",
            Sneak => "sneak",
            Sprint => "sprint",
            Attack => "attack",
            Use => "use",
            Drop => "drop",
            Inventory => "inventory",
            Hotbar1 => "hotbar.1",
            Hotbar2 => "hotbar.2",
            Hotbar3 => "hotbar.3",
            Hotbar4 => "hotbar.4",
            Hotbar5 => "hotbar.5",
            Hotbar6 => "hotbar.6",
            Hotbar7 => "hotbar.7",
            Hotbar8 => "hotbar.8",
            Hotbar9 => "hotbar.9",
            Yaw => "yaw",
            Pitch => "pitch",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }

    /// `yaw` or `pitch`: a number of degrees, not a button.
    pub const fn is_camera(self) -> bool {
        matches!(self, MinecraftAction::Yaw | MinecraftAction::Pitch)
    }

    /// Whether the button is down in `a`, as sent (before the forward/back, left/right rule);
    /// `false` for the camera axes.
    pub fn is_down(self, a: &EnvAction) -> bool {
        use MinecraftAction::*;
        match self {
            Forward => a.forward,
            Back => a.back,
            Left => a.left,
            Right => a.right,
            Jump => a.jump,
            Sneak => a.sneak,
            Sprint => a.sprint,
            Attack => a.attack,
            Use => a.use_,
            Drop => a.drop,
            Inventory => a.inventory,
            Hotbar1 => a.hotbar[0],
            Hotbar2 => a.hotbar[1],
            Hotbar3 => a.hotbar[2],
            Hotbar4 => a.hotbar[3],
            Hotbar5 => a.hotbar[4],
            Hotbar6 => a.hotbar[5],
            Hotbar7 => a.hotbar[6],
            Hotbar8 => a.hotbar[7],
            Hotbar9 => a.hotbar[8],
            Yaw | Pitch => false,
        }
    }

    /// `camera[i]` for the camera axes (`[pitch, yaw]`).
    const fn camera_index(self) -> usize {
        match self {
            MinecraftAction::Pitch => 0,
            _ => 1,
        }
    }
}

impl fmt::Display for MinecraftAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Buttons that count for this step: as sent, except that forward+back together and
/// left+right together count as neither.
fn effective_buttons(a: &EnvAction) -> [bool; NUM_MINECRAFT_ACTIONS] {
    use MinecraftAction::*;
    let mut down = [false; NUM_MINECRAFT_ACTIONS];
    for act in MinecraftAction::ALL {
        down[act as usize] = act.is_down(a);
    }
    if a.forward && a.back {
        down[Forward as usize] = false;
        down[Back as usize] = false;
    }
    if a.left && a.right {
        down[Left as usize] = false;
        down[Right as usize] = false;
    }
    down
}

/// The camera component of `axis` in degrees, or `None` when it is inside the deadband, zero
/// or not finite.
fn camera_degrees(a: &EnvAction, axis: MinecraftAction, deadband_deg: f64) -> Option<f64> {
    let x = f64::from(a.camera[axis.camera_index()]);
    (x.is_finite() && x != 0.0 && x.abs() >= deadband_deg).then_some(x)
}

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// Why an action map was refused. Names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ActionMapError {
    #[error("reading action map {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parsing action map {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error(
        "unknown Minecraft action `{name}` (key `{key}`) in {path}, expected one of {expected}"
    )]
    UnknownAction {
        path: PathBuf,
        key: String,
        name: String,
        expected: String,
    },
    #[error("action map {path}: key `{key}` is {got}, expected {expected}")]
    Invalid {
        path: PathBuf,
        key: String,
        expected: String,
        got: String,
    },
    #[error("action map {path} is a {found} map, expected a {expected} map")]
    WrongTarget {
        path: PathBuf,
        expected: Target,
        found: Target,
    },
}

fn invalid(
    path: &Path,
    key: impl Into<String>,
    expected: impl Into<String>,
    got: impl Into<String>,
) -> ActionMapError {
    ActionMapError::Invalid {
        path: path.into(),
        key: key.into(),
        expected: expected.into(),
        got: got.into(),
    }
}

fn unknown_action(path: &Path, key: impl Into<String>, name: &str) -> ActionMapError {
    ActionMapError::UnknownAction {
        path: path.into(),
        key: key.into(),
        name: name.into(),
        expected: MinecraftAction::ALL.map(MinecraftAction::name).join(", "),
    }
}

/// `actions.<name>[.<field>]`, quoting names with a dot as TOML does.
fn action_key(action: MinecraftAction, field: Option<&str>) -> String {
    let name = action.name();
    let name = if name.contains('.') {
        format!("\"{name}\"")
    } else {
        name.to_string()
    };
    match field {
        Some(f) => format!("actions.{name}.{f}"),
        None => format!("actions.{name}"),
    }
}

// ---------------------------------------------------------------------------------------------
// File types (serde; fields are the file keys)
// ---------------------------------------------------------------------------------------------

/// What a map drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    RobotCar,
    Dmlab,
    Unreal,
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Target::RobotCar => "robot_car",
            Target::Dmlab => "dmlab",
            Target::Unreal => "unreal",
        })
    }
}

/// How the actions of one step combine (the table's "composite actions" row).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Composite {
    /// One after another, each after the previous completed (the car).
    Sequential,
    /// All in one env action (DMLab, Unreal).
    Simultaneous,
}

impl fmt::Display for Composite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Composite::Sequential => "sequential",
            Composite::Simultaneous => "simultaneous",
        })
    }
}

/// Body-frame direction of a car translation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Forward,
    Backward,
    Left,
    Right,
}

/// The `to` key: every kind of every target (which ones a target accepts is checked after
/// parsing, so the error can name the target's kinds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Masked,
    Translate,
    Beep,
    Rotate,
    CameraPitch,
    Axis,
    Velocity,
    Pick,
    Angular,
    Viewport,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Masked => "masked",
            Kind::Translate => "translate",
            Kind::Beep => "beep",
            Kind::Rotate => "rotate",
            Kind::CameraPitch => "camera_pitch",
            Kind::Axis => "axis",
            Kind::Velocity => "velocity",
            Kind::Pick => "pick",
            Kind::Angular => "angular",
            Kind::Viewport => "viewport",
        }
    }
}

/// One `[actions]` entry: the union of every kind's parameters; [`validate_params`] checks
/// that exactly the kind's own ones are there.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAction {
    to: Kind,
    direction: Option<Direction>,
    distance_m: Option<f64>,
    freq_hz: Option<i64>,
    duration_ms: Option<i64>,
    scale: Option<f64>,
    index: Option<i64>,
    value: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    target: Target,
    composite: Composite,
    camera_deadband_deg: f64,
    order: Option<Vec<String>>,
    pitch_masked: Option<bool>,
    combine_translations: Option<bool>,
    #[serde(default)]
    actions: BTreeMap<String, RawAction>,
}

// ---------------------------------------------------------------------------------------------
// Validated maps
// ---------------------------------------------------------------------------------------------

/// A validated action map of any target. Use [`ActionMap::into_car`] and friends for the typed
/// map the run loop holds.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionMap {
    RobotCar(CarActionMap),
    Dmlab(DmlabActionMap),
    Unreal(UnrealActionMap),
}

/// Settings every target shares.
#[derive(Clone, Debug, PartialEq)]
struct Common {
    origin: PathBuf,
    camera_deadband_deg: f64,
    pitch_masked: bool,
}

impl ActionMap {
    /// The embedded `configs/action_maps/robot_car.toml`.
    pub fn robot_car_default() -> CarActionMap {
        Self::from_toml_str(
            ROBOT_CAR_TOML,
            Path::new("<embedded configs/action_maps/robot_car.toml>"),
        )
        .and_then(ActionMap::into_car)
        .expect("the embedded car action map is valid (tested)")
    }

    /// Load and validate a TOML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ActionMapError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ActionMapError::Read {
            path: path.into(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parse and validate; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ActionMapError> {
        let parse = |e: toml::de::Error| ActionMapError::Parse {
            path: origin.into(),
            message: e.to_string(),
        };
        // Names first, so a misspelt action is reported as such even if its body is bad too.
        let table: toml::Table = toml::from_str(text).map_err(parse)?;
        if let Some(toml::Value::Table(actions)) = table.get("actions") {
            for name in actions.keys() {
                if MinecraftAction::from_name(name).is_none() {
                    return Err(unknown_action(origin, format!("actions.{name}"), name));
                }
            }
        }
        let raw: RawMap = toml::from_str(text).map_err(parse)?;
        validate(raw, origin)
    }

    pub fn target(&self) -> Target {
        match self {
            ActionMap::RobotCar(_) => Target::RobotCar,
            ActionMap::Dmlab(_) => Target::Dmlab,
            ActionMap::Unreal(_) => Target::Unreal,
        }
    }

    /// Where the map came from.
    pub fn origin(&self) -> &Path {
        match self {
            ActionMap::RobotCar(m) => &m.common.origin,
            ActionMap::Dmlab(m) => &m.common.origin,
            ActionMap::Unreal(m) => &m.common.origin,
        }
    }

    fn wrong_target(&self, expected: Target) -> ActionMapError {
        ActionMapError::WrongTarget {
            path: self.origin().into(),
            expected,
            found: self.target(),
        }
    }

    pub fn into_car(self) -> Result<CarActionMap, ActionMapError> {
        match self {
            ActionMap::RobotCar(m) => Ok(m),
            other => Err(other.wrong_target(Target::RobotCar)),
        }
    }

    pub fn into_dmlab(self) -> Result<DmlabActionMap, ActionMapError> {
        match self {
            ActionMap::Dmlab(m) => Ok(m),
            other => Err(other.wrong_target(Target::Dmlab)),
        }
    }

    pub fn into_unreal(self) -> Result<UnrealActionMap, ActionMapError> {
        match self {
            ActionMap::Unreal(m) => Ok(m),
            other => Err(other.wrong_target(Target::Unreal)),
        }
    }
}

/// Check that the entry has exactly `required` among its parameters (and nothing else).
fn validate_params(
    path: &Path,
    action: MinecraftAction,
    raw: &RawAction,
    required: &[&str],
) -> Result<(), ActionMapError> {
    let present = [
        ("direction", raw.direction.is_some()),
        ("distance_m", raw.distance_m.is_some()),
        ("freq_hz", raw.freq_hz.is_some()),
        ("duration_ms", raw.duration_ms.is_some()),
        ("scale", raw.scale.is_some()),
        ("index", raw.index.is_some()),
        ("value", raw.value.is_some()),
    ];
    let with = if required.is_empty() {
        "no parameters".to_string()
    } else {
        required.join(", ")
    };
    for (field, is_there) in present {
        let wanted = required.contains(&field);
        if is_there && !wanted {
            return Err(invalid(
                path,
                action_key(action, Some(field)),
                format!("absent: `to = \"{}\"` takes {with}", raw.to.name()),
                "present",
            ));
        }
        if !is_there && wanted {
            return Err(invalid(
                path,
                action_key(action, Some(field)),
                format!("present: `to = \"{}\"` takes {with}", raw.to.name()),
                "missing",
            ));
        }
    }
    Ok(())
}

fn positive_scale(
    path: &Path,
    action: MinecraftAction,
    raw: &RawAction,
) -> Result<f64, ActionMapError> {
    let s = raw.scale.unwrap_or(f64::NAN);
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(invalid(
            path,
            action_key(action, Some("scale")),
            "a finite number > 0 (the sign conversion is fixed, see runtime::action_map)",
            s.to_string(),
        ))
    }
}

fn int_in(
    path: &Path,
    action: MinecraftAction,
    field: &str,
    v: Option<i64>,
    lo: i64,
    hi: i64,
) -> Result<i64, ActionMapError> {
    let v = v.unwrap_or(i64::MIN);
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(
            path,
            action_key(action, Some(field)),
            format!("an integer in {lo}..={hi}"),
            v.to_string(),
        ))
    }
}

fn wrong_kind(
    path: &Path,
    target: Target,
    action: MinecraftAction,
    raw: &RawAction,
) -> ActionMapError {
    invalid(
        path,
        action_key(action, Some("to")),
        format!(
            "{} (for `{action}` in a {target} map)",
            kinds_for(target, action)
        ),
        format!("\"{}\"", raw.to.name()),
    )
}

/// The kinds a target accepts for a button or a camera axis, for error messages.
fn kinds_for(target: Target, action: MinecraftAction) -> &'static str {
    use MinecraftAction::*;
    match (target, action) {
        (Target::RobotCar, Yaw) => "rotate or masked",
        (Target::RobotCar, Pitch) => "camera_pitch or masked",
        (Target::RobotCar, _) => "translate, beep or masked",
        (Target::Dmlab, _) => "axis or masked",
        (Target::Unreal, Yaw | Pitch) => "angular, viewport or masked",
        (Target::Unreal, _) => "velocity, pick or masked",
    }
}

fn validate(raw: RawMap, path: &Path) -> Result<ActionMap, ActionMapError> {
    let expected_composite = match raw.target {
        Target::RobotCar => Composite::Sequential,
        Target::Dmlab | Target::Unreal => Composite::Simultaneous,
    };
    if raw.composite != expected_composite {
        return Err(invalid(
            path,
            "composite",
            format!(
                "\"{expected_composite}\" for a {} map (the paper's composite-actions row)",
                raw.target
            ),
            format!("\"{}\"", raw.composite),
        ));
    }
    let d = raw.camera_deadband_deg;
    if !(d.is_finite() && d >= 0.0) {
        return Err(invalid(
            path,
            "camera_deadband_deg",
            "a finite number of degrees >= 0",
            d.to_string(),
        ));
    }
    if raw.combine_translations.is_some() && raw.target != Target::RobotCar {
        return Err(invalid(
            path,
            "combine_translations",
            "absent: only robot_car maps have translations",
            "present",
        ));
    }
    let common = Common {
        origin: path.into(),
        camera_deadband_deg: d,
        pitch_masked: raw.pitch_masked.unwrap_or(false),
    };

    // Parse every entry into (action, raw), dropping masked ones.
    let mut mapped: Vec<(MinecraftAction, &RawAction)> = Vec::new();
    for (name, entry) in &raw.actions {
        let action = MinecraftAction::from_name(name)
            .ok_or_else(|| unknown_action(path, format!("actions.{name}"), name))?;
        if entry.to == Kind::Masked {
            validate_params(path, action, entry, &[])?;
            continue;
        }
        if action == MinecraftAction::Pitch && common.pitch_masked {
            // Still checked, so that flipping the switch back cannot reveal a broken entry.
            match raw.target {
                Target::RobotCar => car_step(path, action, entry).map(drop)?,
                Target::Dmlab => dmlab_step(path, action, entry).map(drop)?,
                Target::Unreal => unreal_step(path, action, entry).map(drop)?,
            }
            continue;
        }
        mapped.push((action, entry));
    }
    mapped.sort_by_key(|(a, _)| *a);

    // Execution order: `order` for sequential maps, MinecraftAction order otherwise.
    let order: Vec<MinecraftAction> = match (raw.composite, &raw.order) {
        (Composite::Sequential, None) => {
            return Err(invalid(
                path,
                "order",
                "the Minecraft actions in execution order (sequential maps)",
                "missing",
            ))
        }
        (Composite::Simultaneous, Some(_)) => {
            return Err(invalid(
                path,
                "order",
                "absent: simultaneous maps apply everything at once",
                "present",
            ))
        }
        (Composite::Simultaneous, None) => mapped.iter().map(|(a, _)| *a).collect(),
        (Composite::Sequential, Some(names)) => {
            let mut order = Vec::with_capacity(names.len());
            for (i, name) in names.iter().enumerate() {
                let action = MinecraftAction::from_name(name)
                    .ok_or_else(|| unknown_action(path, format!("order[{i}]"), name))?;
                if order.contains(&action) {
                    return Err(invalid(
                        path,
                        format!("order[{i}]"),
                        "each action once",
                        format!("a second `{action}`"),
                    ));
                }
                order.push(action);
            }
            if let Some((missing, _)) = mapped.iter().find(|(a, _)| !order.contains(a)) {
                return Err(invalid(
                    path,
                    "order",
                    "every mapped action",
                    format!("missing `{missing}`"),
                ));
            }
            order
                .into_iter()
                .filter(|a| mapped.iter().any(|(m, _)| m == a))
                .collect()
        }
    };
    let entry = |a: MinecraftAction| -> &RawAction {
        mapped
            .iter()
            .find(|(m, _)| *m == a)
            .map(|(_, r)| *r)
            .expect("order holds mapped actions only")
    };

    match raw.target {
        Target::RobotCar => {
            let mut steps = Vec::with_capacity(order.len());
            for action in order {
                steps.push(car_step(path, action, entry(action))?);
            }
            let map = CarActionMap {
                common,
                combine_translations: raw.combine_translations.unwrap_or(false),
                steps,
            };
            let most = map.max_commands();
            if most > CAR_PLAN_CAPACITY {
                return Err(invalid(
                    path,
                    "actions",
                    format!("at most {CAR_PLAN_CAPACITY} car commands per step"),
                    format!("a map that can emit {most}"),
                ));
            }
            Ok(ActionMap::RobotCar(map))
        }
        Target::Dmlab => {
            let mut steps = Vec::with_capacity(order.len());
            for action in order {
                steps.push(dmlab_step(path, action, entry(action))?);
            }
            Ok(ActionMap::Dmlab(DmlabActionMap { common, steps }))
        }
        Target::Unreal => {
            let mut steps = Vec::with_capacity(order.len());
            for action in order {
                steps.push(unreal_step(path, action, entry(action))?);
            }
            Ok(ActionMap::Unreal(UnrealActionMap { common, steps }))
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Robot car
// ---------------------------------------------------------------------------------------------

/// Most commands one step can give the car. Loading refuses a map that could need more.
pub const CAR_PLAN_CAPACITY: usize = 8;

/// One blocking call on [`CarLink`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CarCommand {
    /// [`CarLink::translate`]: metres in the body frame, x forward, y left.
    Translate { dx_m: f64, dy_m: f64 },
    /// [`CarLink::rotate`]: degrees, counter-clockwise positive.
    Rotate { deg: f64 },
    /// [`CarLink::camera_pitch`]: absolute degrees, positive up; the link clamps it to the
    /// car's range.
    CameraPitch { abs_deg: f64 },
    /// [`CarLink::beep`].
    Beep { freq_hz: u16, duration_ms: u16 },
}

/// The car commands of one step, in execution order. Fixed capacity, no heap.
#[derive(Clone, Copy, Debug)]
pub struct CarPlan {
    cmds: [CarCommand; CAR_PLAN_CAPACITY],
    len: usize,
}

impl CarPlan {
    pub const fn new() -> Self {
        Self {
            cmds: [CarCommand::Rotate { deg: 0.0 }; CAR_PLAN_CAPACITY],
            len: 0,
        }
    }

    fn push(&mut self, cmd: CarCommand) {
        // Loading bounds what a map can emit by the capacity, so this never drops in practice.
        debug_assert!(self.len < CAR_PLAN_CAPACITY, "car plan overflow");
        if let Some(slot) = self.cmds.get_mut(self.len) {
            *slot = cmd;
            self.len += 1;
        }
    }

    pub fn as_slice(&self) -> &[CarCommand] {
        &self.cmds[..self.len]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn iter(&self) -> std::slice::Iter<'_, CarCommand> {
        self.as_slice().iter()
    }
}

impl Default for CarPlan {
    fn default() -> Self {
        Self::new()
    }
}

impl PartialEq for CarPlan {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<'a> IntoIterator for &'a CarPlan {
    type Item = &'a CarCommand;
    type IntoIter = std::slice::Iter<'a, CarCommand>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// A mapped action of a car map, in execution order.
#[derive(Clone, Copy, Debug, PartialEq)]
enum CarStep {
    Translate {
        action: MinecraftAction,
        dx_m: f64,
        dy_m: f64,
    },
    Beep {
        action: MinecraftAction,
        freq_hz: u16,
        duration_ms: u16,
    },
    Rotate {
        scale: f64,
    },
    CameraPitch {
        scale: f64,
    },
}

fn car_step(
    path: &Path,
    action: MinecraftAction,
    raw: &RawAction,
) -> Result<CarStep, ActionMapError> {
    match (action, raw.to) {
        (MinecraftAction::Yaw, Kind::Rotate) => {
            validate_params(path, action, raw, &["scale"])?;
            Ok(CarStep::Rotate {
                scale: positive_scale(path, action, raw)?,
            })
        }
        (MinecraftAction::Pitch, Kind::CameraPitch) => {
            validate_params(path, action, raw, &["scale"])?;
            Ok(CarStep::CameraPitch {
                scale: positive_scale(path, action, raw)?,
            })
        }
        (_, Kind::Translate) if !action.is_camera() => {
            validate_params(path, action, raw, &["direction", "distance_m"])?;
            let d = raw.distance_m.unwrap_or(f64::NAN);
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(
                    path,
                    action_key(action, Some("distance_m")),
                    "a finite distance in metres > 0 (`direction` gives the sense)",
                    d.to_string(),
                ));
            }
            let (dx_m, dy_m) = match raw.direction.expect("checked by validate_params") {
                Direction::Forward => (d, 0.0),
                Direction::Backward => (-d, 0.0),
                Direction::Left => (0.0, d),
                Direction::Right => (0.0, -d),
            };
            Ok(CarStep::Translate { action, dx_m, dy_m })
        }
        (_, Kind::Beep) if !action.is_camera() => {
            validate_params(path, action, raw, &["freq_hz", "duration_ms"])?;
            let freq_hz = int_in(path, action, "freq_hz", raw.freq_hz, 20, 20_000)? as u16;
            let duration_ms = int_in(path, action, "duration_ms", raw.duration_ms, 1, 10_000)?;
            Ok(CarStep::Beep {
                action,
                freq_hz,
                duration_ms: duration_ms as u16,
            })
        }
        _ => Err(wrong_kind(path, Target::RobotCar, action, raw)),
    }
}

/// A validated robot-car map.
#[derive(Clone, Debug, PartialEq)]
pub struct CarActionMap {
    common: Common,
    combine_translations: bool,
    steps: Vec<CarStep>,
}

impl CarActionMap {
    pub fn origin(&self) -> &Path {
        &self.common.origin
    }

    pub fn camera_deadband_deg(&self) -> f64 {
        self.common.camera_deadband_deg
    }

    pub fn pitch_masked(&self) -> bool {
        self.common.pitch_masked
    }

    pub fn combine_translations(&self) -> bool {
        self.combine_translations
    }

    /// The mapped (not masked) actions in execution order.
    pub fn order(&self) -> impl Iterator<Item = MinecraftAction> + '_ {
        self.steps.iter().map(|s| match *s {
            CarStep::Translate { action, .. } | CarStep::Beep { action, .. } => action,
            CarStep::Rotate { .. } => MinecraftAction::Yaw,
            CarStep::CameraPitch { .. } => MinecraftAction::Pitch,
        })
    }

    /// The most commands one step can produce: forward/back and left/right pairs give at most
    /// one each (both pressed cancel), combined translations at most one in all.
    fn max_commands(&self) -> usize {
        use MinecraftAction::{Back, Forward, Left, Right};
        let (mut n, mut fore_back, mut left_right, mut translation) = (0, false, false, false);
        for step in &self.steps {
            let counts = match *step {
                CarStep::Translate { .. } if self.combine_translations => {
                    !std::mem::replace(&mut translation, true)
                }
                CarStep::Translate {
                    action: Forward | Back,
                    ..
                } => !std::mem::replace(&mut fore_back, true),
                CarStep::Translate {
                    action: Left | Right,
                    ..
                } => !std::mem::replace(&mut left_right, true),
                _ => true,
            };
            n += usize::from(counts);
        }
        n
    }

    /// The car commands for one env action, in execution order. `pitch_now_deg` is the car
    /// camera's present absolute pitch (positive up); the pitch command's target is
    /// `pitch_now_deg - scale * camera[0]` (no pitch command when `pitch_now_deg` is not
    /// finite). Does not allocate.
    pub fn car_commands(&self, a: &EnvAction, pitch_now_deg: f64) -> CarPlan {
        let down = effective_buttons(a);
        let deadband = self.common.camera_deadband_deg;
        let mut plan = CarPlan::new();

        let (mut sum_dx, mut sum_dy) = (0.0, 0.0);
        if self.combine_translations {
            for step in &self.steps {
                if let CarStep::Translate { action, dx_m, dy_m } = *step {
                    if down[action as usize] {
                        sum_dx += dx_m;
                        sum_dy += dy_m;
                    }
                }
            }
        }
        let mut combined_placed = false;

        for step in &self.steps {
            match *step {
                CarStep::Translate { action, dx_m, dy_m } => {
                    if self.combine_translations {
                        if !std::mem::replace(&mut combined_placed, true)
                            && (sum_dx != 0.0 || sum_dy != 0.0)
                        {
                            plan.push(CarCommand::Translate {
                                dx_m: sum_dx,
                                dy_m: sum_dy,
                            });
                        }
                    } else if down[action as usize] {
                        plan.push(CarCommand::Translate { dx_m, dy_m });
                    }
                }
                CarStep::Beep {
                    action,
                    freq_hz,
                    duration_ms,
                } => {
                    if down[action as usize] {
                        plan.push(CarCommand::Beep {
                            freq_hz,
                            duration_ms,
                        });
                    }
                }
                CarStep::Rotate { scale } => {
                    if let Some(yaw) = camera_degrees(a, MinecraftAction::Yaw, deadband) {
                        // Minecraft yaw + turns right (clockwise); rotate() is CCW positive.
                        plan.push(CarCommand::Rotate { deg: -scale * yaw });
                    }
                }
                CarStep::CameraPitch { scale } => {
                    if let Some(pitch) = camera_degrees(a, MinecraftAction::Pitch, deadband) {
                        if pitch_now_deg.is_finite() {
                            // Minecraft pitch + looks down; the car's camera pitch + looks up.
                            plan.push(CarCommand::CameraPitch {
                                abs_deg: pitch_now_deg - scale * pitch,
                            });
                        }
                    }
                }
            }
        }
        plan
    }
}

/// How close (degrees) the camera must come to its target for a pitch command to count as
/// done.
pub const CAMERA_PITCH_TOLERANCE_DEG: f64 = 1.0;

/// Run `plan` on the car, one command after another, each after the previous completed:
/// `translate`/`rotate` return on the car's `MoveDone`; a camera pitch waits until telemetry
/// shows the camera within [`CAMERA_PITCH_TOLERANCE_DEG`] of the (clamped) target, or fails
/// with [`LinkError::MoveTimeout`] (seq 0: pitch is not a numbered move); a beep is done when
/// acknowledged (it sounds while the next command runs). On the first error the rest is
/// skipped and `stop()` is sent (best effort) before the error is returned.
pub fn execute(plan: &CarPlan, link: &CarLink) -> Result<(), LinkError> {
    for cmd in plan {
        let done = match *cmd {
            CarCommand::Translate { dx_m, dy_m } => link.translate(dx_m, dy_m),
            CarCommand::Rotate { deg } => link.rotate(deg),
            CarCommand::CameraPitch { abs_deg } => link
                .camera_pitch(abs_deg)
                .and_then(|()| wait_camera_pitch(link, abs_deg)),
            CarCommand::Beep {
                freq_hz,
                duration_ms,
            } => link.beep(freq_hz, Duration::from_millis(u64::from(duration_ms))),
        };
        if let Err(e) = done {
            if let Err(stop) = link.stop() {
                tracing::warn!("stop after a failed car command failed too: {stop}");
            }
            return Err(e);
        }
    }
    Ok(())
}

fn wait_camera_pitch(link: &CarLink, abs_deg: f64) -> Result<(), LinkError> {
    let l = &link.config().limits;
    // What `CarLink::camera_pitch` sent.
    let target = if abs_deg.is_finite() {
        abs_deg.clamp(l.camera_pitch_min_deg, l.camera_pitch_max_deg)
    } else {
        0.0
    };
    // A full sweep at the servo's rate, twice, plus slack for telemetry.
    let sweep_s = (l.camera_pitch_max_deg - l.camera_pitch_min_deg) / l.camera_pitch_rate_deg_s;
    let timeout = Duration::from_secs_f64(2.0 * sweep_s.max(0.0) + 0.5);
    let deadline = Instant::now() + timeout;
    let timed_out = LinkError::MoveTimeout {
        seq: 0,
        timeout_ms: timeout.as_millis() as u64,
    };
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(timed_out);
        }
        match link.wait_telemetry(left) {
            Ok(t)
                if (f64::from(t.camera_pitch_deg) - target).abs() <= CAMERA_PITCH_TOLERANCE_DEG =>
            {
                return Ok(())
            }
            Ok(_) => {}
            // `wait_telemetry` reports its own timeout as a lost link; with the link up it
            // was our deadline.
            Err(LinkError::LinkLost { .. }) if link.status() == LinkStatus::Up => {
                return Err(timed_out)
            }
            Err(e) => return Err(e),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// DeepMind Lab
// ---------------------------------------------------------------------------------------------

/// The DMLab action spec, in order.
pub const DMLAB_ACTION_NAMES: [&str; 7] = [
    "LOOK_LEFT_RIGHT_PIXELS_PER_FRAME",
    "LOOK_DOWN_UP_PIXELS_PER_FRAME",
    "STRAFE_LEFT_RIGHT",
    "MOVE_BACK_FORWARD",
    "FIRE",
    "JUMP",
    "CROUCH",
];

/// Inclusive range of each DMLab action entry.
pub const DMLAB_ACTION_RANGES: [(i32, i32); 7] = [
    (-512, 512),
    (-512, 512),
    (-1, 1),
    (-1, 1),
    (0, 1),
    (0, 1),
    (0, 1),
];

#[derive(Clone, Copy, Debug, PartialEq)]
enum DmlabStep {
    Button {
        action: MinecraftAction,
        index: usize,
        value: i32,
    },
    Camera {
        action: MinecraftAction,
        index: usize,
        scale: f64,
    },
}

fn dmlab_step(
    path: &Path,
    action: MinecraftAction,
    raw: &RawAction,
) -> Result<DmlabStep, ActionMapError> {
    match raw.to {
        Kind::Axis if action.is_camera() => {
            validate_params(path, action, raw, &["index", "scale"])?;
            let index = int_in(path, action, "index", raw.index, 0, 1)? as usize;
            Ok(DmlabStep::Camera {
                action,
                index,
                scale: positive_scale(path, action, raw)?,
            })
        }
        Kind::Axis => {
            validate_params(path, action, raw, &["index", "value"])?;
            let index = int_in(path, action, "index", raw.index, 0, 6)? as usize;
            let (lo, hi) = DMLAB_ACTION_RANGES[index];
            let v = raw.value.unwrap_or(f64::NAN);
            if !(v.fract() == 0.0 && v != 0.0 && f64::from(lo) <= v && v <= f64::from(hi)) {
                return Err(invalid(
                    path,
                    action_key(action, Some("value")),
                    format!(
                        "a nonzero integer in {lo}..={hi} (the range of {})",
                        DMLAB_ACTION_NAMES[index]
                    ),
                    v.to_string(),
                ));
            }
            Ok(DmlabStep::Button {
                action,
                index,
                value: v as i32,
            })
        }
        _ => Err(wrong_kind(path, Target::Dmlab, action, raw)),
    }
}

/// A validated DeepMind Lab map.
#[derive(Clone, Debug, PartialEq)]
pub struct DmlabActionMap {
    common: Common,
    steps: Vec<DmlabStep>,
}

impl DmlabActionMap {
    pub fn origin(&self) -> &Path {
        &self.common.origin
    }

    pub fn camera_deadband_deg(&self) -> f64 {
        self.common.camera_deadband_deg
    }

    /// The DMLab action (`np.intc` × 7, [`DMLAB_ACTION_NAMES`] order) for one env action:
    /// buttons add their `value`, camera axes add `round(scale · degrees)` (half away from
    /// zero), then each entry is clamped to [`DMLAB_ACTION_RANGES`]. Does not allocate.
    pub fn dmlab_action(&self, a: &EnvAction) -> [i32; 7] {
        let down = effective_buttons(a);
        let mut sum = [0i64; 7];
        for step in &self.steps {
            match *step {
                DmlabStep::Button {
                    action,
                    index,
                    value,
                } => {
                    if down[action as usize] {
                        sum[index] = sum[index].saturating_add(i64::from(value));
                    }
                }
                DmlabStep::Camera {
                    action,
                    index,
                    scale,
                } => {
                    if let Some(x) = camera_degrees(a, action, self.common.camera_deadband_deg) {
                        // `as` saturates; the clamp below bounds it anyway.
                        sum[index] = sum[index].saturating_add((scale * x).round() as i64);
                    }
                }
            }
        }
        let mut out = [0i32; 7];
        for ((o, s), (lo, hi)) in out.iter_mut().zip(sum).zip(DMLAB_ACTION_RANGES) {
            *o = s.clamp(i64::from(lo), i64::from(hi)) as i32;
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Unreal
// ---------------------------------------------------------------------------------------------

/// The Unreal agent's action (the table's column: velocity, angular, viewport, pick).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnrealAction {
    pub velocity: f64,
    pub angular: f64,
    pub viewport: f64,
    pub pick: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum UnrealStep {
    Velocity { action: MinecraftAction, value: f64 },
    Pick { action: MinecraftAction },
    Angular { action: MinecraftAction, scale: f64 },
    Viewport { action: MinecraftAction, scale: f64 },
}

fn unreal_step(
    path: &Path,
    action: MinecraftAction,
    raw: &RawAction,
) -> Result<UnrealStep, ActionMapError> {
    match raw.to {
        Kind::Angular | Kind::Viewport if action.is_camera() => {
            validate_params(path, action, raw, &["scale"])?;
            let scale = positive_scale(path, action, raw)?;
            Ok(if raw.to == Kind::Angular {
                UnrealStep::Angular { action, scale }
            } else {
                UnrealStep::Viewport { action, scale }
            })
        }
        Kind::Velocity if !action.is_camera() => {
            validate_params(path, action, raw, &["value"])?;
            let v = raw.value.unwrap_or(f64::NAN);
            if !(v.is_finite() && v != 0.0) {
                return Err(invalid(
                    path,
                    action_key(action, Some("value")),
                    "a finite nonzero number",
                    v.to_string(),
                ));
            }
            Ok(UnrealStep::Velocity { action, value: v })
        }
        Kind::Pick if !action.is_camera() => {
            validate_params(path, action, raw, &[])?;
            Ok(UnrealStep::Pick { action })
        }
        _ => Err(wrong_kind(path, Target::Unreal, action, raw)),
    }
}

/// A validated Unreal map.
#[derive(Clone, Debug, PartialEq)]
pub struct UnrealActionMap {
    common: Common,
    steps: Vec<UnrealStep>,
}

impl UnrealActionMap {
    pub fn origin(&self) -> &Path {
        &self.common.origin
    }

    pub fn camera_deadband_deg(&self) -> f64 {
        self.common.camera_deadband_deg
    }

    /// The Unreal action for one env action; contributions to one field add up. Does not
    /// allocate.
    pub fn unreal_action(&self, a: &EnvAction) -> UnrealAction {
        let down = effective_buttons(a);
        let deadband = self.common.camera_deadband_deg;
        let mut out = UnrealAction::default();
        for step in &self.steps {
            match *step {
                UnrealStep::Velocity { action, value } => {
                    if down[action as usize] {
                        out.velocity += value;
                    }
                }
                UnrealStep::Pick { action } => out.pick |= down[action as usize],
                UnrealStep::Angular { action, scale } => {
                    if let Some(x) = camera_degrees(a, action, deadband) {
                        out.angular += scale * x;
                    }
                }
                UnrealStep::Viewport { action, scale } => {
                    if let Some(x) = camera_degrees(a, action, deadband) {
                        out.viewport += scale * x;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        use MinecraftAction::*;
        assert_eq!(
            m.order().collect::<Vec<_>>(),
            [Yaw, Pitch, Forward, Back, Left, Right, Attack]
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
            .map(|i| {
                format!("\"hotbar.{i}\" = {{ to = \"beep\", freq_hz = 440, duration_ms = 10 }}\n")
            })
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
        let e = ActionMap::from_file("/nonexistent/robot_car.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("reading action map /nonexistent/robot_car.toml:"),
            "{e}"
        );
    }

    #[test]
    fn minecraft_action_names_round_trip() {
        for (i, a) in MinecraftAction::ALL.into_iter().enumerate() {
            assert_eq!(a as usize, i);
            assert_eq!(MinecraftAction::from_name(a.name()), Some(a));
        }
        assert_eq!(MinecraftAction::from_name("use_"), None);
        assert!(MinecraftAction::Hotbar9.is_down(&with(|a| a.hotbar[8] = true)));
    }

    // --- execution on the in-memory mock car ---

    #[test]
    fn execute_runs_the_plan_in_order_on_the_mock_car() {
        use car_protocol::Msg;
        use firmware_bridge::{open_endpoint, CarConfig, Endpoint};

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
}
