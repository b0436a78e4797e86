//! Drawing what the agent did onto a frame, for people looking at replays.

use font8x8::UnicodeFonts;
use praxis_envs::Frame;

/// A frame's pixels opened for drawing (copied once if someone else still holds them).
struct Pixels<'a> {
    rgb: &'a mut [u8],
    width: u32,
    height: u32,
}

impl Pixels<'_> {
    fn put(&mut self, x: i64, y: i64, rgb: [u8; 3]) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        if let Some(px) = self.rgb.get_mut(i..i + 3) {
            px.copy_from_slice(&rgb);
        }
    }
}

/// A ring at the normalised pixel `(x, y)` (0–1000), green when the world accepted the action and red when it did
/// not, with the verb written beside it.
pub fn draw_click(frame: &mut Frame, x: f64, y: f64, verb: &str, valid: bool) {
    let (px, py) = frame.pixel_of_normalised(x, y);
    let (cx, cy) = (i64::from(px), i64::from(py));
    let (width, height) = (frame.width, frame.height);
    let mut pixels = Pixels { rgb: std::sync::Arc::make_mut(&mut frame.rgb).as_mut_slice(), width, height };
    let colour = if valid { [40, 230, 90] } else { [240, 50, 50] };
    for r in [9i64, 10, 11] {
        for a in 0..360 {
            let t = f64::from(a).to_radians();
            pixels.put(cx + (r as f64 * t.cos()).round() as i64, cy + (r as f64 * t.sin()).round() as i64, colour);
        }
    }
    for d in -3..=3 {
        pixels.put(cx + d, cy, colour);
        pixels.put(cx, cy + d, colour);
    }
    // The verb, 2x scale, on a dark backing, right of the ring.
    let (tx, ty) = (cx + 15, cy - 8);
    let w = verb.len() as i64 * 16 + 4;
    for yy in ty - 2..ty + 18 {
        for xx in tx - 2..tx + w {
            pixels.put(xx, yy, [20, 20, 24]);
        }
    }
    for (i, ch) in verb.chars().enumerate() {
        let Some(bitmap) = font8x8::BASIC_FONTS.get(ch) else { continue };
        for (row, bits) in bitmap.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        pixels.put(tx + i as i64 * 16 + col * 2 + dx, ty + row as i64 * 2 + dy, colour);
                    }
                }
            }
        }
    }
}
