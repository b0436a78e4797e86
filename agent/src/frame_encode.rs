//! Frames to image bytes: JPEG (libjpeg-turbo with the `turbojpeg` feature, else the pure-Rust jpeg-encoder) or
//! PNG, for the model's data URLs and for recordings.
//!
//! Runs on tokio's blocking pool, once per frame. The two JPEG encoders give different bytes for the same frame,
//! so the run manifest names the one used ([`jpeg_encoder_name`]) and a resumed run must use the same.

use praxis_envs::Frame;
use serde::{Deserialize, Serialize};

/// How frames are encoded into data URLs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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

/// Encodes a frame as JPEG or PNG.
pub fn encode_frame(frame: &Frame, format: ImageFormat) -> Result<EncodedFrame, String> {
    match format {
        ImageFormat::Png => Ok(EncodedFrame { mime: "image/png", bytes: frame.to_png().map_err(|e| e.to_string())? }),
        // Quality 85 keeps 8 px labels legible.
        ImageFormat::Jpeg => encode_jpeg(frame, 85),
    }
}

/// A frame for the log only: downscaled by `scale` (a box filter; 1 keeps the size), then JPEG at `quality`.
pub fn encode_log_frame(frame: &Frame, scale: u32, quality: u8) -> Result<EncodedFrame, String> {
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

/// The JPEG encoder this build uses, as the run manifest records it.
pub fn jpeg_encoder_name() -> &'static str {
    if cfg!(feature = "turbojpeg") { "libjpeg-turbo 3" } else { "jpeg-encoder 0.7" }
}

/// Encodes RGB8 as baseline JPEG with 4:2:0 chroma (as cameras and most JPEGs; it halves the colour work).
#[cfg(not(feature = "turbojpeg"))]
pub fn encode_jpeg(frame: &Frame, quality: u8) -> Result<EncodedFrame, String> {
    let mut out = Vec::new();
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::F_2_2);
    let (w, h) = (
        u16::try_from(frame.width).map_err(|e| e.to_string())?,
        u16::try_from(frame.height).map_err(|e| e.to_string())?,
    );
    encoder.encode(&frame.rgb, w, h, jpeg_encoder::ColorType::Rgb).map_err(|e| e.to_string())?;
    Ok(EncodedFrame { mime: "image/jpeg", bytes: out })
}

/// Encodes RGB8 as baseline JPEG with 4:2:0 chroma, through libjpeg-turbo.
#[cfg(feature = "turbojpeg")]
pub fn encode_jpeg(frame: &Frame, quality: u8) -> Result<EncodedFrame, String> {
    use std::cell::RefCell;
    thread_local! {
        // One compressor per blocking-pool thread: its set-up and buffers are reused frame after frame.
        static COMPRESSOR: RefCell<Option<turbojpeg::Compressor>> = const { RefCell::new(None) };
        // And one output buffer of libjpeg-turbo's worst-case size, written from the start each frame (only the
        // pages a frame reaches are ever touched): left to itself, libjpeg-turbo grows its own buffer from
        // 4 KB by doubling, a malloc and copy each time, and the crate then copies the result out again.
        static OUTPUT: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    }
    let (width, height) = (frame.width as usize, frame.height as usize);
    if frame.rgb.len() != width * height * 3 {
        return Err(format!("frame of {width}x{height} has {} bytes, not {}", frame.rgb.len(), width * height * 3));
    }
    let image = turbojpeg::Image {
        pixels: frame.rgb.as_slice(),
        width,
        pitch: width * 3,
        height,
        format: turbojpeg::PixelFormat::RGB,
    };
    COMPRESSOR.with(|cell| {
        let mut slot = cell.borrow_mut();
        let compressor = match slot.as_mut() {
            Some(c) => c,
            None => slot.insert(turbojpeg::Compressor::new().map_err(|e| e.to_string())?),
        };
        compressor.set_quality(i32::from(quality.clamp(1, 100))).map_err(|e| e.to_string())?;
        compressor.set_subsamp(turbojpeg::Subsamp::Sub2x2).map_err(|e| e.to_string())?;
        OUTPUT.with(|out| {
            let mut out = out.borrow_mut();
            let worst =
                turbojpeg::compressed_buf_len(width, height, turbojpeg::Subsamp::Sub2x2).map_err(|e| e.to_string())?;
            if out.len() < worst {
                *out = vec![0; worst];
            }
            let len = compressor.compress_to_slice(image, &mut out).map_err(|e| e.to_string())?;
            Ok(EncodedFrame { mime: "image/jpeg", bytes: out[..len].to_vec() })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "turbojpeg")]
    #[test]
    fn the_reused_output_buffer_gives_the_bytes_libjpeg_turbo_allocates_itself() {
        use praxis_envs::house::render::render;
        use praxis_envs::house::{GridPose, RenderConfig, generate_scene};
        let config = RenderConfig::default();
        let (first, second) = [(3, 0), (8, 5)]
            .map(|(seed, yaw)| {
                let scene = generate_scene(seed, None);
                render(&scene, &GridPose { x: scene.agent.x, y: scene.agent.y, yaw, tilt: 0 }, None, &config).frame
            })
            .into();
        // Twice each, in turn, so each is also written over the other's leftovers.
        for frame in [&first, &second, &first, &second] {
            let mut c = turbojpeg::Compressor::new().unwrap();
            c.set_quality(85).unwrap();
            c.set_subsamp(turbojpeg::Subsamp::Sub2x2).unwrap();
            let image = turbojpeg::Image {
                pixels: frame.rgb.as_slice(),
                width: 640,
                pitch: 640 * 3,
                height: 480,
                format: turbojpeg::PixelFormat::RGB,
            };
            assert_eq!(encode_jpeg(frame, 85).unwrap().bytes, c.compress_to_vec(image).unwrap());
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
