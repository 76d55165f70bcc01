//! Camera frames for `edge-run`: one [`FrameSource`] trait and four sources, picked by a spec
//! string (see [`SourceSpec`]):
//!
//! | spec              | source          | what                                              |
//! |-------------------|-----------------|---------------------------------------------------|
//! | `dir:PATH`        | [`DirSource`]   | the `.png`/`.jpg`/`.jpeg` files of PATH, by name  |
//! | `mcap:FILE`       | [`McapSource`]  | the `/camera` frames of a recording, in order     |
//! | `mock[:LAYOUT][:N]`| [`MockCamera`] | the simulator's car room (easy, hard, open), N frames |
//! | `v4l2:/dev/videoN`| [`V4l2Camera`]  | a Linux V4L2 camera, MMAP streaming, YUYV/MJPEG   |
//!
//! A [`Frame`] is packed RGB u8 (HWC) and carries its capture time, so the loop can reject a
//! stale frame ([`Frame::check_fresh`]) instead of acting on an old view. The hot loop calls
//! [`FrameSource::next_frame_into`] with one long-lived `Frame`, whose pixel buffer is reused:
//! after the first frame `mock` and `v4l2` in YUYV allocate nothing per frame; the file and
//! JPEG decoders (`dir`, `mcap`, MJPEG) still allocate inside the decoder.

use std::io::{BufRead, Seek};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use image::{ColorType, DynamicImage, ImageDecoder, ImageReader};

use crate::record::{Replay, ReplayError};
use voxel_sim::render::Renderer;
use voxel_sim::room::{car_camera, CarPose, Layout, Room};

/// One camera image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// `height × width × 3` RGB.
    pub rgb: Vec<u8>,
    pub width: u32,
    pub height: u32,
    /// When the sensor captured it, on this process's monotonic clock.
    pub capture_time: Instant,
    /// Capture stamp in ns: since the UNIX epoch for live sources; the recorded stamp when
    /// replaying an MCAP file. This is what the recorder writes.
    pub stamp_ns: u64,
    /// Frame number within the stream, from 0 (the recorded one on replay).
    pub seq: u64,
}

impl Default for Frame {
    fn default() -> Self {
        Self::new()
    }
}

impl Frame {
    /// An empty frame to fill with [`FrameSource::next_frame_into`].
    pub fn new() -> Self {
        Self {
            rgb: Vec::new(),
            width: 0,
            height: 0,
            capture_time: Instant::now(),
            stamp_ns: 0,
            seq: 0,
        }
    }

    /// How old the frame is at `now` (zero if captured "after" now).
    pub fn age(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.capture_time)
    }

    /// `Err` if the frame is older than `max_age` at `now`.
    pub fn check_fresh(&self, now: Instant, max_age: Duration) -> Result<(), StaleFrame> {
        let age = self.age(now);
        if age > max_age {
            Err(StaleFrame {
                seq: self.seq,
                age,
                max_age,
            })
        } else {
            Ok(())
        }
    }
}

/// A frame older than the deadline. Small and `Copy`: it is raised in the tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("frame {seq} is {age:?} old, more than the {max_age:?} allowed")]
pub struct StaleFrame {
    pub seq: u64,
    pub age: Duration,
    pub max_age: Duration,
}

/// A stream of frames.
pub trait FrameSource {
    /// Fill `frame` with the next frame, reusing its buffer. `Ok(false)` at the end of the
    /// stream (live cameras never end).
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError>;

    /// The next frame in a new buffer, `None` at the end. Allocates; prefer
    /// [`Self::next_frame_into`] in a loop.
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError> {
        let mut frame = Frame::new();
        Ok(self.next_frame_into(&mut frame)?.then_some(frame))
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("camera source {spec:?}: {reason}")]
    BadSpec { spec: String, reason: String },
    #[error("cannot list image directory {dir}")]
    ReadDir {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("image directory {dir} has no .png, .jpg or .jpeg files")]
    EmptyDir { dir: PathBuf },
    #[error("cannot read image {path}")]
    Image {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error(transparent)]
    Replay(#[from] ReplayError),
    #[error("camera not supported: {what}")]
    Unsupported { what: String },
    #[error("V4L2 {op} on {device} failed")]
    V4l2 {
        device: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("no frame from {device} within {timeout:?}")]
    Timeout { device: PathBuf, timeout: Duration },
    #[error("bad frame from {device}: {reason}")]
    BadFrame { device: PathBuf, reason: String },
}

/// Now, in ns since the UNIX epoch (0 if the clock is before 1970).
pub fn unix_now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Decode an image into packed RGB, reusing `out`'s capacity. Returns `(width, height)`.
/// 8-bit RGB files decode straight into `out`; other colour types go through a conversion.
pub fn decode_rgb_into<R: BufRead + Seek>(
    reader: ImageReader<R>,
    out: &mut Vec<u8>,
) -> Result<(u32, u32), image::ImageError> {
    let decoder = reader.into_decoder()?;
    let (w, h) = decoder.dimensions();
    if decoder.color_type() == ColorType::Rgb8 {
        out.resize(decoder.total_bytes() as usize, 0);
        decoder.read_image(out)?;
    } else {
        let img = DynamicImage::from_decoder(decoder)?.into_rgb8();
        out.clear();
        out.extend_from_slice(img.as_raw());
    }
    Ok((w, h))
}

// ---------------------------------------------------------------------------------------------
// Specs and options

/// A parsed camera spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SourceSpec {
    Dir(PathBuf),
    Mcap(PathBuf),
    /// `mock` (endless, easy layout), `mock:N` (N frames), `mock:hard`, `mock:hard:N`…
    Mock {
        layout: Layout,
        frames: Option<u64>,
    },
    V4l2(PathBuf),
}

