//! Car configuration (`configs/car/*.toml`): serde structs whose fields are the file keys,
//! validated once into [`CarConfig`].

use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The default car, embedded so the binaries run without a config file.
pub const DEFAULT_CAR_TOML: &str = include_str!("../../configs/car/default.toml");

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    pub wheel_radius_m: f64,
    pub wheel_separation_x_m: f64,
    pub wheel_separation_y_m: f64,
    pub camera_height_m: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    pub max_vx_m_s: f64,
    pub max_vy_m_s: f64,
    pub max_wz_rad_s: f64,
    pub max_wheel_rad_s: f64,
    pub max_wheel_accel_rad_s2: f64,
    pub camera_pitch_min_deg: f64,
    pub camera_pitch_max_deg: f64,
    pub camera_pitch_rate_deg_s: f64,
    pub max_move_m: f64,
    pub max_rotate_deg: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    pub translate_speed_m_s: f64,
    pub translate_accel_m_s2: f64,
    pub rotate_speed_deg_s: f64,
    pub rotate_accel_deg_s2: f64,
    pub translate_tolerance_m: f64,
    pub rotate_tolerance_deg: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    pub time_constant_s: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    pub watchdog_timeout_ms: u32,
    pub control_period_ms: u32,
    pub telemetry_period_ms: u32,
    pub heartbeat_period_ms: u32,
    pub link_loss_timeout_ms: u32,
    pub ack_timeout_ms: u32,
    pub max_retries: u32,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Battery {
    pub full_mv: u16,
    pub low_mv: u16,
}

/// A validated car description.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CarConfig {
    pub geometry: Geometry,
    pub limits: Limits,
    pub motion: Motion,
    pub motor: Motor,
    pub safety: Safety,
    pub battery: Battery,
}

/// Why a car config was refused. Names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    // The io error is the `source`, printed by the error chain; not repeated here.
    #[error("reading car config {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parsing car config {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("car config {path}: key `{key}` is {got}, expected {expected}")]
    Invalid {
        path: PathBuf,
        key: &'static str,
        expected: &'static str,
        got: String,
    },
}

impl CarConfig {
    /// The embedded default car.
    pub fn embedded_default() -> Self {
        Self::from_toml_str(
            DEFAULT_CAR_TOML,
            Path::new("<embedded configs/car/default.toml>"),
        )
        .expect("the embedded car config is valid (tested)")
    }

