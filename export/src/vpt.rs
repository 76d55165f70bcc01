//! The VPT action space, as ROCKET-2 uses it through MineStudio: the environment's action
//! ([`EnvAction`]), the policy's two categorical outputs ([`AgentAction`]: 8641 button classes,
//! 121 camera classes), the conversions both ways, and decoding of the head's log-probabilities
//! (greedy, seeded Gumbel-max sampling, classifier-free guidance). Pure `std`, no allocation.
//!
//! # Sources
//!
//! * `minestudio/utils/vpt_lib/action_mapping.py` (CraftJarvis/MineStudio; identical in
//!   openai/Video-Pre-Training `lib/action_mapping.py`), class `CameraHierarchicalMapping` with
//!   `n_camera_bins = 11`.
//! * `minestudio/utils/vpt_lib/actions.py` (`Buttons`, `CameraQuantizer`, `ActionTransformer`),
//!   configured by `minestudio/simulator/entry.py` `CameraConfig`: `camera_binsize = 2`,
//!   `camera_maxval = 10`, `camera_mu = 10.0`, `camera_quantization_scheme = "mu_law"`.
//!   `MinecraftSim.agent_action_to_env_action` is `to_factored` then `policy2env`;
//!   `env_action_to_agent_action` is `env2policy` then `from_factored`.
//! * `minestudio/utils/vpt_lib/action_head.py`, `CategoricalActionHead` (`forward`,
//!   `vanilla_sample`).
//! * CraftJarvis/ROCKET-2 `cfg_wrapper.py` (`CFGWrapper`) and `model.py` (`BINARY_KEYS`,
//!   `ActionEmbeddingLayer`).
//!
//! # Facts pinned here
//!
//! **Button classes.** The joint index is `itertools.product` over the groups, in this order,
//! first group outermost (most significant), each group's option 0 being `"none"`:
//!
//! ```text
//! group         options                         stride
//! hotbar        none, hotbar.1 .. hotbar.9      864
//! fore_back     none, forward, back             288
//! left_right    none, left, right                96
//! sprint_sneak  none, sprint, sneak              32
//! use           none, use                        16
//! drop          none, drop                        8
//! attack        none, attack                      4
//! jump          none, jump                        2
//! camera        none, camera    (meta-button)     1
//! ```
//!
//! That is 10·3·3·3·2⁵ = 8640 combinations, plus one extra class `"inventory"` at index 8640,
//! so [`BUTTON_CLASSES`] = 8641. All-`none` (index 0) is the reference's null action.
//!
//! **Env → agent** (`from_factored`):
//! * forward+back both pressed means neither; left+right both pressed means neither;
//! * when several buttons of one group are pressed the one *later* in the group wins
//!   (hotbar.9 over hotbar.1, sneak over sprint);
//! * the camera meta-button is on iff the quantized camera is not (null bin, null bin);
//! * if `inventory` is pressed the class is 8640 regardless of every other button, and the
//!   camera class is forced to the null class 60.
//!
//! **Agent → env** (`to_factored` + `policy2env`):
//! * a combination sets exactly its chosen buttons; if its camera meta-button is off the camera
//!   bins are forced to the null bin, so the camera is exactly 0°;
//! * class 8640 sets `inventory` only, and its camera meta is *not* forced off
//!   (`BUTTON_IDX_TO_CAMERA_META_OFF[8640]` stays `False`), so the camera head's class passes
//!   through; we follow that.
//!
//! **Camera classes.** `camera_x`/`camera_y` in the reference are simply factored camera
//! components 0 and 1, and the env camera is `[pitch, yaw]`, so
//! `class = pitch_bin * 11 + yaw_bin` (product order: component 0 outermost) and the null
//! class is `5 * 11 + 5 = 60`.
//!
//! **Camera quantizer** (per axis, in degrees; maxval `M = 10`, binsize 2, `mu = 10`):
//!
//! ```text
//! encode:  x = clip(deg, -M, M) / M
//!          v = M · sign(x) · ln(1 + mu·|x|) / ln(1 + mu)
//!          bin = round((v + M) / 2)                      numpy round: ties to even
//! decode:  x = (2·bin - M) / M
//!          deg = M · sign(x) · (1/mu) · ((1 + mu)^|x| - 1)   = sign(x)·(11^|x| - 1)
//! ```
//!
//! Bin centres in degrees (see [`CAMERA_BIN_CENTRES`]): −10, −5.8095, −3.2154, −1.6095,
//! −0.6154, 0, 0.6154, 1.6095, 3.2154, 5.8095, 10. Anything beyond ±10° saturates to bin 0 or 10.
//!
//! **Decoding.** The head's `forward` returns `log_softmax(logits / temperature)` (temperature
//! 1.0 in ROCKET-2; the nucleus sampler is commented out there). `vanilla_sample` takes
//! `argmax(logits)` when deterministic, otherwise `argmax(log_softmax(logits) - ln(-ln(u)))`
//! with `u ~ U[0, 1)` (and `u == 1` replaced by 0.999). `torch.argmax` returns the first
//! maximal index on ties.
//!
//! **Classifier-free guidance.** `CFGWrapper.get_action` (k = `cfg_coef`, 1.0 by default in
//! `launch.py`) mixes the *log-probabilities* of the conditioned pass and of a pass with zeroed
//! goal image/mask and `obj_id = -1`: `(1 + k)·cond − k·uncond`, and hands the result straight to
//! `pi_head.sample`. It does **not** re-normalize; `vanilla_sample`'s own `log_softmax` (only on
//! the stochastic path) shifts every entry by one constant, which changes neither the argmax nor
//! the Gumbel-max draw, so [`cfg_mix`] does not re-normalize either.
//!
//! **Previous-action embedding.** ROCKET-2 embeds the previous *env* action: a linear layer on
//! the raw camera `[pitch, yaw]` in degrees plus one `Embedding(2, H)` per key of
//! [`BINARY_KEYS`] (module `act_<key with _>`, env key with `.`); `drop` is not embedded.
//!
//! # Where the reference is not injective
//!
//! `env_to_agent(agent_to_env(a)) == a.canonical()`, which differs from `a` exactly when
//! * the camera meta-button is off and the camera class is not 60 (the class is ignored),
//! * the meta-button is on but the camera class is 60 (a null move reads back as meta off),
//! * the class is inventory (8640) and the camera class is not 60 (read back as 60).
//!
//! With the null camera class every button class comes back, up to the meta-button bit.
//!
//! # Numerics
//!
//! The quantizer runs in `f64` like numpy does on the integer bins coming out of the policy.
//! The env camera is stored as `f32` (what the model's `.float()` sees). A NaN camera
//! component, for which the reference's integer cast is undefined, quantizes to the null bin.

