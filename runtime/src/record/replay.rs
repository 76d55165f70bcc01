//! Reading a run record back: [`Replay`] (streaming) and [`read_recording`] (all at once).

use super::*;

// Replay

/// An image message (`/camera`, `/goal/image`, `/goal/mask`) as recorded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordedImage {
    pub log_time_ns: u64,
    /// The MCAP message sequence; on `/camera`, the frame's `seq` mod 2^32.
    pub sequence: u32,
    pub image: CompressedImage,
}

impl RecordedImage {
    /// The capture stamp, ns.
    pub fn stamp_ns(&self) -> u64 {
        self.image.timestamp.to_ns()
    }

    fn image_format(&self) -> Option<ImageFormat> {
        match self.image.format.as_str() {
            "jpeg" | "jpg" => Some(ImageFormat::Jpeg),
            "png" => Some(ImageFormat::Png),
            _ => None,
        }
    }

    /// Decode to packed RGB into `out` (reusing its capacity). Returns `(width, height)`.
    pub fn decode_rgb_into(&self, out: &mut Vec<u8>) -> Result<(u32, u32), image::ImageError> {
        let mut reader = ImageReader::new(Cursor::new(&self.image.data[..]));
        match self.image_format() {
            Some(f) => reader.set_format(f),
            None => reader = reader.with_guessed_format()?,
        }
        crate::camera::decode_rgb_into(reader, out)
    }

    /// Decode a `/goal/mask` image to 0/1 (nonzero → 1). Returns `(mask, width, height)`.
    pub fn decode_mask(&self) -> Result<(Vec<u8>, u32, u32), image::ImageError> {
        let img = image::load_from_memory(&self.image.data)?.into_luma8();
        let (w, h) = img.dimensions();
        Ok((
            img.into_raw()
                .into_iter()
                .map(|v| u8::from(v != 0))
                .collect(),
            w,
            h,
        ))
    }
}

/// One message of a recording, parsed.
#[derive(Clone, Debug, PartialEq)]
pub enum ReplayEvent {
    Camera(RecordedImage),
    GoalImage(RecordedImage),
    GoalMask(RecordedImage),
    Step {
        log_time_ns: u64,
        step: PolicyStep,
    },
    Telemetry {
        log_time_ns: u64,
        telemetry: Telemetry,
    },
    Meta(RunMeta),
    /// A topic this reader does not know (a newer writer); skipped, not an error.
    Other {
        topic: String,
        log_time_ns: u64,
    },
}

/// Streams a recording in file order (which is write order). The whole file is not loaded.
pub struct Replay {
    path: PathBuf,
    reader: mcap::io::MessageReader<BufReader<File>>,
}

impl Replay {
    pub fn open(path: &Path) -> Result<Self, ReplayError> {
        let file = File::open(path).map_err(|source| ReplayError::Io {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self {
            path: path.to_owned(),
            reader: mcap::io::MessageReader::new(BufReader::new(file)),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The next message, or `None` at the end of the file.
    pub fn next_event(&mut self) -> Result<Option<ReplayEvent>, ReplayError> {
        let Some(msg) = self.reader.next() else {
            return Ok(None);
        };
        let msg = msg.map_err(|source| ReplayError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        let topic = msg.channel.topic.as_str();
        let json_err = |source| ReplayError::Json {
            path: self.path.clone(),
            topic: topic.to_owned(),
            sequence: msg.sequence,
            source,
        };
        let image = || -> Result<RecordedImage, ReplayError> {
            Ok(RecordedImage {
                log_time_ns: msg.log_time,
                sequence: msg.sequence,
                image: serde_json::from_slice(&msg.data).map_err(json_err)?,
            })
        };
        let event = match topic {
            TOPIC_CAMERA => ReplayEvent::Camera(image()?),
            TOPIC_GOAL_IMAGE => ReplayEvent::GoalImage(image()?),
            TOPIC_GOAL_MASK => ReplayEvent::GoalMask(image()?),
            TOPIC_STEP => ReplayEvent::Step {
                log_time_ns: msg.log_time,
                step: serde_json::from_slice(&msg.data).map_err(json_err)?,
            },
            TOPIC_TELEMETRY => ReplayEvent::Telemetry {
                log_time_ns: msg.log_time,
                telemetry: serde_json::from_slice(&msg.data).map_err(json_err)?,
            },
            TOPIC_META => ReplayEvent::Meta(serde_json::from_slice(&msg.data).map_err(json_err)?),
            other => ReplayEvent::Other {
                topic: other.to_owned(),
                log_time_ns: msg.log_time,
            },
        };
        Ok(Some(event))
    }

    /// The next `/camera` message, skipping everything else.
    pub fn next_camera(&mut self) -> Result<Option<RecordedImage>, ReplayError> {
        while let Some(e) = self.next_event()? {
            if let ReplayEvent::Camera(img) = e {
                return Ok(Some(img));
            }
        }
        Ok(None)
    }
}

impl Iterator for Replay {
    type Item = Result<ReplayEvent, ReplayError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_event().transpose()
    }
}

/// A decoded camera frame of a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayFrame {
    pub stamp_ns: u64,
    pub sequence: u32,
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// A whole recording in memory, images decoded: for tests and offline checks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    pub meta: Option<RunMeta>,
    /// `(rgb, width, height)`.
    pub goal_image: Option<(Vec<u8>, u32, u32)>,
    /// `(0/1 mask, width, height)`.
    pub goal_mask: Option<(Vec<u8>, u32, u32)>,
    pub frames: Vec<ReplayFrame>,
    pub steps: Vec<PolicyStep>,
    pub telemetry: Vec<(u64, Telemetry)>,
}

/// Read and decode a whole recording.
pub fn read_recording(path: &Path) -> Result<Recording, ReplayError> {
    let mut rec = Recording::default();
    let decode_err = |img: &RecordedImage, topic: &str, source| ReplayError::Decode {
        path: path.to_owned(),
        topic: topic.to_owned(),
        sequence: img.sequence,
        source,
    };
    for event in Replay::open(path)? {
        match event? {
            ReplayEvent::Camera(img) => {
                let mut rgb = Vec::new();
                let (width, height) = img
                    .decode_rgb_into(&mut rgb)
                    .map_err(|e| decode_err(&img, TOPIC_CAMERA, e))?;
                rec.frames.push(ReplayFrame {
                    stamp_ns: img.stamp_ns(),
                    sequence: img.sequence,
                    width,
                    height,
                    rgb,
                });
            }
            ReplayEvent::GoalImage(img) => {
                let mut rgb = Vec::new();
                let (w, h) = img
                    .decode_rgb_into(&mut rgb)
                    .map_err(|e| decode_err(&img, TOPIC_GOAL_IMAGE, e))?;
                rec.goal_image = Some((rgb, w, h));
            }
            ReplayEvent::GoalMask(img) => {
                rec.goal_mask = Some(
                    img.decode_mask()
                        .map_err(|e| decode_err(&img, TOPIC_GOAL_MASK, e))?,
                );
            }
            ReplayEvent::Step { step, .. } => rec.steps.push(step),
            ReplayEvent::Telemetry {
                log_time_ns,
                telemetry,
            } => rec.telemetry.push((log_time_ns, telemetry)),
            ReplayEvent::Meta(m) => rec.meta = Some(m),
            ReplayEvent::Other { .. } => {}
        }
    }
    Ok(rec)
}
