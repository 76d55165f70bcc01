//! Minimal V4L2 capture: `VIDIOC_QUERYCAP`, `S_FMT` (YUYV or MJPEG), `S_PARM` (frame rate,
//! best effort), `REQBUFS`/`QUERYBUF` + `mmap` of 4 buffers, `QBUF`/`DQBUF`, `STREAMON`/`OFF`.
//! The layouts below are `linux/videodev2.h` for 64-bit targets; the tests pin their sizes and
//! the ioctl numbers to the values the C header gives.
//!
//! Compiled on Linux for x86-64, aarch64 and riscv64 (the one `cfg` is on the module, in
//! `camera/mod.rs`); elsewhere `v4l2_unsupported.rs` stands in.

use std::ffi::{c_void, CString};
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{
    decode_rgb_into, yuyv_to_rgb, CameraError, Frame, FrameSource, SourceOptions, V4l2Format,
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
    /// The kernel's stamps give a frame's age; the clock gives `now`.
    clock: std::sync::Arc<dyn crate::clock::Clock>,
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
            xioctl(fd.as_raw_fd(), VIDIOC_S_FMT, &mut fmt).map_err(|e| err("VIDIOC_S_FMT", e))?;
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
        xioctl(fd.as_raw_fd(), VIDIOC_REQBUFS, &mut req).map_err(|e| err("VIDIOC_REQBUFS", e))?;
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
            clock: opts.clock.clone(),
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
        let now = self.clock.now();
        frame.capture_time = now.checked_sub(age).unwrap_or(now);
        frame.stamp_ns = self.clock.unix_ns().saturating_sub(age.as_nanos() as u64);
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