impl FromStr for SourceSpec {
    type Err = CameraError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| CameraError::BadSpec {
            spec: spec.into(),
            reason: reason.into(),
        };
        if spec == "mock" {
            return Ok(Self::Mock {
                layout: Layout::Easy,
                frames: None,
            });
        }
        let Some((kind, rest)) = spec.split_once(':') else {
            return Err(bad(
                "expected dir:PATH, mcap:FILE, mock or v4l2:/dev/videoN",
            ));
        };
        let path = || {
            if rest.is_empty() {
                Err(bad("the path after ':' is empty"))
            } else {
                Ok(PathBuf::from(rest))
            }
        };
        match kind {
            "dir" => Ok(Self::Dir(path()?)),
            "mcap" => Ok(Self::Mcap(path()?)),
            "v4l2" => Ok(Self::V4l2(path()?)),
            "mock" => {
                let (mut layout, mut frames) = (None, None);
                for part in rest.split(':') {
                    if let Ok(n) = part.parse::<u64>() {
                        if frames.replace(n).is_some() {
                            return Err(bad("mock takes one frame count"));
                        }
                    } else if let Ok(l) = part.parse::<Layout>() {
                        if layout.replace(l).is_some() {
                            return Err(bad("mock takes one layout"));
                        }
                    } else {
                        return Err(bad(&format!(
                            "mock:{rest}: {part:?} is neither a frame count nor a layout \
                             (easy, hard, open); expected mock[:LAYOUT][:N]"
                        )));
                    }
                }
                Ok(Self::Mock {
                    layout: layout.unwrap_or(Layout::Easy),
                    frames,
                })
            }
            _ => Err(bad("unknown kind; expected dir, mcap, mock or v4l2")),
        }
    }
}

/// Which pixel format to ask a V4L2 camera for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum V4l2Format {
    /// YUYV if the driver offers it at the size, else MJPEG.
    #[default]
    Auto,
    Yuyv,
    Mjpeg,
}

/// Options for [`open_source`].
#[derive(Clone, Copy, Debug)]
pub struct SourceOptions {
    /// Capture size for `v4l2` (the driver picks the closest it has) and `mock`.
    pub width: u32,
    pub height: u32,
    /// Frame rate asked of `v4l2` (best effort).
    pub fps: u32,
    /// How long `v4l2` may wait for a frame before [`CameraError::Timeout`].
    pub timeout: Duration,
    pub v4l2_format: V4l2Format,
    /// `mcap`: deliver frames at their recorded pace instead of as fast as asked.
    pub replay_realtime: bool,
}

impl Default for SourceOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 360,
            fps: 30,
            timeout: Duration::from_secs(2),
            v4l2_format: V4l2Format::Auto,
            replay_realtime: false,
        }
    }
}

/// Any of the sources; an enum rather than a `Box<dyn>` so the loop can reach the mock's pose.
pub enum AnySource {
    Dir(DirSource),
    /// Boxed: the MCAP reader's state is large.
    Mcap(Box<McapSource>),
    /// Boxed: the renderer's scratch buffers are inline.
    Mock(Box<MockCamera>),
    V4l2(V4l2Camera),
}

impl AnySource {
    /// The mock camera, to move it with the simulated car.
    pub fn as_mock_mut(&mut self) -> Option<&mut MockCamera> {
        match self {
            AnySource::Mock(m) => Some(&mut **m),
            _ => None,
        }
    }
}

impl FrameSource for AnySource {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        match self {
            AnySource::Dir(s) => s.next_frame_into(frame),
            AnySource::Mcap(s) => s.next_frame_into(frame),
            AnySource::Mock(s) => s.next_frame_into(frame),
            AnySource::V4l2(s) => s.next_frame_into(frame),
        }
    }
}

/// Open the source a spec names.
pub fn open_source(spec: &str, opts: &SourceOptions) -> Result<AnySource, CameraError> {
    Ok(match spec.parse::<SourceSpec>()? {
        SourceSpec::Dir(dir) => AnySource::Dir(DirSource::open(&dir)?),
        SourceSpec::Mcap(file) => {
            AnySource::Mcap(Box::new(McapSource::open(&file, opts.replay_realtime)?))
        }
        SourceSpec::Mock { layout, frames } => {
            let mut m = MockCamera::with_layout(opts.width, opts.height, layout);
            m.frame_limit = frames;
            AnySource::Mock(Box::new(m))
        }
        SourceSpec::V4l2(device) => AnySource::V4l2(V4l2Camera::open(&device, opts)?),
    })
}

// ---------------------------------------------------------------------------------------------
// dir:PATH

/// The image files of a directory, sorted by file name (byte order), then the end.
#[derive(Debug)]
pub struct DirSource {
    files: Vec<PathBuf>,
    next: usize,
}

impl DirSource {
    pub fn open(dir: &Path) -> Result<Self, CameraError> {
        let read_err = |source| CameraError::ReadDir {
            dir: dir.to_owned(),
            source,
        };
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(read_err)? {
            let path = entry.map_err(read_err)?.path();
            let is_image = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ["png", "jpg", "jpeg"].contains(&e.to_ascii_lowercase().as_str()));
            if is_image && path.is_file() {
                files.push(path);
            }
        }
        if files.is_empty() {
            return Err(CameraError::EmptyDir {
                dir: dir.to_owned(),
            });
        }
        files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
        Ok(Self { files, next: 0 })
    }

    /// The files, in the order they are delivered.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

impl FrameSource for DirSource {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(false);
        };
        let image_err = |source| CameraError::Image {
            path: path.clone(),
            source,
        };
        let reader = ImageReader::open(path)
            .map_err(|e| image_err(e.into()))?
            .with_guessed_format()
            .map_err(|e| image_err(e.into()))?;
        let (w, h) = decode_rgb_into(reader, &mut frame.rgb).map_err(image_err)?;
        frame.width = w;
        frame.height = h;
        frame.capture_time = Instant::now();
        frame.stamp_ns = unix_now_ns();
        frame.seq = self.next as u64;
        self.next += 1;
        Ok(true)
    }
}

