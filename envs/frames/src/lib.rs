//! praxis-frames: frames to image bytes (JPEG or PNG) for the model's data URLs and for recordings, and the click
//! overlay drawn on frames for people looking at replays ([`overlay`]).
//!
//! Runs on the loop's env threads (or the thread of a Python env's call), once per frame. JPEG is [`flat_jpeg`],
//! pure Rust in every build, which writes exactly the bytes libjpeg-turbo 3 writes at the same settings (the
//! `turbojpeg` feature's tests hold the two side by side) and skips the work a flat-coloured block does not need. The run manifest names the encoder
//! ([`jpeg_encoder_name`]), because what the model was sent is part of a run's settings.

mod flat_jpeg;
pub mod overlay;

use praxis_envs::Frame;
use serde::{Deserialize, Serialize};

/// How frames are encoded into data URLs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    /// JPEG, quality 85, 4:2:0 (small; what most servers expect).
    Jpeg,
    /// PNG (lossless).
    Png,
}

/// A frame encoded for the model (and the recording).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodedFrame {
    /// `image/jpeg` or `image/png`.
    pub mime: &'static str,
    /// The file bytes.
    pub bytes: Vec<u8>,
}

impl EncodedFrame {
    /// As a `data:` URL.
    pub fn data_url(&self) -> String {
        use base64::Engine;
        // Written in place: `format!` around `encode` would allocate and copy the ~80 KB twice.
        let mut url =
            String::with_capacity(19 + self.mime.len() + base64::encoded_len(self.bytes.len(), true).unwrap_or(0));
        url.push_str("data:");
        url.push_str(self.mime);
        url.push_str(";base64,");
        base64::engine::general_purpose::STANDARD.encode_string(&self.bytes, &mut url);
        url
    }

    /// `jpeg` or `png`, as Foxglove's CompressedImage names formats.
    pub fn format(&self) -> &'static str {
        if self.mime == "image/png" { "png" } else { "jpeg" }
    }
}

/// Why a frame could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The frame's size is outside what a JPEG holds.
    #[error("a JPEG is 1 to 65535 pixels a side, not {width}x{height}")]
    OutOfRange {
        /// Its width, pixels.
        width: usize,
        /// Its height, pixels.
        height: usize,
    },
    /// The frame's buffer does not match its size.
    #[error("frame of {width}x{height} has {have} bytes, not {need}")]
    BufferSize {
        /// Its width, pixels.
        width: usize,
        /// Its height, pixels.
        height: usize,
        /// The bytes it has.
        have: usize,
        /// The bytes its size needs (three a pixel).
        need: usize,
    },
    /// The PNG encoder failed.
    #[error("{message}")]
    Png {
        /// The encoder's message (its error type is neither `Clone` nor `Eq`).
        message: String,
    },
    /// libjpeg-turbo failed.
    #[error("{message}")]
    Turbo {
        /// libjpeg-turbo's message.
        message: String,
    },
}

/// Encodes a frame as JPEG or PNG.
pub fn encode_frame(frame: &Frame, format: ImageFormat) -> Result<EncodedFrame, FrameError> {
    match format {
        ImageFormat::Png => Ok(EncodedFrame {
            mime: "image/png",
            bytes: frame.to_png().map_err(|e| FrameError::Png { message: e.to_string() })?,
        }),
        // Quality 85 keeps 8 px labels legible.
        ImageFormat::Jpeg => encode_jpeg(frame, 85),
    }
}

