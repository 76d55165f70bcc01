//! DeepMind Lab's 7-integer action.

use super::*;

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
pub(super) enum DmlabStep {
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

pub(super) fn dmlab_step(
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
    pub(super) common: Common,
    pub(super) steps: Vec<DmlabStep>,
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
                    if down[action.index()] {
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