/// An env button: the VPT (MineRL) button set, defined once. The model config, the graphs,
/// the action maps, the recordings and the simulator's key-set test all read it from here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Button {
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
}

/// Number of env buttons.
pub const NUM_BUTTONS: usize = 20;

impl Button {
    /// Every button, in MineRL's order; `ALL[b as usize] == b`.
    pub const ALL: [Button; NUM_BUTTONS] = {
        use Button::*;
        [
            Forward, Back, Left, Right, Jump, Sneak, Sprint, Attack, Use, Drop, Inventory, Hotbar1,
            Hotbar2, Hotbar3, Hotbar4, Hotbar5, Hotbar6, Hotbar7, Hotbar8, Hotbar9,
        ]
    };

    /// The env key (MineRL's name): `forward`, …, `use`, `drop`, `inventory`, `hotbar.1`, ….
    pub const fn key(self) -> &'static str {
        use Button::*;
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
        }
    }

    pub fn from_key(key: &str) -> Option<Button> {
        Button::ALL.into_iter().find(|b| b.key() == key)
    }

    /// `Some(i)` for `hotbar.{i+1}`.
    pub const fn hotbar_slot(self) -> Option<usize> {
        let i = self as usize;
        if i >= Button::Hotbar1 as usize {
            Some(i - Button::Hotbar1 as usize)
        } else {
            None
        }
    }

    /// The suffix of its previous-action embedding module, `binary_layers.act_<suffix>`: the
    /// key with `.` spelled `_` (ROCKET-2 `model.py`).
    pub fn module_suffix(self) -> String {
        self.key().replace('.', "_")
    }
}

impl std::fmt::Display for Button {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

/// Number of buttons the ROCKET-2 previous-action embedding reads.
pub const NUM_BINARY_KEYS: usize = 19;

/// The buttons of the previous-action embedding, in the order of ROCKET-2 `model.py`
/// `BINARY_KEYS` (every button but `drop`).
pub const BINARY_KEYS: [Button; NUM_BINARY_KEYS] = {
    use Button::*;
    [
        Forward, Back, Left, Right, Inventory, Sprint, Sneak, Jump, Attack, Use, Hotbar1, Hotbar2,
        Hotbar3, Hotbar4, Hotbar5, Hotbar6, Hotbar7, Hotbar8, Hotbar9,
    ]
};

/// Camera clip value in degrees (`camera_maxval`).
pub const CAMERA_MAXVAL: f64 = 10.0;
/// Width of a bin in the mu-law encoded domain (`camera_binsize`).
pub const CAMERA_BINSIZE: f64 = 2.0;
/// Mu-law curvature (`camera_mu`).
pub const CAMERA_MU: f64 = 10.0;
/// Bins per camera axis: `2 * maxval / binsize + 1`.
pub const CAMERA_BINS: usize = 11;
/// The bin of a 0° move.
pub const CAMERA_NULL_BIN: u8 = 5;
/// Joint camera classes: `CAMERA_BINS²`.
pub const CAMERA_CLASSES: usize = CAMERA_BINS * CAMERA_BINS;
/// The camera class of (null bin, null bin).
pub const NULL_CAMERA_CLASS: u8 = 60;

/// Degree value of each camera bin: `sign(x)·(11^|x| − 1)` with `x = (bin − 5)/5`.
pub const CAMERA_BIN_CENTRES: [f64; CAMERA_BINS] = [
    -10.0,
    -5.809_483_127_522_302,
    -3.215_369_133_091_900_5,
    -1.609_498_635_278_873_4,
    -0.615_394_266_202_178_1,
    0.0,
    0.615_394_266_202_178_1,
    1.609_498_635_278_873_4,
    3.215_369_133_091_900_5,
    5.809_483_127_522_302,
    10.0,
];

/// Joint button classes: 8640 combinations plus `inventory`.
pub const BUTTON_CLASSES: usize = 8641;
/// The all-`none` combination, the reference's null action.
pub const NOOP_BUTTON: u16 = 0;
/// The single extra class that means "inventory, nothing else".
pub const INVENTORY_BUTTON: u16 = 8640;

/// Option counts of the button groups, outermost first (see the module header).
const GROUP_SIZES: [u16; 9] = [10, 3, 3, 3, 2, 2, 2, 2, 2];

/// The environment's action dict (MineRL keys). `camera` is `[pitch, yaw]` in degrees.
/// Serialized with the MineRL key names (`use` for `use_`): the recording's `env_action`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnvAction {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub jump: bool,
    pub sneak: bool,
    pub sprint: bool,
    pub attack: bool,
    /// Env key `use`.
    #[serde(rename = "use")]
    pub use_: bool,
    pub drop: bool,
    pub inventory: bool,
    /// `hotbar[i]` is env key `hotbar.{i+1}`.
    pub hotbar: [bool; 9],
    /// `[pitch, yaw]` in degrees.
    pub camera: [f32; 2],
}

impl EnvAction {
    /// Nothing pressed, camera still. This is also MineStudio's previous action after reset.
    pub const fn noop() -> Self {
        Self {
            forward: false,
            back: false,
            left: false,
            right: false,
            jump: false,
            sneak: false,
            sprint: false,
            attack: false,
            use_: false,
            drop: false,
            inventory: false,
            hotbar: [false; 9],
            camera: [0.0, 0.0],
        }
    }

    /// The buttons in [`BINARY_KEYS`] order as 0/1, the indices into the
    /// `binary_layers.act_*` embedding tables.
    pub fn binary_values(&self) -> [i64; NUM_BINARY_KEYS] {
        BINARY_KEYS.map(|b| i64::from(self.button(b)))
    }

    /// Whether `b` is down.
    pub fn button(&self, b: Button) -> bool {
        *self.button_ref(b)
    }

    /// Press or release `b`.
    pub fn set_button(&mut self, b: Button, down: bool) {
        *self.button_mut(b) = down;
    }

