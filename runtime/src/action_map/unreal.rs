//! An Unreal game's action (keys, mouse, camera).

use super::*;

/// The Unreal agent's action (the table's column: velocity, angular, viewport, pick).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnrealAction {
    pub velocity: f64,
    pub angular: f64,
    pub viewport: f64,
    pub pick: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum UnrealStep {
    Velocity { action: MinecraftAction, value: f64 },
    Pick { action: MinecraftAction },
    Angular { action: MinecraftAction, scale: f64 },
    Viewport { action: MinecraftAction, scale: f64 },
}

pub(super) fn unreal_step(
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
    pub(super) common: Common,
    pub(super) steps: Vec<UnrealStep>,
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
                    if down[action.index()] {
                        out.velocity += value;
                    }
                }
                UnrealStep::Pick { action } => out.pick |= down[action.index()],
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
