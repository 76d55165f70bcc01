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

use export::vpt::{Button, EnvAction, NUM_BUTTONS};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

mod car;
mod dmlab;
mod file;
mod unreal;

pub use car::*;
pub use dmlab::*;
pub use file::*;
pub use unreal::*;
// Shared between the submodules (and the tests), not public.
use car::car_step;
#[cfg(test)]
use car::CarStep;
use dmlab::dmlab_step;
use file::{int_in, positive_scale, validate_params, wrong_kind, Common, Kind, RawAction};
use unreal::unreal_step;

/// The shipped car map, the paper's "Robot Car" column with pitch enabled.
pub const ROBOT_CAR_TOML: &str = include_str!("../../../configs/action_maps/robot_car.toml");
/// The car map of the paper's experiment: as [`ROBOT_CAR_TOML`] with `pitch_masked = true`.
pub const ROBOT_CAR_NO_PITCH_TOML: &str =
    include_str!("../../../configs/action_maps/robot_car_no_pitch.toml");
/// The paper's "DeepMind Lab" column.
pub const DMLAB_TOML: &str = include_str!("../../../configs/action_maps/dmlab.toml");
/// The paper's "Unreal" column.
pub const UNREAL_TOML: &str = include_str!("../../../configs/action_maps/unreal.toml");

// ---------------------------------------------------------------------------------------------
// Minecraft actions
// ---------------------------------------------------------------------------------------------

/// Number of [`MinecraftAction`]s.
pub const NUM_MINECRAFT_ACTIONS: usize = NUM_BUTTONS + 2;

/// A Minecraft action a map can name: an env button (the VPT key set, [`Button`]) or one of
/// the two camera axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MinecraftAction {
    Button(Button),
    /// `camera[1]`, degrees, `+` = turn right.
    Yaw,
    /// `camera[0]`, degrees, `+` = look down.
    Pitch,
}

impl MinecraftAction {
    /// All actions: the buttons in [`Button::ALL`] order, then yaw and pitch;
    /// `ALL[a.index()] == a`.
    pub const ALL: [MinecraftAction; NUM_MINECRAFT_ACTIONS] = {
        let mut all = [MinecraftAction::Yaw; NUM_MINECRAFT_ACTIONS];
        let mut i = 0;
        while i < NUM_BUTTONS {
            all[i] = MinecraftAction::Button(Button::ALL[i]);
            i += 1;
        }
        all[NUM_BUTTONS + 1] = MinecraftAction::Pitch;
        all
    };

    /// Position in [`MinecraftAction::ALL`].
    pub const fn index(self) -> usize {
        match self {
            MinecraftAction::Button(b) => b as usize,
            MinecraftAction::Yaw => NUM_BUTTONS,
            MinecraftAction::Pitch => NUM_BUTTONS + 1,
        }
    }

    /// The name in map files (the MineRL key; `yaw`/`pitch` for the camera axes).
    pub const fn name(self) -> &'static str {
        match self {
            MinecraftAction::Button(b) => b.key(),
            MinecraftAction::Yaw => "yaw",
            MinecraftAction::Pitch => "pitch",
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
        match self {
            MinecraftAction::Button(b) => a.button(b),
            MinecraftAction::Yaw | MinecraftAction::Pitch => false,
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
    let mut down = [false; NUM_MINECRAFT_ACTIONS];
    for act in MinecraftAction::ALL {
        down[act.index()] = act.is_down(a);
    }
    for pair in [
        [Button::Forward, Button::Back],
        [Button::Left, Button::Right],
    ] {
        if pair.iter().all(|&b| a.button(b)) {
            for b in pair {
                down[b as usize] = false;
            }
        }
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
    // The io error is the `source`, printed by the error chain; not repeated here.
    #[error("reading action map {path}")]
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

#[cfg(test)]
mod tests;