    fn button_ref(&self, b: Button) -> &bool {
        use Button::*;
        match b {
            Forward => &self.forward,
            Back => &self.back,
            Left => &self.left,
            Right => &self.right,
            Jump => &self.jump,
            Sneak => &self.sneak,
            Sprint => &self.sprint,
            Attack => &self.attack,
            Use => &self.use_,
            Drop => &self.drop,
            Inventory => &self.inventory,
            Hotbar1 | Hotbar2 | Hotbar3 | Hotbar4 | Hotbar5 | Hotbar6 | Hotbar7 | Hotbar8
            | Hotbar9 => &self.hotbar[b as usize - Hotbar1 as usize],
        }
    }

    fn button_mut(&mut self, b: Button) -> &mut bool {
        use Button::*;
        match b {
            Forward => &mut self.forward,
            Back => &mut self.back,
            Left => &mut self.left,
            Right => &mut self.right,
            Jump => &mut self.jump,
            Sneak => &mut self.sneak,
            Sprint => &mut self.sprint,
            Attack => &mut self.attack,
            Use => &mut self.use_,
            Drop => &mut self.drop,
            Inventory => &mut self.inventory,
            Hotbar1 | Hotbar2 | Hotbar3 | Hotbar4 | Hotbar5 | Hotbar6 | Hotbar7 | Hotbar8
            | Hotbar9 => &mut self.hotbar[b as usize - Hotbar1 as usize],
        }
    }
}

impl Default for EnvAction {
    fn default() -> Self {
        Self::noop()
    }
}

// ---------------------------------------------------------------------------------------------
// Camera quantizer
// ---------------------------------------------------------------------------------------------

/// `np.sign`: 0 at 0 (Rust's `signum` gives 1 there).
fn np_sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Quantize one camera axis (degrees) to its bin, 0..=10, mu-law as `CameraQuantizer.discretize`.
pub fn camera_to_bin(deg: f32) -> u8 {
    let deg = f64::from(deg);
    if deg.is_nan() {
        return CAMERA_NULL_BIN;
    }
    let x = deg.clamp(-CAMERA_MAXVAL, CAMERA_MAXVAL) / CAMERA_MAXVAL;
    let v =
        np_sign(x) * ((1.0 + CAMERA_MU * x.abs()).ln() / (1.0 + CAMERA_MU).ln()) * CAMERA_MAXVAL;
    let bin = ((v + CAMERA_MAXVAL) / CAMERA_BINSIZE).round_ties_even();
    // The clip keeps `bin` in 0..=10; the clamp only guards the cast.
    bin.clamp(0.0, (CAMERA_BINS - 1) as f64) as u8
}

/// Degree value of a camera bin, `CameraQuantizer.undiscretize`, in `f64`.
///
/// # Panics
/// If `bin > 10`.
pub fn bin_to_camera_f64(bin: u8) -> f64 {
    assert!(
        usize::from(bin) < CAMERA_BINS,
        "camera bin {bin} out of range"
    );
    let x = (f64::from(bin) * CAMERA_BINSIZE - CAMERA_MAXVAL) / CAMERA_MAXVAL;
    np_sign(x) * (1.0 / CAMERA_MU) * ((1.0 + CAMERA_MU).powf(x.abs()) - 1.0) * CAMERA_MAXVAL
}

/// Degree value of a camera bin as the env (and the prev-action embedding) sees it.
///
/// # Panics
/// If `bin > 10`.
pub fn bin_to_camera(bin: u8) -> f32 {
    bin_to_camera_f64(bin) as f32
}

/// Joint camera class of a (pitch bin, yaw bin) pair: `pitch_bin * 11 + yaw_bin`.
///
/// # Panics
/// If either bin is above 10.
pub fn camera_class(pitch_bin: u8, yaw_bin: u8) -> u8 {
    assert!(
        usize::from(pitch_bin) < CAMERA_BINS && usize::from(yaw_bin) < CAMERA_BINS,
        "camera bins ({pitch_bin}, {yaw_bin}) out of range"
    );
    pitch_bin * CAMERA_BINS as u8 + yaw_bin
}

/// Inverse of [`camera_class`]: `(pitch_bin, yaw_bin)`.
///
/// # Panics
/// If `class >= 121`.
pub fn camera_bins(class: u8) -> (u8, u8) {
    assert!(
        usize::from(class) < CAMERA_CLASSES,
        "camera class {class} out of range"
    );
    (class / CAMERA_BINS as u8, class % CAMERA_BINS as u8)
}

// ---------------------------------------------------------------------------------------------
// Button classes
// ---------------------------------------------------------------------------------------------

/// Group `fore_back`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ForeBack {
    #[default]
    None,
    Forward,
    Back,
}

/// Group `left_right`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum LeftRight {
    #[default]
    None,
    Left,
    Right,
}

/// Group `sprint_sneak`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum SprintSneak {
    #[default]
    None,
    Sprint,
    Sneak,
}

/// One of the 8640 button combinations (everything but the inventory class).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ButtonCombo {
    /// 0 = none, `n` in 1..=9 = `hotbar.n`.
    pub hotbar: u8,
    pub fore_back: ForeBack,
    pub left_right: LeftRight,
    pub sprint_sneak: SprintSneak,
    pub use_: bool,
    pub drop: bool,
    pub attack: bool,
    pub jump: bool,
    /// The camera meta-button: whether the camera head's class is applied.
    pub camera: bool,
}

/// A decoded button class.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ButtonChoice {
    Combo(ButtonCombo),
    /// Class 8640.
    Inventory,
}

impl ButtonCombo {
    /// Option index within each group, outermost group first.
    fn digits(&self) -> [u16; 9] {
        [
            u16::from(self.hotbar),
            self.fore_back as u16,
            self.left_right as u16,
            self.sprint_sneak as u16,
            u16::from(self.use_),
            u16::from(self.drop),
            u16::from(self.attack),
            u16::from(self.jump),
            u16::from(self.camera),
        ]
    }

    /// Joint index, 0..8640.
    ///
    /// # Panics
    /// If `hotbar > 9`.
    pub fn index(&self) -> u16 {
        assert!(self.hotbar <= 9, "hotbar {} out of range", self.hotbar);
        self.digits()
            .iter()
            .zip(GROUP_SIZES)
            .fold(0, |acc, (&d, size)| acc * size + d)
    }

