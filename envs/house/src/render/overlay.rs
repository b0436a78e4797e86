//! 2D overlays drawn after the 3D pass: category labels above visible objects and the held object.

use font8x8::UnicodeFonts;

use super::raster::{Canvas, Coverage};

/// Draws `text` with its top-left at `(x, y)`, each font pixel `scale`×`scale`, over a dark backing box. The id
/// buffer under the box is cleared: what is covered by a label cannot be clicked.
pub fn label(canvas: &mut Canvas, cov: &mut [Coverage], text: &str, x: i32, y: i32, scale: i32) {
    let glyph = 8 * scale;
    let w = text.chars().count() as i32 * glyph + 4;
    let h = glyph + 4;
    fill_rect(canvas, cov, x, y, w, h, [20, 20, 24], 0.6);
    for (i, ch) in text.chars().enumerate() {
        let Some(bitmap) = font8x8::BASIC_FONTS.get(ch) else { continue };
        for (row, bits) in bitmap.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    let px = x + 2 + i as i32 * glyph + col * scale;
                    let py = y + 2 + row as i32 * scale;
                    fill_rect(canvas, cov, px, py, scale, scale, [255, 255, 255], 1.0);
                }
            }
        }
    }
}

/// Blends a rectangle over the canvas with opacity `alpha`, clipped to the frame; clears the ids it covers.
#[allow(clippy::too_many_arguments)]
pub fn fill_rect(
    canvas: &mut Canvas,
    cov: &mut [Coverage],
    x: i32,
    y: i32,
    w: i32,
    h: i32,
    colour: [u8; 3],
    alpha: f32,
) {
    let x0 = x.max(0) as usize;
    let y0 = y.max(0) as usize;
    let x1 = ((x + w).max(0) as usize).min(canvas.width);
    let y1 = ((y + h).max(0) as usize).min(canvas.height);
    for py in y0..y1 {
        for px in x0..x1 {
            let i = py * canvas.width + px;
            let id = std::mem::take(&mut canvas.ids[i]);
            if id != 0
                && let Some(c) = cov.get_mut(usize::from(id) - 1)
            {
                c.remove(px as u32, py as u32);
            }
            let o = i * 3;
            for (channel, &target) in canvas.rgb[o..o + 3].iter_mut().zip(&colour) {
                let old = f32::from(*channel);
                *channel = (old + (f32::from(target) - old) * alpha) as u8;
            }
        }
    }
}

/// The held object, drawn at the bottom centre of the view, with its name when there is one.
pub fn held(canvas: &mut Canvas, cov: &mut [Coverage], name: Option<&str>, colour: [u8; 3]) {
    let (w, h) = (canvas.width as i32, canvas.height as i32);
    let bw = (w / 5).max(24);
    let bh = (h / 8).max(12);
    let x = (w - bw) / 2;
    let y = h - bh - 4;
    fill_rect(canvas, cov, x - 3, y - 3, bw + 6, bh + 6, [15, 15, 15], 1.0);
    fill_rect(canvas, cov, x, y, bw, bh, colour, 1.0);
    let Some(name) = name else { return };
    let text = format!("holding {name}");
    let scale = if w >= 480 { 2 } else { 1 };
    let tw = text.len() as i32 * 8 * scale + 4;
    label(canvas, cov, &text, (w - tw) / 2, y - 8 * scale - 10, scale);
}
