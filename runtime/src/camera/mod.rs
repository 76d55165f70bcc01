//! Camera frames for `edge-run`: one [`FrameSource`] trait and four sources, picked by a spec
//! string (see [`SourceSpec`]):
//!
//! | spec              | source          | what                                              |
//! |-------------------|-----------------|---------------------------------------------------|
//! | `dir:PATH`        | [`DirSource`]   | the `.png`/`.jpg`/`.jpeg` files of PATH, by name  |
//! | `mcap:FILE`       | [`McapSource`]  | the `/camera` frames of a recording, in order     |
//! | `mock[:LAYOUT][:N]`| `MockCamera`   | the simulator's car room (easy, hard, open), N frames; feature `mock-camera` (default) |
//! | `v4l2:/dev/videoN`| [`V4l2Camera`]  | a Linux V4L2 camera, MMAP streaming, YUYV/MJPEG   |
//!
//! A [`Frame`] is packed RGB u8 (HWC) and carries its capture time, so the loop can reject a
//! stale frame ([`Frame::check_fresh`]) instead of acting on an old view. The hot loop calls
//! [`FrameSource::next_frame_into`] with one long-lived `Frame`, whose pixel buffer is reused:
//! after the first frame `mock` and `v4l2` in YUYV allocate nothing per frame; the file and
//! JPEG decoders (`dir`, `mcap`, MJPEG) still allocate inside the decoder.
//!
//! One module per source (`dir`, `mcap`, `mock`, `v4l2`). The mock camera needs the
//! simulator and sits behind the default `mock-camera` feature: a robot build
//! (`--no-default-features`) has no `voxel-sim` and says so when asked for `mock`.

use std::io::{BufRead, Seek};
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use image::{ColorType, DynamicImage, ImageDecoder, ImageReader};

use crate::clock::{self, Clock};
use crate::record::ReplayError;
use firmware_bridge::MockCarServer;

mod dir;
mod mcap;
#[cfg(feature = "mock-camera")]
mod mock;
// The one platform `cfg`: V4L2 is implemented where we encode its ioctls.
#[cfg_attr(
    not(all(
        target_os = "linux",
        any(
            target_arch = "x86_64",
            target_arch = "aarch64",
            target_arch = "riscv64"
        )
    )),
    path = "v4l2_unsupported.rs"
)]
mod v4l2;

pub use dir::DirSource;
pub use mcap::McapSource;
#[cfg(feature = "mock-camera")]
pub use mock::{follow_mock_car, MockCamera, Pose};
pub use v4l2::V4l2Camera;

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

pub use crate::clock::unix_now_ns;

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

/// The car room's layouts for `mock` (the simulator's `room::Layout`, named here so that
/// specs parse in a build without the simulator).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MockLayout {
    Easy,
    Hard,
    Open,
}

impl FromStr for MockLayout {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        match s {
            "easy" => Ok(Self::Easy),
            "hard" => Ok(Self::Hard),
            "open" => Ok(Self::Open),
            _ => Err(()),
        }
    }
}

/// The mock room at the mock car's pose ([`AnySource::mock_room_check`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RoomCheck {
    /// Within 0.5 m of the ball, ball in view.
    pub success: bool,
    /// The obstacle the car's footprint touches, by name.
    pub collision: Option<&'static str>,
}

/// Where the mock car starts in the room (`mock:…:start=…`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MockStart {
    /// `start=SEED`: the trial start pose `voxel_sim::room::trial_start(SEED)`.
    Seed(u64),
    /// `start=X,Y,YAW`: metres in the room frame and degrees (counter-clockwise from +x).
    Pose { x: f64, y: f64, yaw_deg: f64 },
}

impl FromStr for MockStart {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if let Ok(seed) = s.parse::<u64>() {
            return Ok(Self::Seed(seed));
        }
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<_>>()
            .unwrap_or_default();
        match v[..] {
            [x, y, yaw_deg] => Ok(Self::Pose { x, y, yaw_deg }),
            _ => Err(format!(
                "start={s:?} is neither a trial seed (an integer >= 0) nor X,Y,YAW \
                 (metres, metres, degrees)"
            )),
        }
    }
}