// ---------------------------------------------------------------------------------------------
// mcap:FILE

/// The `/camera` frames of a recording made by [`crate::record::Recorder`], in file order, with
/// their recorded stamps and sequence numbers. `capture_time` is when the frame is delivered
/// (or, with `realtime`, the instant its recorded offset falls due), so stale-frame checks see
/// replayed frames as fresh.
pub struct McapSource {
    replay: Replay,
    realtime: bool,
    /// (delivery instant, stamp) of the first frame, for pacing.
    start: Option<(Instant, u64)>,
}

impl McapSource {
    pub fn open(path: &Path, realtime: bool) -> Result<Self, CameraError> {
        Ok(Self {
            replay: Replay::open(path)?,
            realtime,
            start: None,
        })
    }
}

impl FrameSource for McapSource {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        let Some(img) = self.replay.next_camera()? else {
            return Ok(false);
        };
        let (w, h) = img
            .decode_rgb_into(&mut frame.rgb)
            .map_err(|source| ReplayError::Decode {
                path: self.replay.path().to_owned(),
                topic: crate::record::TOPIC_CAMERA.into(),
                sequence: img.sequence,
                source,
            })?;
        let stamp = img.stamp_ns();
        let now = Instant::now();
        frame.capture_time = match (self.realtime, self.start) {
            (true, Some((t0, s0))) => {
                let due = t0 + Duration::from_nanos(stamp.saturating_sub(s0));
                if let Some(wait) = due.checked_duration_since(now) {
                    std::thread::sleep(wait);
                }
                due
            }
            _ => {
                self.start.get_or_insert((now, stamp));
                now
            }
        };
        frame.width = w;
        frame.height = h;
        frame.stamp_ns = stamp;
        frame.seq = u64::from(img.sequence);
        Ok(true)
    }
}

// ---------------------------------------------------------------------------------------------
// mock

/// Where the mock camera is: car position on the floor (m), yaw (rad, counter-clockwise from
/// +x, i.e. positive turns left) and camera pitch (rad, positive looks up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    pub yaw: f32,
    pub pitch: f32,
}

impl Pose {
    fn car(&self) -> CarPose {
        CarPose {
            x: f64::from(self.x),
            y: f64::from(self.y),
            yaw: f64::from(self.yaw),
            pitch: f64::from(self.pitch),
        }
    }
}

/// The mock camera: the simulator's car room ([`voxel_sim::room`]: floor, walls, furniture, a
/// cardboard box and a yellow ball, in the car's odometry frame, metres) rendered by the
/// simulator's rasterizer from the car's pose, with its 110° horizontal field of view and
/// square pixels. The image is a pure function of size, layout, camera height and pose;
/// stamps use the wall clock. Each frame also leaves its exact instance-id buffer in
/// [`MockCamera::ids`], so tests know which pixels show the ball.
#[derive(Debug)]
pub struct MockCamera {
    width: u32,
    height: u32,
    room: Room,
    renderer: Renderer,
    ids: Vec<u32>,
    pose: Pose,
    seq: u64,
    /// End the stream after this many frames (`mock:N`).
    pub frame_limit: Option<u64>,
}

impl MockCamera {
    /// The [`Layout::Easy`] room (the paper's first task) at `width × height`.
    pub fn new(width: u32, height: u32) -> Self {
        Self::with_layout(width, height, Layout::Easy)
    }

    pub fn with_layout(width: u32, height: u32, layout: Layout) -> Self {
        Self {
            width,
            height,
            room: Room::new(layout),
            renderer: Renderer::new(car_camera(width as usize, height as usize)),
            ids: vec![0; width as usize * height as usize],
            pose: Pose::default(),
            seq: 0,
            frame_limit: None,
        }
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Move the camera: position (m), yaw (rad, CCW positive), pitch (rad, up positive).
    pub fn set_pose(&mut self, x: f32, y: f32, yaw: f32, pitch: f32) {
        self.pose = Pose { x, y, yaw, pitch };
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    pub fn room(&self) -> &Room {
        &self.room
    }

    /// The scene, to move the ball or set the camera height.
    pub fn room_mut(&mut self) -> &mut Room {
        &mut self.room
    }

    /// Put the ball on the floor at `(x, y)`.
    pub fn set_ball(&mut self, x: f32, y: f32) {
        self.room.set_ball(f64::from(x), f64::from(y));
    }

    /// Where a room point appears, `(column, row)` in pixels (pixel centres at `i + 0.5`), or
    /// `None` behind the camera.
    pub fn project(&self, p: [f32; 3]) -> Option<(f32, f32)> {
        self.room
            .project(&self.renderer.camera, &self.pose.car(), p.map(f64::from))
            .map(|[x, y]| (x as f32, y as f32))
    }

    /// Where the ball centre appears (see [`Self::project`]).
    pub fn ball_pixel(&self) -> Option<(f32, f32)> {
        self.project(self.room.ball().map(|c| c as f32))
    }

    /// The instance ids of the last rendered frame (`height × width`; see
    /// [`voxel_sim::room`]).
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// How many pixels of the last rendered frame show the ball.
    pub fn ball_pixels(&self) -> usize {
        self.room.ball_pixels(&self.ids)
    }

    /// The room's success rule at the current pose: within 0.5 m of the ball, ball in view.
    pub fn success(&self) -> bool {
        self.room.success(&self.renderer.camera, &self.pose.car())
    }

    /// Render the current pose into `rgb` (`height × width × 3`, resized as needed).
    pub fn render_into(&mut self, rgb: &mut Vec<u8>) {
        let (w, h) = (self.width as usize, self.height as usize);
        rgb.resize(w * h * 3, 0);
        self.ids.resize(w * h, 0);
        let pose = self.pose.car();
        self.renderer
            .render_room(&self.room, &pose, rgb, &mut self.ids);
    }
}

impl FrameSource for MockCamera {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        if self.frame_limit.is_some_and(|n| self.seq >= n) {
            return Ok(false);
        }
        self.render_into(&mut frame.rgb);
        frame.width = self.width;
        frame.height = self.height;
        frame.capture_time = Instant::now();
        frame.stamp_ns = unix_now_ns();
        frame.seq = self.seq;
        self.seq += 1;
        Ok(true)
    }
}

// ---------------------------------------------------------------------------------------------
// v4l2:/dev/videoN

/// BT.601 limited-range YUYV (`Y0 U Y1 V`) to RGB, the usual webcam colour space. Rows are
/// `stride` bytes apart in `src`.
///
/// Panics if `stride < 2 * width` or `src` is shorter than `stride * (height - 1) + 2 * width`.
pub fn yuyv_to_rgb(src: &[u8], width: usize, height: usize, stride: usize, out: &mut Vec<u8>) {
    assert!(
        stride >= 2 * width,
        "YUYV stride {stride} < 2 * width {width}"
    );
    assert!(
        height == 0 || src.len() >= stride * (height - 1) + 2 * width,
        "YUYV buffer of {} bytes is short for {width}x{height}",
        src.len()
    );
    out.resize(width * height * 3, 0);
    let px = |y: u8, u: i32, v: i32, o: &mut [u8]| {
        let c = 298 * (i32::from(y) - 16);
        o[0] = ((c + 409 * v + 128) >> 8).clamp(0, 255) as u8;
        o[1] = ((c - 100 * u - 208 * v + 128) >> 8).clamp(0, 255) as u8;
        o[2] = ((c + 516 * u + 128) >> 8).clamp(0, 255) as u8;
    };
    for (row, o_row) in src.chunks(stride).zip(out.chunks_exact_mut(width * 3)) {
        for (pair, o) in row[..width / 2 * 4]
            .chunks_exact(4)
            .zip(o_row.chunks_exact_mut(6))
        {
            let (u, v) = (i32::from(pair[1]) - 128, i32::from(pair[3]) - 128);
            px(pair[0], u, v, &mut o[..3]);
            px(pair[2], u, v, &mut o[3..]);
        }
        if width % 2 == 1 {
            // An odd last pixel has no complete chroma pair: keep its luma, drop the colour.
            let y = row[(width - 1) * 2];
            px(y, 0, 0, &mut o_row[(width - 1) * 3..]);
        }
    }
}

#[cfg(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_arch = "riscv64"
    )
))]
pub use v4l2::V4l2Camera;

