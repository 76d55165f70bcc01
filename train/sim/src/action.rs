//! The VPT / MineRL env action (Baker et al. 2022, "Video PreTraining", `minerl` 1.0 action
//! space): binary keys, nine hotbar keys and a camera delta in degrees.

/// One tick of input. Keys are "held during this tick".
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub jump: bool,
    pub sneak: bool,
    pub sprint: bool,
    /// Left mouse: mine the targeted block or hit the targeted mob.
    pub attack: bool,
    /// Right mouse: place the selected block against the targeted face.
    pub use_: bool,
    /// `Q`: drop one item from the selected slot.
    pub drop: bool,
    /// `E`: toggles the inventory screen on the press (rising edge); while it is open, movement,
    /// camera, attack and use are ignored, as when a screen is open in Minecraft.
    pub inventory: bool,
    /// `hotbar.1` … `hotbar.9`; the lowest pressed one selects its slot.
    pub hotbar: [bool; 9],
    /// `[pitch_delta, yaw_delta]` in degrees, applied before the tick (pitch + looks down).
    pub camera: [f32; 2],
}

impl Action {
    /// No keys, no camera motion.
    pub fn noop() -> Self {
        Self::default()
    }
    pub fn forward() -> Self {
        Action {
            forward: true,
            ..Self::default()
        }
    }
}
