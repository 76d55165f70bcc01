//! The paper's projection of a world point into goal-view pixels (ROCKET-3 §3,
//! "Large-Scale Cross-View Task Synthesis"):
//!
//! ```text
//!       ⎡  cos θy            0       sin θy        ⎤
//! R_M = ⎢ −sin θp sin θy   cos θp   sin θp cos θy  ⎥ ,   C = R_M (G − U)
//!       ⎣ −cos θp sin θy  −sin θp   cos θp cos θy  ⎦
//! f_x = 2 atan(tan(f_y/2) · W/H),  n_x = C_x / (C_z tan(f_x/2)),  n_y = C_y / (C_z tan(f_y/2))
//! u = (n_x + 1)/2 · W,  v = (1 − n_y)/2 · H
//! ```
//!
//! with U the eye, θy the yaw and θp the pitch (Minecraft's: yaw 0 faces +z, positive pitch
//! looks down). Rows two and three are the camera's up and forward axes. The first row,
//! though, is the camera's *left* in Minecraft's coordinates (x east, z south: facing south,
//! east is on the left), so as printed the formula mirrors u. [`project`] takes
//! `u = (1 − n_x)/2 · W`, which agrees with the renderer ([`voxel_sim::render::Camera::project`]);
//! [`project_as_printed`] keeps the printed sign (tests show it lands at `W − u`).

/// `C = R_M (G − U)`.
fn camera_coords(g: [f64; 3], eye: [f64; 3], yaw_deg: f64, pitch_deg: f64) -> [f64; 3] {
    let (sy, cy) = yaw_deg.to_radians().sin_cos();
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let r = [
        [cy, 0.0, sy],
        [-sp * sy, cp, sp * cy],
        [-cp * sy, -sp, cp * cy],
    ];
    let d = [g[0] - eye[0], g[1] - eye[1], g[2] - eye[2]];
    r.map(|row| row[0] * d[0] + row[1] * d[1] + row[2] * d[2])
}

/// NDC `(n_x, n_y)`, or `None` behind the camera.
fn ndc(
    g: [f64; 3],
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    w: f64,
    h: f64,
    fov_y_deg: f64,
) -> Option<(f64, f64)> {
    let c = camera_coords(g, eye, yaw, pitch);
    if c[2] <= 0.0 {
        return None;
    }
    let fy = fov_y_deg.to_radians();
    let fx = 2.0 * ((fy / 2.0).tan() * w / h).atan();
    Some((
        c[0] / (c[2] * (fx / 2.0).tan()),
        c[1] / (c[2] * (fy / 2.0).tan()),
    ))
}

/// Pixel coordinates `(u, v)` of world point `g` seen from `eye` with `yaw`/`pitch`
/// (degrees) in a `width × height` frame with vertical field of view `fov_y_deg`, with the
/// handedness fix (module docs); `None` behind the camera.
pub fn project(
    g: [f64; 3],
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    width: usize,
    height: usize,
    fov_y_deg: f64,
) -> Option<[f64; 2]> {
    pixels(g, eye, yaw, pitch, width, height, fov_y_deg, true)
}

/// The formula exactly as printed (`u = (n_x + 1)/2 · W`).
pub fn project_as_printed(
    g: [f64; 3],
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    width: usize,
    height: usize,
    fov_y_deg: f64,
) -> Option<[f64; 2]> {
    pixels(g, eye, yaw, pitch, width, height, fov_y_deg, false)
}

#[allow(clippy::too_many_arguments)]
fn pixels(
    g: [f64; 3],
    eye: [f64; 3],
    yaw: f64,
    pitch: f64,
    width: usize,
    height: usize,
    fov_y_deg: f64,
    fixed: bool,
) -> Option<[f64; 2]> {
    let (w, h) = (width as f64, height as f64);
    let (nx, ny) = ndc(g, eye, yaw, pitch, w, h, fov_y_deg)?;
    let nx = if fixed { -nx } else { nx };
    Some([(nx + 1.0) / 2.0 * w, (1.0 - ny) / 2.0 * h])
}