    /// Inverse of [`ButtonCombo::index`]; `None` for 8640 and above.
    pub fn from_index(index: u16) -> Option<Self> {
        if index >= INVENTORY_BUTTON {
            return None;
        }
        let mut digits = [0u16; 9];
        let mut rest = index;
        for (d, size) in digits.iter_mut().zip(GROUP_SIZES).rev() {
            *d = rest % size;
            rest /= size;
        }
        let [hotbar, fb, lr, ss, use_, drop, attack, jump, camera] = digits;
        Some(Self {
            hotbar: hotbar as u8,
            fore_back: [ForeBack::None, ForeBack::Forward, ForeBack::Back][usize::from(fb)],
            left_right: [LeftRight::None, LeftRight::Left, LeftRight::Right][usize::from(lr)],
            sprint_sneak: [SprintSneak::None, SprintSneak::Sprint, SprintSneak::Sneak]
                [usize::from(ss)],
            use_: use_ == 1,
            drop: drop == 1,
            attack: attack == 1,
            jump: jump == 1,
            camera: camera == 1,
        })
    }
}

impl ButtonChoice {
    /// Joint index, 0..8641.
    pub fn index(&self) -> u16 {
        match self {
            Self::Combo(c) => c.index(),
            Self::Inventory => INVENTORY_BUTTON,
        }
    }

    /// Decode a joint index; `None` if `index >= 8641`.
    pub fn from_index(index: u16) -> Option<Self> {
        match index {
            INVENTORY_BUTTON => Some(Self::Inventory),
            _ => ButtonCombo::from_index(index).map(Self::Combo),
        }
    }

    /// Whether the camera head's class is applied with this button class: a combination's
    /// camera meta-button, and always for the inventory class (the reference leaves its
    /// camera meta "on").
    pub fn applies_camera(&self) -> bool {
        match self {
            Self::Combo(c) => c.camera,
            Self::Inventory => true,
        }
    }
}

/// The policy's two categorical outputs (serialized as the recording's `agent_action`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct AgentAction {
    /// Joint button class, 0..8641.
    pub buttons: u16,
    /// Joint camera class, 0..121 (`pitch_bin * 11 + yaw_bin`).
    pub camera: u8,
}

impl AgentAction {
    /// Null buttons and the null camera class.
    pub const fn noop() -> Self {
        Self {
            buttons: NOOP_BUTTON,
            camera: NULL_CAMERA_CLASS,
        }
    }

    /// Both classes in range.
    pub fn is_valid(&self) -> bool {
        usize::from(self.buttons) < BUTTON_CLASSES && usize::from(self.camera) < CAMERA_CLASSES
    }

    /// The representative that `env_to_agent(agent_to_env(self))` returns (see the module
    /// header): the camera class is 60 unless the meta-button is on, and the meta-button is off
    /// when the camera class is 60; inventory reads back with camera 60.
    ///
    /// # Panics
    /// If the action is not [valid](Self::is_valid).
    pub fn canonical(&self) -> Self {
        assert!(self.is_valid(), "invalid agent action {self:?}");
        match ButtonChoice::from_index(self.buttons).expect("checked above") {
            ButtonChoice::Inventory => Self {
                buttons: INVENTORY_BUTTON,
                camera: NULL_CAMERA_CLASS,
            },
            ButtonChoice::Combo(mut c) => {
                let camera = if c.camera {
                    self.camera
                } else {
                    NULL_CAMERA_CLASS
                };
                c.camera = camera != NULL_CAMERA_CLASS;
                Self {
                    buttons: c.index(),
                    camera,
                }
            }
        }
    }
}

impl Default for AgentAction {
    fn default() -> Self {
        Self::noop()
    }
}

/// `CameraHierarchicalMapping.to_factored` then `ActionTransformer.policy2env`.
///
/// # Panics
/// If the action is not [valid](AgentAction::is_valid).
pub fn agent_to_env(action: &AgentAction) -> EnvAction {
    let (pitch_bin, yaw_bin) = camera_bins(action.camera);
    let moved = [bin_to_camera(pitch_bin), bin_to_camera(yaw_bin)];
    let mut env = EnvAction::noop();
    let choice = ButtonChoice::from_index(action.buttons).expect("button class out of range");
    if choice.applies_camera() {
        env.camera = moved;
    }
    match choice {
        ButtonChoice::Inventory => env.inventory = true,
        ButtonChoice::Combo(c) => {
            if let Some(slot) = usize::from(c.hotbar).checked_sub(1) {
                env.hotbar[slot] = true;
            }
            env.forward = c.fore_back == ForeBack::Forward;
            env.back = c.fore_back == ForeBack::Back;
            env.left = c.left_right == LeftRight::Left;
            env.right = c.left_right == LeftRight::Right;
            env.sprint = c.sprint_sneak == SprintSneak::Sprint;
            env.sneak = c.sprint_sneak == SprintSneak::Sneak;
            env.use_ = c.use_;
            env.drop = c.drop;
            env.attack = c.attack;
            env.jump = c.jump;
        }
    }
    env
}

/// `ActionTransformer.env2policy` then `CameraHierarchicalMapping.from_factored`.
pub fn env_to_agent(env: &EnvAction) -> AgentAction {
    if env.inventory {
        return AgentAction {
            buttons: INVENTORY_BUTTON,
            camera: NULL_CAMERA_CLASS,
        };
    }
    let pitch_bin = camera_to_bin(env.camera[0]);
    let yaw_bin = camera_to_bin(env.camera[1]);
    let camera = camera_class(pitch_bin, yaw_bin);
    // Later in the group wins: the highest pressed hotbar slot.
    let hotbar = env
        .hotbar
        .iter()
        .rposition(|&b| b)
        .map_or(0, |i| i as u8 + 1);
    let fore_back = match (env.forward, env.back) {
        (true, false) => ForeBack::Forward,
        (false, true) => ForeBack::Back,
        _ => ForeBack::None,
    };
    let left_right = match (env.left, env.right) {
        (true, false) => LeftRight::Left,
        (false, true) => LeftRight::Right,
        _ => LeftRight::None,
    };
    // No mutual-press rule for this group, so sneak (later) beats sprint.
    let sprint_sneak = if env.sneak {
        SprintSneak::Sneak
    } else if env.sprint {
        SprintSneak::Sprint
    } else {
        SprintSneak::None
    };
    let combo = ButtonCombo {
        hotbar,
        fore_back,
        left_right,
        sprint_sneak,
        use_: env.use_,
        drop: env.drop,
        attack: env.attack,
        jump: env.jump,
        camera: camera != NULL_CAMERA_CLASS,
    };
    AgentAction {
        buttons: combo.index(),
        camera,
    }
}

