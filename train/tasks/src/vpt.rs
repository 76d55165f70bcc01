//! The simulator's [`Action`] and the VPT env action ([`export::vpt::EnvAction`], MineRL keys):
//! the same key set (tested), converted field by field. Controllers that drive a `TaskEnv`
//! and policies whose outputs are VPT classes meet here.

use export::vpt::EnvAction;
use voxel_sim::Action;

/// The VPT env action a simulator action is (camera `[pitch, yaw]` in degrees, as both use).
pub fn to_env(a: &Action) -> EnvAction {
    EnvAction {
        forward: a.forward,
        back: a.back,
        left: a.left,
        right: a.right,
        jump: a.jump,
        sneak: a.sneak,
        sprint: a.sprint,
        attack: a.attack,
        use_: a.use_,
        drop: a.drop,
        inventory: a.inventory,
        hotbar: a.hotbar,
        camera: a.camera,
    }
}

/// The simulator action of a VPT env action.
pub fn from_env(e: &EnvAction) -> Action {
    Action {
        forward: e.forward,
        back: e.back,
        left: e.left,
        right: e.right,
        jump: e.jump,
        sneak: e.sneak,
        sprint: e.sprint,
        attack: e.attack,
        use_: e.use_,
        drop: e.drop,
        inventory: e.inventory,
        hotbar: e.hotbar,
        camera: e.camera,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use export::vpt::{Button, EnvAction, BINARY_KEYS};

    /// Every key of the env action's JSON (MineRL names; `hotbar` expanded to `hotbar.N`).
    fn env_keys() -> Vec<String> {
        let v = serde_json::to_value(EnvAction::noop()).unwrap();
        let mut keys = Vec::new();
        for (k, val) in v.as_object().unwrap() {
            match (k.as_str(), val) {
                ("camera", _) => {}
                ("hotbar", serde_json::Value::Array(a)) => {
                    keys.extend((1..=a.len()).map(|i| format!("hotbar.{i}")))
                }
                _ => keys.push(k.clone()),
            }
        }
        keys
    }

    fn press(key: &str) -> EnvAction {
        let mut v = serde_json::to_value(EnvAction::noop()).unwrap();
        match key.strip_prefix("hotbar.") {
            Some(n) => v["hotbar"][n.parse::<usize>().unwrap() - 1] = true.into(),
            None => v[key] = true.into(),
        }
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn the_simulator_has_exactly_the_vpt_key_set() {
        let keys = env_keys();
        assert_eq!(keys.len(), 20, "{keys:?}");
        for k in BINARY_KEYS {
            assert!(
                keys.iter().any(|e| e == k.key()),
                "model key {k} is an env key"
            );
        }
        assert!(
            keys.iter().all(|k| Button::from_key(k).is_some()),
            "{keys:?}"
        );
        // Each key maps to its own simulator input, and back: a bijection of the key sets.
        let mut seen: Vec<Action> = Vec::new();
        for k in &keys {
            let e = press(k);
            let a = from_env(&e);
            assert_ne!(a, Action::noop(), "{k} reaches the simulator");
            assert!(!seen.contains(&a), "{k} is not merged with another key");
            assert_eq!(to_env(&a), e, "{k} round-trips");
            seen.push(a);
        }
        let cam = Action {
            camera: [-3.5, 7.25],
            ..Action::noop()
        };
        assert_eq!(from_env(&to_env(&cam)), cam);
        assert_eq!(from_env(&EnvAction::noop()), Action::noop());
    }
}