/// V4L2 needs Linux on a 64-bit architecture whose ioctl numbers we encode (x86-64, aarch64,
/// riscv64); elsewhere opening one says so.
#[cfg(not(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_arch = "riscv64"
    )
)))]
pub struct V4l2Camera(std::convert::Infallible);

#[cfg(not(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_arch = "riscv64"
    )
)))]
impl V4l2Camera {
    pub fn open(device: &Path, _opts: &SourceOptions) -> Result<Self, CameraError> {
        Err(CameraError::Unsupported {
            what: format!(
                "{}: V4L2 capture is implemented for Linux on x86-64, aarch64 and riscv64 only",
                device.display()
            ),
        })
    }
}

#[cfg(not(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_arch = "riscv64"
    )
)))]
impl FrameSource for V4l2Camera {
    fn next_frame_into(&mut self, _frame: &mut Frame) -> Result<bool, CameraError> {
        match self.0 {}
    }
}

/// Minimal V4L2 capture: `VIDIOC_QUERYCAP`, `S_FMT` (YUYV or MJPEG), `S_PARM` (frame rate,
/// best effort), `REQBUFS`/`QUERYBUF` + `mmap` of 4 buffers, `QBUF`/`DQBUF`, `STREAMON`/`OFF`.
/// The layouts below are `linux/videodev2.h` for 64-bit targets; the tests pin their sizes and
/// the ioctl numbers to the values the C header gives.
#[cfg(all(
    target_os = "linux",
    any(
        target_arch = "x86_64",
        target_arch = "aarch64",
        target_arch = "riscv64"
    )
))]
mod v4l2 {
    use std::ffi::{c_void, CString};
    use std::io;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
    use std::os::unix::ffi::OsStrExt;
    use std::path::{Path, PathBuf};
    use std::time::{Duration, Instant};

    use super::{
        decode_rgb_into, unix_now_ns, yuyv_to_rgb, CameraError, Frame, FrameSource, SourceOptions,
        V4l2Format,
    };

    pub(super) const fn fourcc(s: &[u8; 4]) -> u32 {
        (s[0] as u32) | (s[1] as u32) << 8 | (s[2] as u32) << 16 | (s[3] as u32) << 24
    }

    pub(super) const PIX_FMT_YUYV: u32 = fourcc(b"YUYV");
    pub(super) const PIX_FMT_MJPEG: u32 = fourcc(b"MJPG");
    const BUF_TYPE_VIDEO_CAPTURE: u32 = 1;
    const MEMORY_MMAP: u32 = 1;
    const FIELD_ANY: u32 = 0;
    const CAP_VIDEO_CAPTURE: u32 = 0x0000_0001;
    const CAP_STREAMING: u32 = 0x0400_0000;
    const CAP_DEVICE_CAPS: u32 = 0x8000_0000;
    const BUF_FLAG_ERROR: u32 = 0x0000_0040;
    const BUF_FLAG_TIMESTAMP_MASK: u32 = 0x0000_e000;
    const BUF_FLAG_TIMESTAMP_MONOTONIC: u32 = 0x0000_2000;
    const BUFFER_COUNT: u32 = 4;