/// A frame for the log only: downscaled by `scale` (a box filter; 1 keeps the size), then JPEG at `quality`.
pub fn encode_log_frame(frame: &Frame, scale: u32, quality: u8) -> Result<EncodedFrame, FrameError> {
    let scale = scale.max(1);
    if scale == 1 {
        return encode_jpeg(frame, quality);
    }
    let (w, h) = (frame.width / scale, frame.height / scale);
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    let n = scale * scale;
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0u32; 3];
            for dy in 0..scale {
                let row = ((y * scale + dy) * frame.width + x * scale) as usize * 3;
                for px in frame.rgb[row..row + scale as usize * 3].chunks_exact(3) {
                    sum[0] += u32::from(px[0]);
                    sum[1] += u32::from(px[1]);
                    sum[2] += u32::from(px[2]);
                }
            }
            rgb.extend(sum.map(|s| ((s + n / 2) / n) as u8));
        }
    }
    encode_jpeg(&Frame::new(w, h, rgb), quality)
}

/// The JPEG encoder, as the run manifest records it.
pub fn jpeg_encoder_name() -> &'static str {
    "libjpeg-turbo 3 bytes (praxis flat_jpeg)"
}

/// Whether a run made with JPEG encoder `recorded` sent the model the bytes this build sends: the same encoder,
/// or libjpeg-turbo 3 itself (which builds with the `turbojpeg` feature used before `flat_jpeg` wrote its bytes).
pub fn same_jpeg_bytes(recorded: &str) -> bool {
    recorded == jpeg_encoder_name() || recorded == "libjpeg-turbo 3"
}

/// Encodes RGB8 as baseline JPEG with 4:2:0 chroma (as cameras and most JPEGs; it halves the colour work): the
/// bytes libjpeg-turbo 3 writes at `quality`. Built with the `turbojpeg` feature, frames with fewer flat blocks
/// (MuJoCo's, AI2-THOR's, and house views full of near objects) go to libjpeg-turbo itself, whose SIMD code is
/// faster on them (about 4x on smooth-shaded frames); the bytes are the same either way.
pub fn encode_jpeg(frame: &Frame, quality: u8) -> Result<EncodedFrame, FrameError> {
    use std::cell::RefCell;
    thread_local! {
        // One output buffer per encoding thread, grown to the largest frame yet: the result is copied out.
        static OUTPUT: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    }
    let (width, height) = jpeg_size(frame)?;
    // Break-even is near three quarters of the blocks flat: measured on 720 frames of calls-mini's episodes, by
    // tenths of flat share, flat_jpeg took 1.41x libjpeg-turbo's CPU time at 0.46-0.61 flat, 1.02x at 0.72-0.76,
    // 0.93x at 0.76-0.79 and 0.24x at 0.97-1.
    #[cfg(feature = "turbojpeg")]
    if flat_jpeg::flat_share(&frame.rgb, width, height) < 0.75 {
        return encode_with_libjpeg_turbo(frame, quality);
    }
    OUTPUT.with(|out| {
        let mut out = out.borrow_mut();
        flat_jpeg::encode(&frame.rgb, width, height, quality, &mut out);
        Ok(EncodedFrame { mime: "image/jpeg", bytes: out.to_vec() })
    })
}

/// The frame's width and height, checked for a JPEG: 1 to 65535 pixels a side, three bytes a pixel.
fn jpeg_size(frame: &Frame) -> Result<(usize, usize), FrameError> {
    let (width, height) = (frame.width as usize, frame.height as usize);
    if width == 0 || height == 0 || width > 65_535 || height > 65_535 {
        return Err(FrameError::OutOfRange { width, height });
    }
    if frame.rgb.len() != width * height * 3 {
        let (have, need) = (frame.rgb.len(), width * height * 3);
        return Err(FrameError::BufferSize { width, height, have, need });
    }
    Ok((width, height))
}

