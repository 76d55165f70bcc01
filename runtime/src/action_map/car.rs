//! The robot car's map: env action → [`CarPlan`] of car commands. Pure: running a plan on a
//! `CarLink` is the edge loop's job (`crate::edge::execute`).

use super::*;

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
pub(super) enum CarStep {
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

pub(super) fn car_step(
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
    pub(super) common: Common,
    pub(super) combine_translations: bool,
    pub(super) steps: Vec<CarStep>,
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
    pub(super) fn max_commands(&self) -> usize {
        use export::vpt::Button::{Back, Forward, Left, Right};
        use MinecraftAction::Button as B;
        let (mut n, mut fore_back, mut left_right, mut translation) = (0, false, false, false);
        for step in &self.steps {
            let counts = match *step {
                CarStep::Translate { .. } if self.combine_translations => {
                    !std::mem::replace(&mut translation, true)
                }
                CarStep::Translate {
                    action: B(Forward | Back),
                    ..
                } => !std::mem::replace(&mut fore_back, true),
                CarStep::Translate {
                    action: B(Left | Right),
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
                    if down[action.index()] {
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
                    } else if down[action.index()] {
                        plan.push(CarCommand::Translate { dx_m, dy_m });
                    }
                }
                CarStep::Beep {
                    action,
                    freq_hz,
                    duration_ms,
                } => {
                    if down[action.index()] {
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