/// A parsed camera spec.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceSpec {
    Dir(PathBuf),
    Mcap(PathBuf),
    /// `mock` (endless, easy layout), `mock:N` (N frames), `mock:hard`, `mock:hard:N`,
    /// `mock:hard:start=S` (trial start pose `S`, see `voxel_sim::room::trial_start`),
    /// `mock:open:start=1.7,0,0` (a start pose)…
    Mock {
        layout: MockLayout,
        frames: Option<u64>,
        start: Option<MockStart>,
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
                layout: MockLayout::Easy,
                frames: None,
                start: None,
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
                let (mut layout, mut frames, mut start) = (None, None, None);
                for part in rest.split(':') {
                    if let Some(text) = part.strip_prefix("start=") {
                        let st = text
                            .parse::<MockStart>()
                            .map_err(|e| bad(&format!("mock:{rest}: {e}")))?;
                        if start.replace(st).is_some() {
                            return Err(bad("mock takes one start="));
                        }
                    } else if let Ok(n) = part.parse::<u64>() {
                        if frames.replace(n).is_some() {
                            return Err(bad("mock takes one frame count"));
                        }
                    } else if let Ok(l) = part.parse::<MockLayout>() {
                        if layout.replace(l).is_some() {
                            return Err(bad("mock takes one layout"));
                        }
                    } else {
                        return Err(bad(&format!(
                            "mock:{rest}: {part:?} is neither a frame count, a layout \
                             (easy, hard, open) nor start=SEED; expected \
                             mock[:LAYOUT][:N][:start=SEED]"
                        )));
                    }
                }
                Ok(Self::Mock {
                    layout: layout.unwrap_or(MockLayout::Easy),
                    frames,
                    start,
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
#[derive(Clone, Debug)]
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
    /// What stamps `capture_time` (and, but for `mcap`, `stamp_ns`), and paces `mcap` replays.
    pub clock: Arc<dyn Clock>,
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
            clock: clock::system(),
        }
    }
}

/// Any of the sources; an enum rather than a `Box<dyn>` so the loop can reach the mock's pose.
pub enum AnySource {
    Dir(DirSource),
    /// Boxed: the MCAP reader's state is large.
    Mcap(Box<McapSource>),
    /// Boxed: the renderer's scratch buffers are inline.
    #[cfg(feature = "mock-camera")]
    Mock(Box<MockCamera>),
    V4l2(V4l2Camera),
}

impl AnySource {
    /// The mock camera, to move it with the simulated car.
    #[cfg(feature = "mock-camera")]
    pub fn as_mock_mut(&mut self) -> Option<&mut MockCamera> {
        match self {
            AnySource::Mock(m) => Some(&mut **m),
            _ => None,
        }
    }

    /// Puts the mock camera at the car config's camera height; other sources are real cameras.
    pub fn set_mock_camera_height(&mut self, _metres: f64) {
        #[cfg(feature = "mock-camera")]
        if let AnySource::Mock(m) = self {
            m.room_mut().camera_height = _metres;
        }
    }

    /// Points the mock camera where the mock car is (the closed loop); nothing for others.
    pub fn follow_mock_car(&mut self, _car: &MockCarServer) {
        #[cfg(feature = "mock-camera")]
        if let AnySource::Mock(m) = self {
            follow_mock_car(m, _car);
        }
    }

    /// With the mock camera on the mock car: the room's success rule at the car's pose now.
    pub fn mock_room_success(&mut self, car: &MockCarServer) -> Option<bool> {
        self.mock_room_check(car).map(|c| c.success)
    }