    /// Load and validate a TOML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.into(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parse and validate; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ConfigError> {
        let cfg: CarConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.into(),
            message: e.to_string(),
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let positive = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    path: path.into(),
                    key,
                    expected: "a finite number > 0",
                    got: v.to_string(),
                })
            }
        };
        let g = &self.geometry;
        positive("geometry.wheel_radius_m", g.wheel_radius_m)?;
        positive("geometry.wheel_separation_x_m", g.wheel_separation_x_m)?;
        positive("geometry.wheel_separation_y_m", g.wheel_separation_y_m)?;
        positive("geometry.camera_height_m", g.camera_height_m)?;
        let l = &self.limits;
        positive("limits.max_vx_m_s", l.max_vx_m_s)?;
        positive("limits.max_vy_m_s", l.max_vy_m_s)?;
        positive("limits.max_wz_rad_s", l.max_wz_rad_s)?;
        positive("limits.max_wheel_rad_s", l.max_wheel_rad_s)?;
        positive("limits.max_wheel_accel_rad_s2", l.max_wheel_accel_rad_s2)?;
        positive("limits.camera_pitch_rate_deg_s", l.camera_pitch_rate_deg_s)?;
        positive("limits.max_move_m", l.max_move_m)?;
        positive("limits.max_rotate_deg", l.max_rotate_deg)?;
        if !(l.camera_pitch_min_deg.is_finite()
            && l.camera_pitch_max_deg.is_finite()
            && l.camera_pitch_min_deg < l.camera_pitch_max_deg)
        {
            return Err(ConfigError::Invalid {
                path: path.into(),
                key: "limits.camera_pitch_min_deg",
                expected: "finite and below limits.camera_pitch_max_deg",
                got: format!(
                    "{} (max {})",
                    l.camera_pitch_min_deg, l.camera_pitch_max_deg
                ),
            });
        }
        let m = &self.motion;
        positive("motion.translate_speed_m_s", m.translate_speed_m_s)?;
        positive("motion.translate_accel_m_s2", m.translate_accel_m_s2)?;
        positive("motion.rotate_speed_deg_s", m.rotate_speed_deg_s)?;
        positive("motion.rotate_accel_deg_s2", m.rotate_accel_deg_s2)?;
        positive("motion.translate_tolerance_m", m.translate_tolerance_m)?;
        positive("motion.rotate_tolerance_deg", m.rotate_tolerance_deg)?;
        positive("motor.time_constant_s", self.motor.time_constant_s)?;
        let s = &self.safety;
        let nonzero = |key: &'static str, v: u32| {
            if v > 0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    path: path.into(),
                    key,
                    expected: "an integer > 0",
                    got: v.to_string(),
                })
            }
        };
        nonzero("safety.watchdog_timeout_ms", s.watchdog_timeout_ms)?;
        nonzero("safety.control_period_ms", s.control_period_ms)?;
        nonzero("safety.telemetry_period_ms", s.telemetry_period_ms)?;
        nonzero("safety.heartbeat_period_ms", s.heartbeat_period_ms)?;
        nonzero("safety.link_loss_timeout_ms", s.link_loss_timeout_ms)?;
        nonzero("safety.ack_timeout_ms", s.ack_timeout_ms)?;
        if s.watchdog_timeout_ms > u16::MAX as u32 {
            return Err(ConfigError::Invalid {
                path: path.into(),
                key: "safety.watchdog_timeout_ms",
                expected: "at most 65535 (it travels as u16 in HelloAck)",
                got: s.watchdog_timeout_ms.to_string(),
            });
        }
        // A heartbeat period at or above the watchdog timeout would stop an idle, healthy link.
        if s.heartbeat_period_ms * 2 > s.watchdog_timeout_ms {
            return Err(ConfigError::Invalid {
                path: path.into(),
                key: "safety.heartbeat_period_ms",
                expected: "at most half of safety.watchdog_timeout_ms",
                got: format!(
                    "{} (watchdog {})",
                    s.heartbeat_period_ms, s.watchdog_timeout_ms
                ),
            });
        }
        if s.control_period_ms >= s.watchdog_timeout_ms {
            return Err(ConfigError::Invalid {
                path: path.into(),
                key: "safety.control_period_ms",
                expected: "below safety.watchdog_timeout_ms",
                got: s.control_period_ms.to_string(),
            });
        }
        if self.battery.low_mv >= self.battery.full_mv {
            return Err(ConfigError::Invalid {
                path: path.into(),
                key: "battery.low_mv",
                expected: "below battery.full_mv",
                got: self.battery.low_mv.to_string(),
            });
        }
        Ok(())
    }

    pub fn control_period(&self) -> Duration {
        Duration::from_millis(self.safety.control_period_ms as u64)
    }

    pub fn watchdog_timeout(&self) -> Duration {
        Duration::from_millis(self.safety.watchdog_timeout_ms as u64)
    }

    /// Set the watchdog timeout (e.g. from a CLI flag), re-validating.
    pub fn with_watchdog_ms(mut self, ms: u32) -> Result<Self, ConfigError> {
        self.safety.watchdog_timeout_ms = ms;
        self.validate(Path::new("<command line --watchdog-ms>"))?;
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_valid() {
        let c = CarConfig::embedded_default();
        assert_eq!(c.safety.watchdog_timeout_ms, 300);
    }

    #[test]
    fn bad_value_names_file_and_key() {
        let text = DEFAULT_CAR_TOML.replace("wheel_radius_m = 0.04", "wheel_radius_m = -1.0");
        let err = CarConfig::from_toml_str(&text, Path::new("configs/car/bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("configs/car/bad.toml")
                && err.contains("geometry.wheel_radius_m")
                && err.contains("> 0"),
            "{err}"
        );
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let text = DEFAULT_CAR_TOML.replace("[motor]", "[motor]\ntime_constnat_s = 1.0");
        let err = CarConfig::from_toml_str(&text, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("x.toml") && err.contains("time_constnat_s"),
            "{err}"
        );
    }

    #[test]
    fn missing_key_is_named() {
        let text = DEFAULT_CAR_TOML.replace("max_retries = 25", "");
        let err = CarConfig::from_toml_str(&text, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_retries"), "{err}");
    }

    #[test]
    fn heartbeat_slower_than_watchdog_is_rejected() {
        let err = CarConfig::embedded_default()
            .with_watchdog_ms(80)
            .unwrap_err()
            .to_string();
        assert!(err.contains("safety.heartbeat_period_ms"), "{err}");
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = CarConfig::from_file("/nonexistent/car.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/car.toml"), "{err}");
    }
}
