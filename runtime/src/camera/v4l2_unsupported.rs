//! V4L2 capture where it is not implemented: opening a camera says so.

use std::path::Path;

use super::{CameraError, Frame, FrameSource, SourceOptions};

/// V4L2 needs Linux on a 64-bit architecture whose ioctl numbers we encode (x86-64, aarch64,
/// riscv64); elsewhere opening one says so.
pub struct V4l2Camera(std::convert::Infallible);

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

impl FrameSource for V4l2Camera {
    fn next_frame_into(&mut self, _frame: &mut Frame) -> Result<bool, CameraError> {
        match self.0 {}
    }
}