    /// With the mock camera on the mock car: the room's success rule and what the car touches
    /// at its pose now.
    pub fn mock_room_check(&mut self, _car: &MockCarServer) -> Option<RoomCheck> {
        #[cfg(feature = "mock-camera")]
        if let AnySource::Mock(m) = self {
            follow_mock_car(m, _car);
            return Some(RoomCheck {
                success: m.success(),
                collision: m.collision(),
            });
        }
        None
    }
}

impl FrameSource for AnySource {
    fn next_frame_into(&mut self, frame: &mut Frame) -> Result<bool, CameraError> {
        match self {
            AnySource::Dir(s) => s.next_frame_into(frame),
            AnySource::Mcap(s) => s.next_frame_into(frame),
            #[cfg(feature = "mock-camera")]
            AnySource::Mock(s) => s.next_frame_into(frame),
            AnySource::V4l2(s) => s.next_frame_into(frame),
        }
    }
}

/// Open the source a spec names.
pub fn open_source(spec: &str, opts: &SourceOptions) -> Result<AnySource, CameraError> {
    Ok(match spec.parse::<SourceSpec>()? {
        SourceSpec::Dir(dir) => {
            AnySource::Dir(DirSource::open(&dir)?.with_clock(opts.clock.clone()))
        }
        SourceSpec::Mcap(file) => AnySource::Mcap(Box::new(
            McapSource::open(&file, opts.replay_realtime)?.with_clock(opts.clock.clone()),
        )),
        #[cfg(feature = "mock-camera")]
        SourceSpec::Mock {
            layout,
            frames,
            start,
        } => {
            let mut m = MockCamera::with_layout(opts.width, opts.height, layout.into())
                .with_clock(opts.clock.clone());
            m.frame_limit = frames;
            match start {
                Some(MockStart::Seed(seed)) => m.set_start(voxel_sim::room::trial_start(seed)),
                Some(MockStart::Pose { x, y, yaw_deg }) => m.set_start(voxel_sim::room::CarPose {
                    x,
                    y,
                    yaw: yaw_deg.to_radians(),
                    pitch: 0.0,
                }),
                None => {}
            }
            AnySource::Mock(Box::new(m))
        }
        #[cfg(not(feature = "mock-camera"))]
        SourceSpec::Mock { .. } => {
            return Err(CameraError::Unsupported {
                what: "this build has no mock camera: it needs the simulator (the \
                       `mock-camera` feature, on by default)"
                    .into(),
            })
        }
        SourceSpec::V4l2(device) => AnySource::V4l2(V4l2Camera::open(&device, opts)?),
    })
}

// ---------------------------------------------------------------------------------------------
// YUYV, the usual V4L2 webcam format (platform-independent, so it is tested everywhere)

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
        let mock = |layout, frames| SourceSpec::Mock {
            layout,
            frames,
            start: None,
        };
        for (spec, want) in [
            ("mock", mock(MockLayout::Easy, None)),
            ("mock:5", mock(MockLayout::Easy, Some(5))),
            ("mock:hard", mock(MockLayout::Hard, None)),
            ("mock:open:7", mock(MockLayout::Open, Some(7))),
            ("mock:7:hard", mock(MockLayout::Hard, Some(7))),
            (
                "mock:hard:start=3",
                SourceSpec::Mock {
                    layout: MockLayout::Hard,
                    frames: None,
                    start: Some(MockStart::Seed(3)),
                },
            ),
            (
                "mock:start=0:9",
                SourceSpec::Mock {
                    layout: MockLayout::Easy,
                    frames: Some(9),
                    start: Some(MockStart::Seed(0)),
                },
            ),
            (
                "mock:open:start=1.5,-0.25,90",
                SourceSpec::Mock {
                    layout: MockLayout::Open,
                    frames: None,
                    start: Some(MockStart::Pose {
                        x: 1.5,
                        y: -0.25,
                        yaw_deg: 90.0,
                    }),
                },
            ),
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
            "mock:start=",
            "mock:start=-1",
            "mock:start=1:start=2",
            "mock:start=1,2",
            "mock:start=1,2,x",
            "mock:start=1,2,inf",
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
