//! Writing a run record: [`Recorder`].

use super::*;

/// How `/camera` frames are compressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraEncoding {
    /// Lossy, small; what a car run wants.
    Jpeg { quality: u8 },
    /// Lossless: a replay sees the exact pixels the policy saw.
    Png,
}

#[derive(Clone, Copy, Debug)]
pub struct RecorderOptions {
    pub camera: CameraEncoding,
    /// Close the open chunk when this much log time has passed since the last close.
    pub flush_interval: Duration,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            camera: CameraEncoding::Jpeg { quality: 90 },
            flush_interval: Duration::from_secs(1),
            chunk_size: 1 << 20,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Channels {
    camera: u16,
    goal_image: u16,
    goal_mask: u16,
    step: u16,
    telemetry: u16,
    meta: u16,
}

/// Writes a run to `path` via `path.tmp` (see the module header).
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    tmp_path: PathBuf,
    final_path: PathBuf,
    channels: Channels,
    opts: RecorderOptions,
    /// Next message sequence per channel (not `/camera`, which uses the frame's seq).
    seq: BTreeMap<u16, u32>,
    last_flush_ns: Option<u64>,
    image_buf: Vec<u8>,
    json_buf: Vec<u8>,
}

/// `FILE` → `FILE.tmp`.
pub fn tmp_path_for(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

impl Recorder {
    /// Start a recording that will appear at `path` when [`Self::finish`] succeeds. Fails if
    /// `path.tmp` exists (an unfinished run); an existing `path` is replaced at finish.
    pub fn create(path: &Path, opts: RecorderOptions) -> Result<Self, RecordError> {
        let tmp_path = tmp_path_for(path);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp_path)
            .map_err(|source| {
                if source.kind() == std::io::ErrorKind::AlreadyExists {
                    RecordError::TmpExists {
                        path: tmp_path.clone(),
                    }
                } else {
                    RecordError::Io {
                        path: tmp_path.clone(),
                        source,
                    }
                }
            })?;
        let mcap_err = |source| RecordError::Mcap {
            path: tmp_path.clone(),
            source,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("rocket-runtime ", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(opts.chunk_size))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;

        let no_meta = BTreeMap::new();
        let image = writer
            .add_schema(
                "foxglove.CompressedImage",
                "jsonschema",
                COMPRESSED_IMAGE_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let step = writer
            .add_schema(
                "rocket.PolicyStep",
                "jsonschema",
                POLICY_STEP_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let telemetry = writer
            .add_schema(
                "rocket.CarTelemetry",
                "jsonschema",
                TELEMETRY_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let meta = writer
            .add_schema("rocket.RunMeta", "jsonschema", RUN_META_SCHEMA.as_bytes())
            .map_err(mcap_err)?;
        let mut channel = |schema, topic| {
            writer
                .add_channel(schema, topic, "json", &no_meta)
                .map_err(mcap_err)
        };
        let channels = Channels {
            meta: channel(meta, TOPIC_META)?,
            goal_image: channel(image, TOPIC_GOAL_IMAGE)?,
            goal_mask: channel(image, TOPIC_GOAL_MASK)?,
            camera: channel(image, TOPIC_CAMERA)?,
            step: channel(step, TOPIC_STEP)?,
            telemetry: channel(telemetry, TOPIC_TELEMETRY)?,
        };
        Ok(Self {
            writer,
            final_path: path.to_owned(),
            tmp_path,
            channels,
            opts,
            seq: BTreeMap::new(),
            last_flush_ns: None,
            image_buf: Vec::new(),
            json_buf: Vec::new(),
        })
    }

    /// Where the data goes until [`Self::finish`].
    pub fn tmp_path(&self) -> &Path {
        &self.tmp_path
    }

    /// Where the recording appears after [`Self::finish`].
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    pub fn write_meta(&mut self, log_time_ns: u64, meta: &RunMeta) -> Result<(), RecordError> {
        self.write_json(self.channels.meta, TOPIC_META, log_time_ns, meta)
    }

    /// The S×S RGB goal image, as PNG.
    pub fn write_goal_image(
        &mut self,
        log_time_ns: u64,
        rgb: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(), RecordError> {
        self.encode_image(TOPIC_GOAL_IMAGE, rgb, width, height, 3, CameraEncoding::Png)?;
        let seq = self.next_seq(self.channels.goal_image);
        self.write_image_message(self.channels.goal_image, seq, log_time_ns, "goal", "png")
    }

    /// The S×S 0/1 goal mask, as a grayscale PNG with 1 written as 255 so it can be seen.
    pub fn write_goal_mask(
        &mut self,
        log_time_ns: u64,
        mask: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(), RecordError> {
        let visible: Vec<u8> = mask.iter().map(|&v| if v != 0 { 255 } else { 0 }).collect();
        self.encode_image(
            TOPIC_GOAL_MASK,
            &visible,
            width,
            height,
            1,
            CameraEncoding::Png,
        )?;
        let seq = self.next_seq(self.channels.goal_mask);
        self.write_image_message(self.channels.goal_mask, seq, log_time_ns, "goal", "png")
    }

    /// A camera frame, stamped with its capture stamp.
    pub fn write_camera(&mut self, frame: &Frame) -> Result<(), RecordError> {
        self.write_camera_rgb(
            frame.stamp_ns,
            frame.seq,
            &frame.rgb,
            frame.width,
            frame.height,
        )
    }

    pub fn write_camera_rgb(
        &mut self,
        stamp_ns: u64,
        seq: u64,
        rgb: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(), RecordError> {
        let encoding = self.opts.camera;
        self.encode_image(TOPIC_CAMERA, rgb, width, height, 3, encoding)?;
        let format = match encoding {
            CameraEncoding::Jpeg { .. } => "jpeg",
            CameraEncoding::Png => "png",
        };
        // The MCAP sequence is 32-bit; wrapping takes years at camera rates.
        self.write_image_message(self.channels.camera, seq as u32, stamp_ns, "camera", format)
    }

    pub fn write_step(&mut self, log_time_ns: u64, step: &PolicyStep) -> Result<(), RecordError> {
        self.write_json(self.channels.step, TOPIC_STEP, log_time_ns, step)
    }

    pub fn write_telemetry(
        &mut self,
        log_time_ns: u64,
        telemetry: &Telemetry,
    ) -> Result<(), RecordError> {
        self.write_json(
            self.channels.telemetry,
            TOPIC_TELEMETRY,
            log_time_ns,
            telemetry,
        )
    }

    /// Close the open chunk and push it to the file now.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.writer.flush().map_err(|source| RecordError::Mcap {
            path: self.tmp_path.clone(),
            source,
        })
    }

    /// Write the summary, sync, and rename `FILE.tmp` to `FILE`. Returns `FILE`.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        let tmp = self.tmp_path.clone();
        let io_err = |source| RecordError::Io {
            path: tmp.clone(),
            source,
        };
        self.writer.finish().map_err(|source| RecordError::Mcap {
            path: tmp.clone(),
            source,
        })?;
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        drop(file);
        std::fs::rename(&tmp, &self.final_path).map_err(|source| RecordError::Io {
            path: self.final_path.clone(),
            source,
        })?;
        // Make the rename itself durable; not every filesystem lets a directory be synced.
        if let Some(dir) = self.final_path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(self.final_path)
    }

    fn next_seq(&mut self, channel: u16) -> u32 {
        let s = self.seq.entry(channel).or_insert(0);
        let out = *s;
        *s = s.wrapping_add(1);
        out
    }

    fn encode_image(
        &mut self,
        topic: &'static str,
        pixels: &[u8],
        width: u32,
        height: u32,
        channels: u32,
        encoding: CameraEncoding,
    ) -> Result<(), RecordError> {
        let expected = width as usize * height as usize * channels as usize;
        if pixels.len() != expected {
            return Err(RecordError::ImageSize {
                topic,
                width,
                height,
                channels,
                expected,
                got: pixels.len(),
            });
        }
        let color = if channels == 1 {
            ExtendedColorType::L8
        } else {
            ExtendedColorType::Rgb8
        };
        self.image_buf.clear();
        let result = match encoding {
            CameraEncoding::Jpeg { quality } => {
                JpegEncoder::new_with_quality(&mut self.image_buf, quality)
                    .encode(pixels, width, height, color)
            }
            CameraEncoding::Png => {
                PngEncoder::new(&mut self.image_buf).write_image(pixels, width, height, color)
            }
        };
        result.map_err(|source| RecordError::Encode { topic, source })
    }

    /// `/camera`-style JSON around `self.image_buf`, written without building a string per
    /// field: `{"timestamp":{…},"frame_id":…,"format":…,"data":"<base64>"}`.
    fn write_image_message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time_ns: u64,
        frame_id: &str,
        format: &str,
    ) -> Result<(), RecordError> {
        let t = Time::from_ns(log_time_ns);
        let (frame_id, format) = (json_safe(frame_id)?, json_safe(format)?);
        let j = &mut self.json_buf;
        j.clear();
        // Writing to a Vec cannot fail.
        let _ = write!(
            j,
            r#"{{"timestamp":{{"sec":{},"nsec":{}}},"frame_id":"{}","format":"{}","data":""#,
            t.sec, t.nsec, frame_id, format
        );
        base64_encode_into(&self.image_buf, j);
        j.extend_from_slice(b"\"}");
        self.write_raw(channel, sequence, log_time_ns)
    }

    fn write_json<T: Serialize>(
        &mut self,
        channel: u16,
        topic: &'static str,
        log_time_ns: u64,
        value: &T,
    ) -> Result<(), RecordError> {
        self.json_buf.clear();
        serde_json::to_writer(&mut self.json_buf, value)
            .map_err(|source| RecordError::Json { topic, source })?;
        let seq = self.next_seq(channel);
        self.write_raw(channel, seq, log_time_ns)
    }

    fn write_raw(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let header = MessageHeader {
            channel_id: channel,
            sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        let mcap_err = |source| RecordError::Mcap {
            path: self.tmp_path.clone(),
            source,
        };
        self.writer
            .write_to_known_channel(&header, &self.json_buf)
            .map_err(mcap_err)?;
        let interval = self.opts.flush_interval.as_nanos() as u64;
        match self.last_flush_ns {
            None => self.last_flush_ns = Some(log_time_ns),
            Some(last) if log_time_ns.saturating_sub(last) >= interval => {
                self.writer.flush().map_err(mcap_err)?;
                self.last_flush_ns = Some(log_time_ns);
            }
            Some(_) => {}
        }
        Ok(())
    }
}

/// Our own frame ids and formats are plain ASCII words; refuse anything that would need JSON
/// escaping (in every build) rather than escape it on the hot path.
pub(super) fn json_safe(s: &str) -> Result<&str, RecordError> {
    if s.bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/')
    {
        Ok(s)
    } else {
        Err(RecordError::NotJsonSafe { value: s.into() })
    }
}