    #[repr(C)]
    pub(super) struct Capability {
        pub driver: [u8; 16],
        pub card: [u8; 32],
        pub bus_info: [u8; 32],
        pub version: u32,
        pub capabilities: u32,
        pub device_caps: u32,
        pub reserved: [u32; 3],
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) struct PixFormat {
        pub width: u32,
        pub height: u32,
        pub pixelformat: u32,
        pub field: u32,
        pub bytesperline: u32,
        pub sizeimage: u32,
        pub colorspace: u32,
        pub priv_: u32,
        pub flags: u32,
        pub ycbcr_enc: u32,
        pub quantization: u32,
        pub xfer_func: u32,
    }

    /// `v4l2_format.fmt`: 200 bytes, 8-byte aligned (other members hold pointers).
    #[repr(C)]
    pub(super) union FormatUnion {
        pub pix: PixFormat,
        pub raw: [u64; 25],
    }

    #[repr(C)]
    pub(super) struct Format {
        pub type_: u32,
        pub fmt: FormatUnion,
    }

    #[repr(C)]
    pub(super) struct RequestBuffers {
        pub count: u32,
        pub type_: u32,
        pub memory: u32,
        pub capabilities: u32,
        pub flags: u8,
        pub reserved: [u8; 3],
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) struct Timecode {
        pub type_: u32,
        pub flags: u32,
        pub frames: u8,
        pub seconds: u8,
        pub minutes: u8,
        pub hours: u8,
        pub userbits: [u8; 4],
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) union BufferM {
        pub offset: u32,
        pub userptr: libc::c_ulong,
        pub planes: *mut c_void,
        pub fd: i32,
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) struct Buffer {
        pub index: u32,
        pub type_: u32,
        pub bytesused: u32,
        pub flags: u32,
        pub field: u32,
        pub timestamp: libc::timeval,
        pub timecode: Timecode,
        pub sequence: u32,
        pub memory: u32,
        pub m: BufferM,
        pub length: u32,
        pub reserved2: u32,
        pub request_fd: i32,
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) struct Fract {
        pub numerator: u32,
        pub denominator: u32,
    }

    #[repr(C)]
    #[derive(Clone, Copy)]
    pub(super) struct CaptureParm {
        pub capability: u32,
        pub capturemode: u32,
        pub timeperframe: Fract,
        pub extendedmode: u32,
        pub readbuffers: u32,
        pub reserved: [u32; 4],
    }

    #[repr(C)]
    pub(super) union ParmUnion {
        pub capture: CaptureParm,
        pub raw: [u8; 200],
    }

    #[repr(C)]
    pub(super) struct StreamParm {
        pub type_: u32,
        pub parm: ParmUnion,
    }

    // `_IOC` of asm-generic (x86-64, aarch64, riscv64): dir << 30 | size << 16 | type << 8 | nr.
    const fn ioc(dir: u64, nr: u64, size: usize) -> u64 {
        dir << 30 | (size as u64) << 16 | (b'V' as u64) << 8 | nr
    }
    const fn ior(nr: u64, size: usize) -> u64 {
        ioc(2, nr, size)
    }
    const fn iow(nr: u64, size: usize) -> u64 {
        ioc(1, nr, size)
    }
    const fn iowr(nr: u64, size: usize) -> u64 {
        ioc(3, nr, size)
    }
    use std::mem::size_of;
    pub(super) const VIDIOC_QUERYCAP: u64 = ior(0, size_of::<Capability>());
    pub(super) const VIDIOC_S_FMT: u64 = iowr(5, size_of::<Format>());
    pub(super) const VIDIOC_REQBUFS: u64 = iowr(8, size_of::<RequestBuffers>());
    pub(super) const VIDIOC_QUERYBUF: u64 = iowr(9, size_of::<Buffer>());
    pub(super) const VIDIOC_QBUF: u64 = iowr(15, size_of::<Buffer>());
    pub(super) const VIDIOC_DQBUF: u64 = iowr(17, size_of::<Buffer>());
    pub(super) const VIDIOC_STREAMON: u64 = iow(18, size_of::<libc::c_int>());
    pub(super) const VIDIOC_STREAMOFF: u64 = iow(19, size_of::<libc::c_int>());
    pub(super) const VIDIOC_S_PARM: u64 = iowr(22, size_of::<StreamParm>());

    const _: () = assert!(size_of::<Capability>() == 104);
    const _: () = assert!(size_of::<Format>() == 208);
    const _: () = assert!(size_of::<RequestBuffers>() == 20);
    const _: () = assert!(size_of::<Buffer>() == 88);
    const _: () = assert!(size_of::<StreamParm>() == 204);

