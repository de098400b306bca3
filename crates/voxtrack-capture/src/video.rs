//! Video files through FFmpeg's libraries (feature `video`, crate `ffmpeg-next`).
//!
//! [`VideoReader`] decodes one video stream sequentially: reading frame `k + 1` after frame
//! `k` decodes one frame; reading forward skips by decoding; reading backward reopens the
//! file. The decoded frame, the RGB frame and the colour converter are kept between calls, so
//! the caller's buffer is filled without a per-frame allocation on our side (FFmpeg's demuxer
//! still allocates its packets).

use std::path::{Path, PathBuf};

use ffmpeg_next as ffmpeg;
use voxtrack_core::RgbImage;

use crate::CaptureError;

fn video_error(path: &Path, what: &str, e: impl std::fmt::Display) -> CaptureError {
    CaptureError::Video { path: path.to_path_buf(), message: format!("{what}: {e}") }
}

/// A video file being decoded front to back.
pub struct VideoReader {
    path: PathBuf,
    input: ffmpeg::format::context::Input,
    stream_index: usize,
    decoder: ffmpeg::decoder::Video,
    scaler: ffmpeg::software::scaling::Context,
    packet: ffmpeg::Packet,
    decoded: ffmpeg::frame::Video,
    rgb: ffmpeg::frame::Video,
    /// Index of the next frame the decoder will give.
    next_index: usize,
    /// End of file reached and the decoder drained.
    finished: bool,
    eof_sent: bool,
    fps: Option<f64>,
    width: usize,
    height: usize,
}

impl std::fmt::Debug for VideoReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoReader")
            .field("path", &self.path)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("next_index", &self.next_index)
            .finish()
    }
}

