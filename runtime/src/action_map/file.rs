//! Map files: the serde types whose fields are the file keys, and their validation into an
//! [`ActionMap`] (every error names the file and the key).

use super::*;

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
pub(super) enum Kind {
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
pub(super) struct RawAction {
    pub(super) to: Kind,
    pub(super) direction: Option<Direction>,
    pub(super) distance_m: Option<f64>,
    pub(super) freq_hz: Option<i64>,
    pub(super) duration_ms: Option<i64>,
    pub(super) scale: Option<f64>,
    pub(super) index: Option<i64>,
    pub(super) value: Option<f64>,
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
pub(super) struct Common {
    pub(super) origin: PathBuf,
    pub(super) camera_deadband_deg: f64,
    pub(super) pitch_masked: bool,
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
            ActionMap::RobotCar(m) => m.origin(),
            ActionMap::Dmlab(m) => m.origin(),
            ActionMap::Unreal(m) => m.origin(),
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
pub(super) fn validate_params(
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

pub(super) fn positive_scale(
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

pub(super) fn int_in(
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

pub(super) fn wrong_kind(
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