// ---------------------------------------------------------------------------------------------
// Decoding the heads
// ---------------------------------------------------------------------------------------------

/// `torch.argmax` over one row: the first maximal index; a NaN counts as the maximum.
///
/// # Panics
/// If `values` is empty.
pub fn argmax(values: &[f32]) -> usize {
    assert!(!values.is_empty(), "argmax of an empty slice");
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        let b = values[best];
        if !b.is_nan() && (v > b || v.is_nan()) {
            best = i;
        }
    }
    best
}

fn check_head_lengths(buttons_logp: &[f32], camera_logp: &[f32]) {
    assert_eq!(buttons_logp.len(), BUTTON_CLASSES, "buttons head length");
    assert_eq!(camera_logp.len(), CAMERA_CLASSES, "camera head length");
}

/// Deterministic decoding (`vanilla_sample(deterministic=True)`): argmax of each head.
///
/// # Panics
/// If the slices are not 8641 and 121 long.
pub fn greedy(buttons_logp: &[f32], camera_logp: &[f32]) -> AgentAction {
    check_head_lengths(buttons_logp, camera_logp);
    AgentAction {
        buttons: argmax(buttons_logp) as u16,
        camera: argmax(camera_logp) as u8,
    }
}

use rocket_rng::Xoshiro256StarStar;

/// Seeded stochastic decoding: Gumbel-max, `argmax(logp / T + g)` with `g = −ln(−ln u)`.
///
/// With `T = 1` this is `vanilla_sample(deterministic=False)` (its extra `log_softmax` is a
/// constant shift per row and cannot change the argmax). The reference's temperature divides
/// the raw logits before `log_softmax`; dividing the log-probabilities instead gives the same
/// distribution, because they differ from the logits by one constant per row.
/// Deterministic for a seed; allocates nothing.
#[derive(Clone, Debug)]
pub struct Sampler {
    rng: Xoshiro256StarStar,
    inv_temperature: f64,
    /// The buttons head's own `1 / T`; `None`: argmax (temperature 0). Equal to
    /// `Some(inv_temperature)` unless `with_head_temperatures` set it apart.
    buttons_inv_temperature: Option<f64>,
}

impl Sampler {
    /// Temperature 1.0, as ROCKET-2 runs.
    pub fn new(seed: u64) -> Self {
        Self::with_temperature(seed, 1.0)
    }

    /// Whether `with_temperature` takes `temperature`: finite and above 0. Callers that
    /// read a temperature from the user check it with this and report their own error.
    pub fn valid_temperature(temperature: f32) -> bool {
        temperature.is_finite() && temperature > 0.0
    }

    /// # Panics
    /// If `temperature` is not finite and positive (`valid_temperature`).
    pub fn with_temperature(seed: u64, temperature: f32) -> Self {
        Self::with_head_temperatures(seed, temperature, temperature)
    }

    /// Whether `with_head_temperatures` takes `temperature` for the buttons head: finite and
    /// at least 0 (0: that head decodes greedily).
    pub fn valid_buttons_temperature(temperature: f32) -> bool {
        temperature.is_finite() && temperature >= 0.0
    }

    /// The two heads at temperatures of their own: the buttons at `buttons` (0: argmax,
    /// `greedy`'s choice, so a pressed button is held for as long as it is the most likely
    /// combination), the camera at `camera`. `with_temperature(s, t)` is
    /// `with_head_temperatures(s, t, t)`.
    ///
    /// # Panics
    /// If `camera` is not finite and positive or `buttons` not finite and ≥ 0.
    pub fn with_head_temperatures(seed: u64, buttons: f32, camera: f32) -> Self {
        assert!(
            Self::valid_temperature(camera),
            "temperature must be finite and positive, got {camera}"
        );
        assert!(
            Self::valid_buttons_temperature(buttons),
            "buttons temperature must be finite and at least 0, got {buttons}"
        );
        Self {
            rng: Xoshiro256StarStar::new(seed),
            inv_temperature: 1.0 / f64::from(camera),
            buttons_inv_temperature: (buttons > 0.0).then(|| 1.0 / f64::from(buttons)),
        }
    }

    /// Draw one index from the categorical distribution `softmax(logp / T)`. Ties go to the
    /// lower index; entries of `-inf` are never drawn unless all are.
    ///
    /// # Panics
    /// If `logp` is empty.
    pub fn sample_categorical(&mut self, logp: &[f32]) -> usize {
        let inv = self.inv_temperature;
        self.draw(logp, inv)
    }

    fn draw(&mut self, logp: &[f32], inv_temperature: f64) -> usize {
        assert!(!logp.is_empty(), "sampling from an empty distribution");
        let mut best = 0;
        let mut best_score = f64::NEG_INFINITY;
        for (i, &lp) in logp.iter().enumerate() {
            let u = self.rng.next_open01();
            let score = f64::from(lp) * inv_temperature - (-u.ln()).ln();
            if score > best_score {
                best = i;
                best_score = score;
            }
        }
        best
    }

    /// Sample both heads: buttons first, then camera, one uniform draw per class (none for
    /// a greedy buttons head).
    ///
    /// # Panics
    /// If the slices are not 8641 and 121 long.
    pub fn sample(&mut self, buttons_logp: &[f32], camera_logp: &[f32]) -> AgentAction {
        check_head_lengths(buttons_logp, camera_logp);
        let buttons = match self.buttons_inv_temperature {
            Some(inv) => self.draw(buttons_logp, inv),
            None => argmax(buttons_logp),
        } as u16;
        let camera = self.sample_categorical(camera_logp) as u8;
        AgentAction { buttons, camera }
    }
}