impl VideoReader {
    /// Opens the file's best video stream.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, CaptureError> {
        let path = path.as_ref().to_path_buf();
        ffmpeg::init().map_err(|e| video_error(&path, "initialising FFmpeg", e))?;
        // FFmpeg's own log would print warnings of damaged frames straight to stderr: our
        // errors carry what matters.
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Fatal);
        let input = ffmpeg::format::input(&path).map_err(|e| video_error(&path, "opening", e))?;
        let stream = input
            .streams()
            .best(ffmpeg::media::Type::Video)
            .ok_or_else(|| video_error(&path, "opening", "no video stream"))?;
        let stream_index = stream.index();
        let rate = stream.avg_frame_rate();
        let fps = (rate.denominator() != 0)
            .then(|| f64::from(rate.numerator()) / f64::from(rate.denominator()))
            .filter(|f| f.is_finite() && *f > 0.0);
        let mut context = ffmpeg::codec::context::Context::from_parameters(stream.parameters())
            .map_err(|e| video_error(&path, "reading codec parameters", e))?;
        // Frame threads (count 0 = as many as FFmpeg thinks useful): H.264 at 1080×1920
        // decodes ~2× faster on 2 cores.
        context.set_threading(ffmpeg::threading::Config {
            kind: ffmpeg::threading::Type::Frame,
            ..ffmpeg::threading::Config::default()
        });
        let decoder = context.decoder().video().map_err(|e| video_error(&path, "opening the decoder", e))?;
        let (width, height) = (decoder.width() as usize, decoder.height() as usize);
        if width == 0 || height == 0 {
            return Err(video_error(&path, "opening", format!("frame size {width}x{height}")));
        }
        let scaler = ffmpeg::software::scaling::Context::get(
            decoder.format(),
            decoder.width(),
            decoder.height(),
            ffmpeg::format::Pixel::RGB24,
            decoder.width(),
            decoder.height(),
            ffmpeg::software::scaling::Flags::BILINEAR,
        )
        .map_err(|e| video_error(&path, "creating the RGB converter", e))?;
        Ok(Self {
            path,
            input,
            stream_index,
            decoder,
            scaler,
            packet: ffmpeg::Packet::empty(),
            decoded: ffmpeg::frame::Video::empty(),
            rgb: ffmpeg::frame::Video::empty(),
            next_index: 0,
            finished: false,
            eof_sent: false,
            fps,
            width,
            height,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frame width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The stream's average frame rate, when the container gives one.
    pub fn fps(&self) -> Option<f64> {
        self.fps
    }

    /// Decodes the next frame into `self.decoded`; `false` at the end.
    fn decode_next(&mut self) -> Result<bool, CaptureError> {
        if self.finished {
            return Ok(false);
        }
        loop {
            match self.decoder.receive_frame(&mut self.decoded) {
                Ok(()) => {
                    self.next_index += 1;
                    return Ok(true);
                }
                Err(ffmpeg::Error::Eof) => {
                    self.finished = true;
                    return Ok(false);
                }
                Err(ffmpeg::Error::Other { errno }) if errno == ffmpeg::error::EAGAIN => {}
                Err(e) => {
                    return Err(video_error(&self.path, &format!("decoding frame {}", self.next_index), e));
                }
            }
            if self.eof_sent {
                // Draining and the decoder asks for more: nothing left.
                self.finished = true;
                return Ok(false);
            }
            // Feed packets of our stream until the decoder takes one.
            loop {
                match self.packet.read(&mut self.input) {
                    Ok(()) if self.packet.stream() == self.stream_index => {
                        match self.decoder.send_packet(&self.packet) {
                            Ok(()) => break,
                            // A damaged packet: skip it, as ffmpeg(1) does.
                            Err(ffmpeg::Error::InvalidData) => continue,
                            Err(e) => return Err(video_error(&self.path, "sending a packet", e)),
                        }
                    }
                    Ok(()) => {}
                    Err(ffmpeg::Error::Eof) => {
                        self.decoder.send_eof().map_err(|e| video_error(&self.path, "flushing", e))?;
                        self.eof_sent = true;
                        break;
                    }
                    Err(e) => return Err(video_error(&self.path, "reading a packet", e)),
                }
            }
        }
    }

    /// Goes back to the first frame (reopens the file: seeking is not frame-exact in every
    /// container).
    fn rewind(&mut self) -> Result<(), CaptureError> {
        *self = Self::open(&self.path)?;
        Ok(())
    }

    /// Skips to the decoded frame `index` (reopening when it lies behind).
    fn decode_to(&mut self, index: usize) -> Result<(), CaptureError> {
        if index + 1 < self.next_index || (index + 1 == self.next_index && self.finished) {
            self.rewind()?;
        }
        while self.next_index <= index {
            if !self.decode_next()? {
                return Err(CaptureError::FrameOutOfRange { index, count: self.next_index });
            }
        }
        Ok(())
    }

    /// Decodes frame `index` (0-based) into `out`, which is resized only when its size differs.
    pub fn read_into(&mut self, index: usize, out: &mut RgbImage) -> Result<(), CaptureError> {
        if index + 1 != self.next_index || self.finished {
            self.decode_to(index)?;
        }
        if self.decoded.width() as usize != self.width || self.decoded.height() as usize != self.height {
            return Err(video_error(
                &self.path,
                &format!("frame {index}"),
                format!(
                    "size changed from {}x{} to {}x{}",
                    self.width,
                    self.height,
                    self.decoded.width(),
                    self.decoded.height()
                ),
            ));
        }
        self.scaler
            .run(&self.decoded, &mut self.rgb)
            .map_err(|e| video_error(&self.path, &format!("converting frame {index} to RGB"), e))?;
        if out.width() != self.width || out.height() != self.height {
            *out = RgbImage::new(self.width, self.height);
        }
        let stride = self.rgb.stride(0);
        let row_bytes = self.width * 3;
        let data = self.rgb.data(0);
        for (y, row) in out.as_raw_mut().chunks_exact_mut(row_bytes).enumerate() {
            let start = y * stride;
            let Some(src) = data.get(start..start + row_bytes) else {
                return Err(video_error(&self.path, &format!("frame {index}"), "short RGB buffer"));
            };
            row.copy_from_slice(src);
        }
        Ok(())
    }

    /// Counts the decodable frames by decoding the whole file (containers' frame counts are
    /// not exact: utrecht's AVIs announce 428 and decode 426). Leaves the reader at the start.
    pub fn count_frames(&mut self) -> Result<usize, CaptureError> {
        if self.next_index > 0 {
            self.rewind()?;
        }
        while self.decode_next()? {}
        let count = self.next_index;
        self.rewind()?;
        Ok(count)
    }
}
