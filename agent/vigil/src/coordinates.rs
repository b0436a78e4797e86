//! VIGIL's pixel coordinates, as `vigil/coordinates.py` turns a model's `x, y` into the pixel it acts on: the value
//! rounded first (Python's half to even), then, in `normalized_1000` mode, scaled once as
//! `round(v / 1000 * (size - 1))`; never clamped, so a point off the image stays off it (and is a protocol failure
//! where the env checks bounds).

use crate::python;

/// How a run's coordinates are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CoordMode {
    /// Pixels of the frame (VIGIL's default).
    #[default]
    Pixel,
    /// 0 to 1000 on each axis.
    Normalized1000,
}

/// `scale_normalized_1000`.
pub fn scale_normalized_1000(value: i64, size: u32) -> i64 {
    if size <= 1 {
        return 0;
    }
    python::round_to_int(value as f64 / 1000.0 * f64::from(size - 1)).unwrap_or(0)
}

/// `adapt_pixel_arguments` of a point: the pixel acted on, or `None` where VIGIL's `int(round(...))` raises (a NaN
/// or infinite coordinate, which VIGIL's validation lets through as a number).
pub fn pixel(point: (f64, f64), mode: CoordMode, width: u32, height: u32) -> Option<(i64, i64)> {
    let (x, y) = (python::round_to_int(point.0)?, python::round_to_int(point.1)?);
    Some(match mode {
        CoordMode::Pixel => (x, y),
        CoordMode::Normalized1000 => (scale_normalized_1000(x, width), scale_normalized_1000(y, height)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// vigil/coordinates.py: round first, then scale, half to even, no clamping.
    #[test]
    fn points_become_pixels_as_vigil_computes_them() {
        assert_eq!(pixel((319.5, 240.5), CoordMode::Pixel, 640, 480), Some((320, 240)));
        assert_eq!(pixel((500.0, 500.0), CoordMode::Normalized1000, 640, 480), Some((320, 240)));
        // 1000 maps to the last pixel; 0.5 of a unit rounds to even before scaling.
        assert_eq!(pixel((1000.0, 1000.0), CoordMode::Normalized1000, 640, 480), Some((639, 479)));
        assert_eq!(pixel((0.5, 1.5), CoordMode::Normalized1000, 640, 480), Some((0, 1)));
        assert_eq!(pixel((1200.0, -3.0), CoordMode::Normalized1000, 640, 480), Some((767, -1)), "not clamped");
        assert_eq!(pixel((f64::NAN, 1.0), CoordMode::Pixel, 640, 480), None);
        assert_eq!(scale_normalized_1000(500, 1), 0);
    }
}