/// The same bytes through libjpeg-turbo itself, whose SIMD code is the faster on smooth images (and the reference
/// `flat_jpeg` is tested against).
#[cfg(feature = "turbojpeg")]
pub fn encode_with_libjpeg_turbo(frame: &Frame, quality: u8) -> Result<EncodedFrame, FrameError> {
    use std::cell::RefCell;
    thread_local! {
        // One compressor per encoding thread: its set-up and buffers are reused frame after frame.
        static COMPRESSOR: RefCell<Option<turbojpeg::Compressor>> = const { RefCell::new(None) };
        // And one output buffer of libjpeg-turbo's worst-case size, written from the start each frame (only the
        // pages a frame reaches are ever touched): left to itself, libjpeg-turbo grows its own buffer from
        // 4 KB by doubling, a malloc and copy each time, and the crate then copies the result out again.
        static OUTPUT: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    }
    let (width, height) = jpeg_size(frame)?;
    let image = turbojpeg::Image {
        pixels: frame.rgb.as_slice(),
        width,
        pitch: width * 3,
        height,
        format: turbojpeg::PixelFormat::RGB,
    };
    let turbo = |e: turbojpeg::Error| FrameError::Turbo { message: e.to_string() };
    COMPRESSOR.with(|cell| {
        let mut slot = cell.borrow_mut();
        let compressor = match slot.as_mut() {
            Some(c) => c,
            None => slot.insert(turbojpeg::Compressor::new().map_err(turbo)?),
        };
        compressor.set_quality(i32::from(quality.clamp(1, 100))).map_err(turbo)?;
        compressor.set_subsamp(turbojpeg::Subsamp::Sub2x2).map_err(turbo)?;
        OUTPUT.with(|out| {
            let mut out = out.borrow_mut();
            let worst = turbojpeg::compressed_buf_len(width, height, turbojpeg::Subsamp::Sub2x2).map_err(turbo)?;
            if out.len() < worst {
                *out = vec![0; worst];
            }
            let len = compressor.compress_to_slice(image, &mut out).map_err(turbo)?;
            Ok(EncodedFrame { mime: "image/jpeg", bytes: out[..len].to_vec() })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rendered house frame at 640x480.
    fn house_frame(seed: u64, yaw: u32) -> Frame {
        use praxis_house::render::render;
        use praxis_house::{GridPose, RenderConfig, generate_scene};
        let scene = generate_scene(seed, None);
        render(&scene, &GridPose { x: scene.agent.x, y: scene.agent.y, yaw, tilt: 0 }, None, &RenderConfig::default())
            .frame
    }

    #[test]
    fn the_jpeg_bytes_of_a_house_frame_are_pinned() {
        // libjpeg-turbo 3's bytes for this frame at quality 85, 4:2:0 (the `turbojpeg` tests check that it is).
        use sha2::Digest;
        let bytes = encode_jpeg(&house_frame(3, 0), 85).unwrap().bytes;
        let hex: String = sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!((bytes.len(), hex.as_str()), (PINNED_LEN, PINNED_SHA256));
    }

    #[cfg(feature = "turbojpeg")]
    #[test]
    fn the_pinned_jpeg_bytes_are_libjpeg_turbos() {
        use sha2::Digest;
        let frame = house_frame(3, 0);
        let theirs = encode_with_libjpeg_turbo(&frame, 85).unwrap().bytes;
        let hex: String = sha2::Sha256::digest(&theirs).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!((theirs.len(), hex.as_str()), (PINNED_LEN, PINNED_SHA256));
    }

    const PINNED_LEN: usize = 18_925;
    const PINNED_SHA256: &str = "bd5910ee415842b5810a2f48a8150e7966355fa3f9915bec9bbb0443109608d3";

    /// Asserts that `flat_jpeg` writes libjpeg-turbo's bytes for an RGB8 image at `quality`; `what` names the case.
    #[cfg(feature = "turbojpeg")]
    fn assert_libjpeg_turbos_bytes(rgb: &[u8], width: usize, height: usize, quality: u8, what: &str) {
        let mut ours = Vec::new();
        flat_jpeg::encode(rgb, width, height, quality, &mut ours);
        let frame = Frame::new(width as u32, height as u32, rgb.to_vec());
        let theirs = encode_with_libjpeg_turbo(&frame, quality).unwrap().bytes;
        assert!(
            ours == theirs,
            "{what} {width}x{height} q{quality}: {} vs {} bytes, first difference at {:?}",
            ours.len(),
            theirs.len(),
            ours.iter().zip(&theirs).position(|(a, b)| a != b)
        );
    }

    #[cfg(feature = "turbojpeg")]
    #[test]
    fn the_flat_encoder_writes_libjpeg_turbos_bytes_for_house_frames() {
        use praxis_house::render::render;
        use praxis_house::{GridPose, RenderConfig, generate_scene};
        for (seed, (w, h)) in
            (0..12).zip([(640, 480), (320, 240), (97, 61), (640, 480), (33, 18), (1, 1)].iter().cycle())
        {
            let config = RenderConfig { width: *w, height: *h, ..RenderConfig::default() };
            let scene = generate_scene(seed, None);
            for yaw in [0, 5] {
                let frame =
                    render(&scene, &GridPose { x: scene.agent.x, y: scene.agent.y, yaw, tilt: 0 }, None, &config).frame;
                for quality in [85, 50, 97] {
                    let what = format!("seed {seed} yaw {yaw}");
                    assert_libjpeg_turbos_bytes(&frame.rgb, *w as usize, *h as usize, quality, &what);
                }
            }
        }
    }

    #[cfg(feature = "turbojpeg")]
    #[test]
    fn the_flat_encoder_writes_libjpeg_turbos_bytes_for_noise_gradients_and_edges() {
        // Noise gives large coefficients and every run length; gradients, long zero runs; sizes, every padding.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) as u32
        };
        for case in 0..60 {
            let (w, h) = (1 + next() as usize % 70, 1 + next() as usize % 50);
            let kind = case % 3;
            let rgb: Vec<u8> = (0..w * h * 3)
                .map(|i| match kind {
                    0 => next() as u8,
                    1 => ((i / 3 % w) * 255 / w + (i % 3) * 40) as u8,
                    _ => {
                        if (i / 3 / w / 5 + i / 3 % w / 7) % 2 == 0 {
                            250
                        } else {
                            (i % 3 * 100) as u8
                        }
                    }
                })
                .collect();
            for quality in [1, 30, 85, 100] {
                assert_libjpeg_turbos_bytes(&rgb, w, h, quality, &format!("case {case}"));
            }
        }
    }

    #[test]
    fn jpeg_round_trips_close_to_the_frame() {
        // A flat-shaded test card: two colour blocks and a gradient band, like the house world's frames.
        let (w, h) = (64u32, 48u32);
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let px = if y < 16 {
                    [200, 40, 40]
                } else if y < 32 {
                    [40, 40, 200]
                } else {
                    [(x * 4) as u8, 128, 60]
                };
                rgb.extend(px);
            }
        }
        let frame = Frame::new(w, h, rgb);
        let encoded = encode_jpeg(&frame, 85).unwrap();
        assert_eq!(&encoded.bytes[..2], &[0xFF, 0xD8], "starts with SOI");
        assert_eq!(encoded.format(), "jpeg");
        let pixels = zune_jpeg::JpegDecoder::new(std::io::Cursor::new(&encoded.bytes)).decode().unwrap();
        assert_eq!(pixels.len(), frame.rgb.len());
        // 4:2:0 smears colour across the red/blue edge; away from edges the frame must come back nearly exact.
        let mean = pixels.iter().zip(frame.rgb.iter()).map(|(a, b)| f64::from(a.abs_diff(*b))).sum::<f64>()
            / pixels.len() as f64;
        assert!(mean < 4.0, "{}: mean channel error {mean:.2}", jpeg_encoder_name());
        for (x, y) in [(8usize, 4usize), (40, 24), (32, 44)] {
            let i = (y * w as usize + x) * 3;
            let worst = (0..3).map(|c| pixels[i + c].abs_diff(frame.rgb[i + c])).max().unwrap();
            assert!(worst <= 12, "{}: pixel ({x}, {y}) off by {worst}", jpeg_encoder_name());
        }
    }
}