    /// `ioctl`, retried on `EINTR`.
    fn xioctl<T>(fd: RawFd, request: u64, arg: &mut T) -> io::Result<()> {
        loop {
            // SAFETY: `arg` is a live, exclusively borrowed `repr(C)` struct of the size that
            // `request` encodes (pinned by the const asserts above).
            let r = unsafe { libc::ioctl(fd, request as _, arg as *mut T) };
            if r != -1 {
                return Ok(());
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }

    /// POD for the kernel: all-zero is a valid value of every struct here.
    fn zeroed<T>() -> T {
        // SAFETY: only used for the `repr(C)` integer/union structs of this module.
        unsafe { std::mem::zeroed() }
    }

    pub(super) fn fourcc_name(f: u32) -> String {
        f.to_le_bytes()
            .iter()
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
            .collect()
    }

    struct Mapping {
        ptr: *mut c_void,
        len: usize,
    }

    /// A V4L2 capture device streaming into 4 mmap'ed buffers. Each call hands back the newest
    /// frame the driver has filled (older ready frames are given back unread), so the loop
    /// never acts on a queue of old images.
    pub struct V4l2Camera {
        device: PathBuf,
        fd: OwnedFd,
        buffers: Vec<Mapping>,
        width: u32,
        height: u32,
        pixelformat: u32,
        bytesperline: u32,
        timeout: Duration,
        seq: u64,
        streaming: bool,
    }

    // SAFETY: the mappings are owned by this value alone and only touched through `&mut self`.
    unsafe impl Send for V4l2Camera {}

    impl V4l2Camera {
        pub fn open(device: &Path, opts: &SourceOptions) -> Result<Self, CameraError> {
            let err = |op, source| CameraError::V4l2 {
                device: device.to_owned(),
                op,
                source,
            };
            let cpath =
                CString::new(device.as_os_str().as_bytes()).map_err(|_| CameraError::BadSpec {
                    spec: device.display().to_string(),
                    reason: "device path contains a NUL byte".into(),
                })?;
            // SAFETY: a valid C string; the returned descriptor is owned below.
            let raw = unsafe {
                libc::open(
                    cpath.as_ptr(),
                    libc::O_RDWR | libc::O_NONBLOCK | libc::O_CLOEXEC,
                )
            };
            if raw < 0 {
                return Err(err("open", io::Error::last_os_error()));
            }
            // SAFETY: `raw` is a fresh descriptor that nothing else owns.
            let fd = unsafe { OwnedFd::from_raw_fd(raw) };

            let mut cap: Capability = zeroed();
            xioctl(fd.as_raw_fd(), VIDIOC_QUERYCAP, &mut cap).map_err(|e| {
                if e.raw_os_error() == Some(libc::ENOTTY) {
                    CameraError::Unsupported {
                        what: format!("{} is not a V4L2 device", device.display()),
                    }
                } else {
                    err("VIDIOC_QUERYCAP", e)
                }
            })?;
            let caps = if cap.capabilities & CAP_DEVICE_CAPS != 0 {
                cap.device_caps
            } else {
                cap.capabilities
            };
            if caps & CAP_VIDEO_CAPTURE == 0 || caps & CAP_STREAMING == 0 {
                return Err(CameraError::Unsupported {
                    what: format!(
                        "{} has no single-planar video capture with streaming I/O \
                         (capabilities {caps:#x}); multi-planar and read() devices are not \
                         supported",
                        device.display()
                    ),
                });
            }

            let wanted: &[u32] = match opts.v4l2_format {
                V4l2Format::Auto => &[PIX_FMT_YUYV, PIX_FMT_MJPEG],
                V4l2Format::Yuyv => &[PIX_FMT_YUYV],
                V4l2Format::Mjpeg => &[PIX_FMT_MJPEG],
            };
            let mut chosen = None;
            let mut offered = Vec::new();
            for &f in wanted {
                let mut fmt: Format = zeroed();
                fmt.type_ = BUF_TYPE_VIDEO_CAPTURE;
                fmt.fmt.pix = PixFormat {
                    width: opts.width,
                    height: opts.height,
                    pixelformat: f,
                    field: FIELD_ANY,
                    ..zeroed()
                };
                xioctl(fd.as_raw_fd(), VIDIOC_S_FMT, &mut fmt)
                    .map_err(|e| err("VIDIOC_S_FMT", e))?;
                // SAFETY: the driver filled the `pix` member for a VIDEO_CAPTURE format.
                let pix = unsafe { fmt.fmt.pix };
                if pix.pixelformat == f {
                    chosen = Some(pix);
                    break;
                }
                offered.push(fourcc_name(pix.pixelformat));
            }
            let Some(pix) = chosen else {
                return Err(CameraError::Unsupported {
                    what: format!(
                        "{} offers none of {:?} (it proposed {:?}); only YUYV and MJPEG are \
                         decoded",
                        device.display(),
                        wanted.iter().map(|&f| fourcc_name(f)).collect::<Vec<_>>(),
                        offered
                    ),
                });
            };
            if pix.width == 0 || pix.height == 0 {
                return Err(CameraError::BadFrame {
                    device: device.to_owned(),
                    reason: "the driver set a zero frame size".into(),
                });
            }

            if opts.fps > 0 {
                let mut parm: StreamParm = zeroed();
                parm.type_ = BUF_TYPE_VIDEO_CAPTURE;
                parm.parm.capture = CaptureParm {
                    timeperframe: Fract {
                        numerator: 1,
                        denominator: opts.fps,
                    },
                    ..zeroed()
                };
                if let Err(e) = xioctl(fd.as_raw_fd(), VIDIOC_S_PARM, &mut parm) {
                    tracing::debug!(device = %device.display(), error = %e, "VIDIOC_S_PARM failed; keeping the driver's frame rate");
                }
            }

            let mut req = RequestBuffers {
                count: BUFFER_COUNT,
                type_: BUF_TYPE_VIDEO_CAPTURE,
                memory: MEMORY_MMAP,
                ..zeroed()
            };
            xioctl(fd.as_raw_fd(), VIDIOC_REQBUFS, &mut req)
                .map_err(|e| err("VIDIOC_REQBUFS", e))?;
            if req.count < 2 {
                return Err(CameraError::Unsupported {
                    what: format!(
                        "{} gave {} mmap buffers; at least 2 are needed",
                        device.display(),
                        req.count
                    ),
                });
            }

            let mut cam = Self {
                device: device.to_owned(),
                fd,
                buffers: Vec::with_capacity(req.count as usize),
                width: pix.width,
                height: pix.height,
                pixelformat: pix.pixelformat,
                bytesperline: pix.bytesperline.max(pix.width * 2),
                timeout: opts.timeout,
                seq: 0,
                streaming: false,
            };
            for index in 0..req.count {
                let mut buf = cam.buffer(index);
                xioctl(cam.fd.as_raw_fd(), VIDIOC_QUERYBUF, &mut buf)
                    .map_err(|e| err("VIDIOC_QUERYBUF", e))?;
                // SAFETY: mapping `length` bytes at the driver's `offset` of our descriptor,
                // as QUERYBUF reported; unmapped in Drop.
                let ptr = unsafe {
                    libc::mmap(
                        std::ptr::null_mut(),
                        buf.length as usize,
                        libc::PROT_READ | libc::PROT_WRITE,
                        libc::MAP_SHARED,
                        cam.fd.as_raw_fd(),
                        buf.m.offset as libc::off_t,
                    )
                };
                if ptr == libc::MAP_FAILED {
                    return Err(err("mmap", io::Error::last_os_error()));
                }
                cam.buffers.push(Mapping {
                    ptr,
                    len: buf.length as usize,
                });
            }
            for index in 0..req.count {
                cam.queue(index)?;
            }
            let mut ty = BUF_TYPE_VIDEO_CAPTURE as libc::c_int;
            xioctl(cam.fd.as_raw_fd(), VIDIOC_STREAMON, &mut ty)
                .map_err(|e| err("VIDIOC_STREAMON", e))?;
            cam.streaming = true;
            tracing::info!(
                device = %device.display(),
                format = %fourcc_name(cam.pixelformat),
                width = cam.width,
                height = cam.height,
                "V4L2 capture started"
            );
            Ok(cam)
        }

        /// Negotiated size and fourcc.
        pub fn format(&self) -> (u32, u32, String) {
            (self.width, self.height, fourcc_name(self.pixelformat))
        }

        fn buffer(&self, index: u32) -> Buffer {
            Buffer {
                index,
                type_: BUF_TYPE_VIDEO_CAPTURE,
                memory: MEMORY_MMAP,
                ..zeroed()
            }
        }

        fn queue(&self, index: u32) -> Result<(), CameraError> {
            let mut buf = self.buffer(index);
            xioctl(self.fd.as_raw_fd(), VIDIOC_QBUF, &mut buf).map_err(|e| CameraError::V4l2 {
                device: self.device.clone(),
                op: "VIDIOC_QBUF",
                source: e,
            })
        }

        /// A filled buffer, or `None` if none is ready (`EAGAIN`).
        fn dequeue(&self) -> Result<Option<Buffer>, CameraError> {
            let mut buf = self.buffer(0);
            match xioctl(self.fd.as_raw_fd(), VIDIOC_DQBUF, &mut buf) {
                Ok(()) => Ok(Some(buf)),
                Err(e) if e.raw_os_error() == Some(libc::EAGAIN) => Ok(None),
                Err(e) => Err(CameraError::V4l2 {
                    device: self.device.clone(),
                    op: "VIDIOC_DQBUF",
                    source: e,
                }),
            }
        }

        /// Wait up to the deadline for the descriptor to become readable.
        fn wait(&self, deadline: Instant) -> Result<(), CameraError> {
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Err(CameraError::Timeout {
                        device: self.device.clone(),
                        timeout: self.timeout,
                    });
                }
                let mut pfd = libc::pollfd {
                    fd: self.fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                };
                let ms = left.as_millis().clamp(1, i32::MAX as u128) as libc::c_int;
                // SAFETY: one valid pollfd.
                let r = unsafe { libc::poll(&mut pfd, 1, ms) };
                if r > 0 {
                    return Ok(());
                }
                if r < 0 {
                    let e = io::Error::last_os_error();
                    if e.kind() != io::ErrorKind::Interrupted {
                        return Err(CameraError::V4l2 {
                            device: self.device.clone(),
                            op: "poll",
                            source: e,
                        });
                    }
                }
            }
        }

        /// The newest filled buffer; older ready ones go back to the driver.
        fn newest(&self) -> Result<Buffer, CameraError> {
            let deadline = Instant::now() + self.timeout;
            loop {
                let Some(mut buf) = self.dequeue()? else {
                    self.wait(deadline)?;
                    continue;
                };
                while let Some(newer) = self.dequeue()? {
                    self.queue(buf.index)?;
                    buf = newer;
                }
                if buf.flags & BUF_FLAG_ERROR != 0 {
                    tracing::debug!(device = %self.device.display(), "dropping a corrupted frame");
                    self.queue(buf.index)?;
                    continue;
                }
                return Ok(buf);
            }
        }

        fn convert(&self, buf: &Buffer, frame: &mut Frame) -> Result<(), CameraError> {
            let map = &self.buffers[buf.index as usize];
            let used = (buf.bytesused as usize).min(map.len);
            // SAFETY: the driver filled `bytesused` bytes of this mapping and does not touch
            // it until we queue it again.
            let data = unsafe { std::slice::from_raw_parts(map.ptr as *const u8, used) };
            let bad = |reason: String| CameraError::BadFrame {
                device: self.device.clone(),
                reason,
            };
            match self.pixelformat {
                PIX_FMT_YUYV => {
                    let (w, h, stride) = (
                        self.width as usize,
                        self.height as usize,
                        self.bytesperline as usize,
                    );
                    let need = stride * (h - 1) + w * 2;
                    if used < need {
                        return Err(bad(format!("YUYV frame has {used} bytes, expected {need}")));
                    }
                    yuyv_to_rgb(data, w, h, stride, &mut frame.rgb);
                    frame.width = self.width;
                    frame.height = self.height;
                }
                _ => {
                    let mut reader = image::ImageReader::new(std::io::Cursor::new(data));
                    reader.set_format(image::ImageFormat::Jpeg);
                    let (w, h) = decode_rgb_into(reader, &mut frame.rgb)
                        .map_err(|e| bad(format!("MJPEG frame does not decode: {e}")))?;
                    frame.width = w;
                    frame.height = h;
                }
            }
            Ok(())
        }
    }

