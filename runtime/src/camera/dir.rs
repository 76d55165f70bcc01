//! `dir:PATH`: the image files of a directory.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::ImageReader;

use super::{decode_rgb_into, CameraError, Frame, FrameSource};
use crate::clock::{self, Clock};

/// The image files of a directory, sorted by file name (byte order), then the end.
#[derive(Debug)]
pub struct DirSource {
    files: Vec<PathBuf>,
    next: usize,
    clock: Arc<dyn Clock>,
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
        Ok(Self {
            files,
            next: 0,
            clock: clock::system(),
        })
    }

    /// Stamp frames with `clock` instead of the system clock.
    pub fn with_clock(mut self, clock: Arc<dyn Clock>) -> Self {
        self.clock = clock;
        self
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
        frame.capture_time = self.clock.now();
        frame.stamp_ns = self.clock.unix_ns();
        frame.seq = self.next as u64;
        self.next += 1;
        Ok(true)
    }
}