/// Classifier-free guidance as `CFGWrapper.get_action`: `out = (1 + k)·cond − k·uncond`,
/// element-wise on log-probabilities, with no re-normalization (see the module header).
///
/// # Panics
/// If the three slices differ in length.
pub fn cfg_mix(cond: &[f32], uncond: &[f32], k: f32, out: &mut [f32]) {
    assert_eq!(cond.len(), uncond.len(), "cfg_mix: cond/uncond lengths");
    assert_eq!(cond.len(), out.len(), "cfg_mix: output length");
    // Python forms `1 + k` in double precision before torch rounds the scalar to f32.
    let a = (1.0 + f64::from(k)) as f32;
    for ((o, &c), &u) in out.iter_mut().zip(cond).zip(uncond) {
        *o = a * c - k * u;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn combo() -> ButtonCombo {
        ButtonCombo::default()
    }

    #[test]
    fn camera_bin_centres_match_the_formula_and_quantize_back() {
        for (bin, &centre) in CAMERA_BIN_CENTRES.iter().enumerate() {
            let b = bin as u8;
            let x = (bin as f64 - 5.0) / 5.0;
            let closed = np_sign(x) * (11f64.powf(x.abs()) - 1.0);
            assert!((bin_to_camera_f64(b) - centre).abs() < 1e-12, "bin {bin}");
            assert!((closed - centre).abs() < 1e-12, "bin {bin}");
            assert_eq!(bin_to_camera(b), centre as f32);
            assert_eq!(camera_to_bin(centre as f32), b, "centre of bin {bin}");
        }
        assert_eq!(bin_to_camera(CAMERA_NULL_BIN), 0.0);
        assert!((bin_to_camera_f64(6) - 0.6154).abs() < 1e-4);
        assert!((bin_to_camera_f64(9) - 5.8095).abs() < 1e-4);
    }

    #[test]
    fn camera_saturates_beyond_ten_degrees() {
        for deg in [10.0, 10.5, 11.0, 45.0, 180.0, f32::INFINITY] {
            assert_eq!(camera_to_bin(deg), 10, "{deg}");
            assert_eq!(camera_to_bin(-deg), 0, "{deg}");
        }
        assert_eq!(camera_to_bin(f32::NAN), CAMERA_NULL_BIN);
    }

    #[test]
    fn camera_bin_edges_are_mu_law_not_linear() {
        // Edge between bins 5 and 6 is at 11^0.1 - 1 = 0.27098 deg (linear would be 1 deg).
        assert_eq!(camera_to_bin(0.0), 5);
        assert_eq!(camera_to_bin(0.27), 5);
        assert_eq!(camera_to_bin(0.272), 6);
        assert_eq!(camera_to_bin(-0.27), 5);
        assert_eq!(camera_to_bin(-0.272), 4);
        // Edge between bins 9 and 10 at 11^0.9 - 1 = 7.6547 deg.
        assert_eq!(camera_to_bin(7.65), 9);
        assert_eq!(camera_to_bin(7.66), 10);
        assert_eq!(camera_to_bin(1.5), 7);
        // Independent formulation: the bin is the number of edges below the value, with the
        // edges at the decoded odd points of the encoded grid, sign(v)·(11^(|v|/10) − 1).
        let edges: Vec<f64> = (-9..=9)
            .step_by(2)
            .map(|v: i32| {
                let x = f64::from(v) / 10.0;
                np_sign(x) * (11f64.powf(x.abs()) - 1.0)
            })
            .collect();
        for i in -1300..=1300 {
            let deg = i as f32 * 0.00917;
            let want = edges.iter().filter(|&&e| f64::from(deg) > e).count();
            assert_eq!(usize::from(camera_to_bin(deg)), want, "{deg}");
        }
        assert_eq!(camera_to_bin(-4.5), 1); // edge 1|2 at -4.3577
    }

    #[test]
    fn camera_class_convention() {
        assert_eq!(camera_class(5, 5), NULL_CAMERA_CLASS);
        assert_eq!(camera_class(0, 0), 0);
        assert_eq!(camera_class(0, 10), 10);
        assert_eq!(camera_class(1, 0), 11);
        assert_eq!(camera_class(10, 10), 120);
        for c in 0..CAMERA_CLASSES as u8 {
            let (p, y) = camera_bins(c);
            assert_eq!(camera_class(p, y), c);
        }
        // Pitch is the outer (first) component: looking down one bin moves the class by 11.
        let env = EnvAction {
            camera: [bin_to_camera(6), 0.0],
            ..EnvAction::noop()
        };
        assert_eq!(env_to_agent(&env).camera, 71);
    }

    #[test]
    fn button_indices_of_hand_computed_actions() {
        let noop = env_to_agent(&EnvAction::noop());
        assert_eq!(noop, AgentAction::noop());
        assert_eq!(noop.buttons, 0);

        let fwd = EnvAction {
            forward: true,
            ..EnvAction::noop()
        };
        assert_eq!(env_to_agent(&fwd).buttons, 288);

        let fja = EnvAction {
            forward: true,
            jump: true,
            attack: true,
            ..EnvAction::noop()
        };
        assert_eq!(env_to_agent(&fja).buttons, 288 + 2 + 4);

        let mut hb5 = EnvAction::noop();
        hb5.hotbar[4] = true;
        assert_eq!(env_to_agent(&hb5).buttons, 5 * 864);

        type Press = fn(&mut EnvAction);
        let singles: [(Press, u16); 8] = [
            (|e| e.back = true, 576),
            (|e| e.left = true, 96),
            (|e| e.right = true, 192),
            (|e| e.sprint = true, 32),
            (|e| e.sneak = true, 64),
            (|e| e.use_ = true, 16),
            (|e| e.drop = true, 8),
            (|e| e.jump = true, 2),
        ];
        for (set, index) in singles {
            let mut e = EnvAction::noop();
            set(&mut e);
            assert_eq!(env_to_agent(&e).buttons, index, "{e:?}");
        }

        let inv = EnvAction {
            inventory: true,
            forward: true,
            attack: true,
            camera: [5.0, -5.0],
            ..EnvAction::noop()
        };
        assert_eq!(
            env_to_agent(&inv),
            AgentAction {
                buttons: INVENTORY_BUTTON,
                camera: NULL_CAMERA_CLASS
            }
        );
    }

    #[test]
    fn camera_movement_sets_the_meta_button() {
        let look = EnvAction {
            forward: true,
            camera: [0.0, 3.0],
            ..EnvAction::noop()
        };
        let a = env_to_agent(&look);
        assert_eq!(a.buttons, 288 + 1);
        assert_eq!(a.camera, camera_class(5, 8));
        assert_eq!(
            ButtonChoice::from_index(a.buttons),
            Some(ButtonChoice::Combo(ButtonCombo {
                fore_back: ForeBack::Forward,
                camera: true,
                ..combo()
            }))
        );
        // A move below the first bin edge is a null camera: meta off, class 60.
        let tiny = EnvAction {
            camera: [0.2, -0.2],
            ..EnvAction::noop()
        };
        assert_eq!(env_to_agent(&tiny), AgentAction::noop());
    }

    #[test]
    fn conflicting_and_multiple_presses_follow_the_reference() {
        let mut e = EnvAction {
            forward: true,
            back: true,
            left: true,
            right: true,
            sprint: true,
            sneak: true,
            ..EnvAction::noop()
        };
        e.hotbar[1] = true;
        e.hotbar[6] = true;
        let a = env_to_agent(&e);
        assert_eq!(a.buttons, 7 * 864 + 2 * 32);
        let back = agent_to_env(&a);
        assert!(!back.forward && !back.back && !back.left && !back.right);
        assert!(back.sneak && !back.sprint);
        assert_eq!(
            back.hotbar,
            [false, false, false, false, false, false, true, false, false]
        );
    }

    #[test]
    fn agent_to_env_of_hand_picked_classes() {
        // Meta off: the camera class is ignored.
        let e = agent_to_env(&AgentAction {
            buttons: 288,
            camera: 0,
        });
        assert!(e.forward);
        assert_eq!(e.camera, [0.0, 0.0]);
        // Meta on: pitch bin 0, yaw bin 10.
        let e = agent_to_env(&AgentAction {
            buttons: 289,
            camera: 10,
        });
        assert_eq!(e.camera, [-10.0, 10.0]);
        // Inventory: only `inventory`, and the camera passes through (reference quirk).
        let e = agent_to_env(&AgentAction {
            buttons: INVENTORY_BUTTON,
            camera: camera_class(7, 3),
        });
        assert_eq!(
            e,
            EnvAction {
                inventory: true,
                camera: [bin_to_camera(7), bin_to_camera(3)],
                ..EnvAction::noop()
            }
        );
        assert_eq!(agent_to_env(&AgentAction::noop()), EnvAction::noop());
    }

    #[test]
    fn button_index_decode_encode_is_a_bijection() {
        for i in 0..BUTTON_CLASSES as u16 {
            let choice = ButtonChoice::from_index(i).unwrap();
            assert_eq!(choice.index(), i);
        }
        assert_eq!(ButtonChoice::from_index(BUTTON_CLASSES as u16), None);
        assert_eq!(
            ButtonChoice::from_index(8639),
            Some(ButtonChoice::Combo(ButtonCombo {
                hotbar: 9,
                fore_back: ForeBack::Back,
                left_right: LeftRight::Right,
                sprint_sneak: SprintSneak::Sneak,
                use_: true,
                drop: true,
                attack: true,
                jump: true,
                camera: true,
            }))
        );
    }

    /// Every (button, camera) pair: the round trip lands on `canonical()`, which is the
    /// identity except on the three non-injective cases listed in the module header.
    #[test]
    fn round_trip_over_all_classes() {
        let mut fixed_points = 0usize;
        for buttons in 0..BUTTON_CLASSES as u16 {
            for camera in 0..CAMERA_CLASSES as u8 {
                let a = AgentAction { buttons, camera };
                let back = env_to_agent(&agent_to_env(&a));
                assert_eq!(back, a.canonical(), "{a:?}");
                let meta_on = matches!(
                    ButtonChoice::from_index(buttons),
                    Some(ButtonChoice::Combo(ButtonCombo { camera: true, .. }))
                );
                let injective = if meta_on {
                    camera != NULL_CAMERA_CLASS
                } else {
                    camera == NULL_CAMERA_CLASS
                };
                assert_eq!(back == a, injective, "{a:?}");
                fixed_points += usize::from(back == a);
            }
            // Every button class survives with the null camera, up to the meta bit.
            let a = AgentAction {
                buttons,
                camera: NULL_CAMERA_CLASS,
            };
            let back = env_to_agent(&agent_to_env(&a));
            assert_eq!(back.buttons | 1, buttons | 1);
        }
        // 4320 meta-on combos x 120 moving classes + 4320 meta-off combos + inventory.
        assert_eq!(fixed_points, 4320 * 120 + 4320 + 1);
    }

    #[test]
    fn buttons_are_the_env_action_json_keys() {
        // Pressing each button sets exactly the JSON key of its name (the recording's and the
        // simulator's spelling), and every env key is a button.
        let noop = serde_json::to_value(EnvAction::noop()).unwrap();
        let flat = |v: &serde_json::Value| -> Vec<(String, bool)> {
            let mut out = Vec::new();
            for (k, val) in v.as_object().unwrap() {
                match (k.as_str(), val) {
                    ("camera", _) => {}
                    ("hotbar", serde_json::Value::Array(a)) => out.extend(
                        a.iter()
                            .enumerate()
                            .map(|(i, x)| (format!("hotbar.{}", i + 1), x.as_bool().unwrap())),
                    ),
                    _ => out.push((k.clone(), val.as_bool().unwrap())),
                }
            }
            out
        };
        assert_eq!(flat(&noop).len(), NUM_BUTTONS);
        for (i, b) in Button::ALL.into_iter().enumerate() {
            assert_eq!(b as usize, i);
            assert_eq!(Button::from_key(b.key()), Some(b));
            let mut e = EnvAction::noop();
            e.set_button(b, true);
            assert!(e.button(b));
            let down: Vec<String> = flat(&serde_json::to_value(e).unwrap())
                .into_iter()
                .filter(|(_, d)| *d)
                .map(|(k, _)| k)
                .collect();
            assert_eq!(down, vec![b.key().to_string()]);
            assert_eq!(b.hotbar_slot().is_some(), b.key().starts_with("hotbar."));
        }
        assert_eq!(Button::from_key("hotbar.0"), None);
        assert!(!BINARY_KEYS.contains(&Button::Drop));
        assert_eq!(Button::Hotbar3.module_suffix(), "hotbar_3");
    }

    #[test]
    fn binary_values_order() {
        let mut e = EnvAction {
            inventory: true,
            use_: true,
            drop: true,
            ..EnvAction::noop()
        };
        e.hotbar[4] = true;
        let v = e.binary_values();
        let mut want = [0i64; 19];
        want[4] = 1;
        want[9] = 1;
        want[14] = 1;
        assert_eq!(v, want);
        assert_eq!(BINARY_KEYS[4].key(), "inventory");
        assert_eq!(BINARY_KEYS[9].key(), "use");
        assert_eq!(BINARY_KEYS[14].key(), "hotbar.5");
        let all = EnvAction {
            forward: true,
            back: true,
            left: true,
            right: true,
            jump: true,
            sneak: true,
            sprint: true,
            attack: true,
            use_: true,
            drop: true,
            inventory: true,
            hotbar: [true; 9],
            camera: [0.0; 2],
        };
        assert_eq!(all.binary_values(), [1; 19]);
        let only_jump = EnvAction {
            jump: true,
            ..EnvAction::noop()
        };
        assert_eq!(only_jump.binary_values()[7], 1);
        assert_eq!(only_jump.binary_values().iter().sum::<i64>(), 1);
    }

    #[test]
    fn greedy_picks_the_argmax_and_the_first_of_ties() {
        let mut buttons = [-20.0f32; BUTTON_CLASSES];
        let mut camera = [-9.0f32; CAMERA_CLASSES];
        buttons[4321] = -0.1;
        buttons[7000] = -0.1;
        camera[77] = -0.5;
        assert_eq!(
            greedy(&buttons, &camera),
            AgentAction {
                buttons: 4321,
                camera: 77
            }
        );
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
        assert_eq!(argmax(&[1.0, f32::NAN, 5.0]), 1);
        assert_eq!(argmax(&[f32::NEG_INFINITY; 3]), 0);
    }

    #[test]
    fn sampler_is_deterministic_per_seed() {
        let buttons: Vec<f32> = (0..BUTTON_CLASSES)
            .map(|i| -((i % 97) as f32) * 0.01 - 9.0)
            .collect();
        let camera: Vec<f32> = (0..CAMERA_CLASSES)
            .map(|i| -((i % 7) as f32) * 0.3 - 4.0)
            .collect();
        let draw = |seed| {
            let mut s = Sampler::new(seed);
            (0..32)
                .map(|_| s.sample(&buttons, &camera))
                .collect::<Vec<_>>()
        };
        let a = draw(42);
        assert_eq!(a, draw(42));
        assert_ne!(a, draw(43));
        assert!(a.iter().all(AgentAction::is_valid));
    }

    fn frequencies(sampler: &mut Sampler, logp: &[f32], n: usize) -> [f64; 3] {
        let mut counts = [0usize; 3];
        for _ in 0..n {
            counts[sampler.sample_categorical(logp)] += 1;
        }
        counts.map(|c| c as f64 / n as f64)
    }

    #[test]
    fn sampler_frequencies_match_probabilities() {
        let p = [0.2f64, 0.3, 0.5];
        let logp = p.map(|q| q.ln() as f32);
        let n = 20_000;
        // Standard error of each frequency is at most sqrt(0.25 / n) = 0.0035.
        let f = frequencies(&mut Sampler::new(7), &logp, n);
        for (fi, pi) in f.iter().zip(p) {
            assert!((fi - pi).abs() < 0.02, "{f:?} vs {p:?}");
        }
        // A -inf entry is never drawn.
        let f = frequencies(
            &mut Sampler::new(8),
            &[f32::NEG_INFINITY, 0.5f32.ln(), 0.5f32.ln()],
            2_000,
        );
        assert_eq!(f[0], 0.0);
    }

    #[test]
    fn sampler_temperature_flattens_and_sharpens() {
        let p = [0.2f64, 0.3, 0.5];
        let logp = p.map(|q| q.ln() as f32);
        // T = 2: softmax(logp / 2) is proportional to sqrt(p).
        let z: f64 = p.iter().map(|q| q.sqrt()).sum();
        let f = frequencies(&mut Sampler::with_temperature(9, 2.0), &logp, 20_000);
        for (fi, pi) in f.iter().zip(p) {
            assert!((fi - pi.sqrt() / z).abs() < 0.02, "{f:?}");
        }
        // T -> 0 approaches greedy.
        let f = frequencies(&mut Sampler::with_temperature(10, 0.01), &logp, 1_000);
        assert_eq!(f[2], 1.0);
    }

    #[test]
    fn a_greedy_buttons_head_takes_the_argmax_while_the_camera_still_samples() {
        // Buttons: class 3 most likely, but not overwhelmingly; camera: two classes at 1/2.
        let mut buttons = vec![f32::NEG_INFINITY; BUTTON_CLASSES];
        buttons[3] = 0.4f32.ln();
        buttons[10] = 0.35f32.ln();
        buttons[20] = 0.25f32.ln();
        let mut camera = vec![f32::NEG_INFINITY; CAMERA_CLASSES];
        camera[0] = 0.5f32.ln();
        camera[120] = 0.5f32.ln();
        let mut s = Sampler::with_head_temperatures(5, 0.0, 1.0);
        let n = 4_000;
        let mut high = 0;
        for _ in 0..n {
            let a = s.sample(&buttons, &camera);
            assert_eq!(a.buttons, 3, "a greedy buttons head left its argmax");
            assert!(a.camera == 0 || a.camera == 120);
            high += usize::from(a.camera == 120);
        }
        // Binomial(4000, 1/2): sd 32; 0.5 ± 0.05 is 6 sd.
        let f = high as f64 / n as f64;
        assert!((f - 0.5).abs() < 0.05, "camera frequency {f}");
        // The same sampler at one temperature draws every button class.
        let mut s = Sampler::with_head_temperatures(5, 1.0, 1.0);
        let mut seen = [0usize; 3];
        for _ in 0..n {
            match s.sample(&buttons, &camera).buttons {
                3 => seen[0] += 1,
                10 => seen[1] += 1,
                20 => seen[2] += 1,
                other => panic!("drew class {other} of probability 0"),
            }
        }
        assert!(seen.iter().all(|&c| c > n / 8), "{seen:?}");
        assert!(Sampler::valid_buttons_temperature(0.0));
        assert!(!Sampler::valid_buttons_temperature(-0.1));
        assert!(!Sampler::valid_temperature(0.0));
    }

    #[test]
    fn cfg_mix_arithmetic() {
        let cond = [-1.0f32, -2.0, -0.5];
        let uncond = [-1.5f32, -0.5, -3.0];
        let mut out = [0.0f32; 3];
        cfg_mix(&cond, &uncond, 1.0, &mut out);
        assert_eq!(out, [-0.5, -3.5, 2.0]);
        cfg_mix(&cond, &uncond, 0.0, &mut out);
        assert_eq!(out, cond);
        cfg_mix(&cond, &uncond, 3.0, &mut out);
        assert_eq!(out, [0.5, -6.5, 7.0]);
        // Not re-normalized: the mixed values need not be log-probabilities.
        let total: f32 = out.iter().map(|v| v.exp()).sum();
        assert!(total > 1.0);
    }
}