    impl FrameSource for V4l2Camera {
        fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
            let buf = self.newest()?;
            let converted = self.convert(&buf, frame);
            // The buffer goes back whether or not it converted.
            self.queue(buf.index)?;
            converted?;

            // The driver stamps buffers on CLOCK_MONOTONIC (the clock `Instant` uses on Linux);
            // carry the frame's age over to `Instant` and the wall clock.
            let age = if buf.flags & BUF_FLAG_TIMESTAMP_MASK == BUF_FLAG_TIMESTAMP_MONOTONIC {
                let mut now = libc::timespec {
                    tv_sec: 0,
                    tv_nsec: 0,
                };
                // SAFETY: a valid timespec out-pointer.
                unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut now) };
                let now_ns = now.tv_sec as i128 * 1_000_000_000 + now.tv_nsec as i128;
                let ts = buf.timestamp.tv_sec as i128 * 1_000_000_000
                    + buf.timestamp.tv_usec as i128 * 1_000;
                Duration::from_nanos((now_ns - ts).clamp(0, u64::MAX as i128) as u64)
            } else {
                Duration::ZERO
            };
            let now = Instant::now();
            frame.capture_time = now.checked_sub(age).unwrap_or(now);
            frame.stamp_ns = unix_now_ns().saturating_sub(age.as_nanos() as u64);
            frame.seq = self.seq;
            self.seq += 1;
            Ok(true)
        }
    }

    impl Drop for V4l2Camera {
        fn drop(&mut self) {
            if self.streaming {
                let mut ty = BUF_TYPE_VIDEO_CAPTURE as libc::c_int;
                let _ = xioctl(self.fd.as_raw_fd(), VIDIOC_STREAMOFF, &mut ty);
            }
            for m in &self.buffers {
                // SAFETY: each mapping came from mmap with this length and is unmapped once.
                unsafe { libc::munmap(m.ptr, m.len) };
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        /// Values printed by a C program including `linux/videodev2.h` on x86-64.
        #[test]
        fn ioctl_numbers_match_the_kernel_header() {
            assert_eq!(VIDIOC_QUERYCAP, 0x8068_5600);
            assert_eq!(VIDIOC_S_FMT, 0xc0d0_5605);
            assert_eq!(VIDIOC_REQBUFS, 0xc014_5608);
            assert_eq!(VIDIOC_QUERYBUF, 0xc058_5609);
            assert_eq!(VIDIOC_QBUF, 0xc058_560f);
            assert_eq!(VIDIOC_DQBUF, 0xc058_5611);
            assert_eq!(VIDIOC_STREAMON, 0x4004_5612);
            assert_eq!(VIDIOC_STREAMOFF, 0x4004_5613);
            assert_eq!(VIDIOC_S_PARM, 0xc0cc_5616);
            assert_eq!(PIX_FMT_YUYV, 0x5659_5559);
            assert_eq!(PIX_FMT_MJPEG, 0x4750_4a4d);
            assert_eq!(fourcc_name(PIX_FMT_MJPEG), "MJPG");
        }

        #[test]
        fn buffer_layout_matches_the_kernel_header() {
            assert_eq!(std::mem::offset_of!(Buffer, timestamp), 24);
            assert_eq!(std::mem::offset_of!(Buffer, timecode), 40);
            assert_eq!(std::mem::offset_of!(Buffer, sequence), 56);
            assert_eq!(std::mem::offset_of!(Buffer, m), 64);
            assert_eq!(std::mem::offset_of!(Buffer, length), 72);
            assert_eq!(std::mem::offset_of!(Format, fmt), 8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!(
            "dir:/tmp/x".parse::<SourceSpec>().unwrap(),
            SourceSpec::Dir("/tmp/x".into())
        );
        assert_eq!(
            "mcap:run.mcap".parse::<SourceSpec>().unwrap(),
            SourceSpec::Mcap("run.mcap".into())
        );
        let mock = |layout, frames| SourceSpec::Mock { layout, frames };
        for (spec, want) in [
            ("mock", mock(Layout::Easy, None)),
            ("mock:5", mock(Layout::Easy, Some(5))),
            ("mock:hard", mock(Layout::Hard, None)),
            ("mock:open:7", mock(Layout::Open, Some(7))),
            ("mock:7:hard", mock(Layout::Hard, Some(7))),
        ] {
            assert_eq!(spec.parse::<SourceSpec>().unwrap(), want, "{spec}");
        }
        assert_eq!(
            "v4l2:/dev/video0".parse::<SourceSpec>().unwrap(),
            SourceSpec::V4l2("/dev/video0".into())
        );
        for bad in [
            "",
            "webcam",
            "dir:",
            "usb:/dev/video0",
            "mock:many",
            "mock:hard:easy",
            "mock:3:4",
            "mock:",
        ] {
            assert!(
                matches!(bad.parse::<SourceSpec>(), Err(CameraError::BadSpec { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn stale_frames_are_rejected() {
        let mut f = Frame::new();
        let t0 = Instant::now();
        f.capture_time = t0;
        f.seq = 7;
        let max = Duration::from_millis(100);
        assert!(f.check_fresh(t0 + Duration::from_millis(100), max).is_ok());
        let err = f
            .check_fresh(t0 + Duration::from_millis(150), max)
            .unwrap_err();
        assert_eq!(err.age, Duration::from_millis(150));
        assert_eq!(err.seq, 7);
        // A capture time after `now` (stamped by another thread a moment later) is age zero.
        f.capture_time = t0 + Duration::from_millis(5);
        assert_eq!(f.age(t0), Duration::ZERO);
    }

    /// BT.601 limited range: black, white, and the standard red (Y 81, U 90, V 240).
    #[test]
    fn yuyv_converts_known_colours() {
        let src = [16, 128, 235, 128, 81, 90, 81, 240];
        let mut out = Vec::new();
        yuyv_to_rgb(&src, 2, 2, 4, &mut out);
        assert_eq!(&out[..6], &[0, 0, 0, 255, 255, 255]);
        assert_eq!(&out[6..], &[255, 0, 0, 255, 0, 0]);
    }

    #[test]
    fn yuyv_respects_the_row_stride() {
        // 2x2 image with 2 bytes of padding per row.
        let src = [16, 128, 16, 128, 9, 9, 235, 128, 235, 128, 9, 9];
        let mut out = Vec::new();
        yuyv_to_rgb(&src, 2, 2, 6, &mut out);
        assert_eq!(out, [0, 0, 0, 0, 0, 0, 255, 255, 255, 255, 255, 255]);
    }
}
