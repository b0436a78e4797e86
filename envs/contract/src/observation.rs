//! What the agent perceives after each step: an RGB frame, optional text, the step index.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

/// A packed RGB8 image, row-major from the top-left pixel.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes, shared: an observation hands out the env's own frame without copying it, and
    /// an env that renders (the built-in world) reuses the buffer once every observer has dropped it.
    #[serde(skip)]
    pub rgb: Arc<Vec<u8>>,
}

impl std::fmt::Debug for Frame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Frame({}x{}, blake3 {})", self.width, self.height, &self.blake3_hex()[..12])
    }
}

impl Frame {
    /// A frame of `width * height * 3` RGB8 bytes.
    pub fn new(width: u32, height: u32, rgb: Vec<u8>) -> Self {
        Self { width, height, rgb: Arc::new(rgb) }
    }

    /// A black frame.
    pub fn black(width: u32, height: u32) -> Self {
        Self::new(width, height, vec![0; width as usize * height as usize * 3])
    }

    /// BLAKE3 over width, height and pixels, lower-case hex: the identity of what the agent saw. BLAKE3 rather
    /// than SHA-256 because it is hashed every step and is several times faster on a 640x480 frame.
    pub fn blake3_hex(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        hasher.update(&self.width.to_le_bytes());
        hasher.update(&self.height.to_le_bytes());
        hasher.update(&self.rgb);
        hex(hasher.finalize().as_bytes())
    }

    /// The pixel at `(x, y)`, if inside the frame.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// Maps normalised `[0, 1000]` coordinates to the pixel they name (clamped inside the frame).
    pub fn pixel_of_normalised(&self, x: f64, y: f64) -> (u32, u32) {
        pixel_of_normalised(self.width, self.height, x, y)
    }

    /// Encodes the frame as PNG.
    pub fn to_png(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header()?;
            writer.write_image_data(&self.rgb)?;
        }
        Ok(out)
    }
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(DIGITS[(b >> 4) as usize] as char);
        s.push(DIGITS[(b & 0xf) as usize] as char);
    }
    s
}

/// What the agent perceives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Observation {
    /// The egocentric camera image.
    pub frame: Frame,
    /// A text description of the view, for language-only agents, when the backend offers one.
    pub text: Option<String>,
    /// Steps taken so far in the episode (0 after reset).
    pub step_index: u32,
}

/// Maps normalised `[0, 1000]` coordinates to the pixel they name in a `width`×`height` frame (clamped inside).
pub fn pixel_of_normalised(width: u32, height: u32, x: f64, y: f64) -> (u32, u32) {
    let px = (x / 1000.0 * f64::from(width)).floor().clamp(0.0, f64::from(width.saturating_sub(1)));
    let py = (y / 1000.0 * f64::from(height)).floor().clamp(0.0, f64::from(height.saturating_sub(1)));
    (px as u32, py as u32)
}
