//! Small floor-plan geometry: exact headings, distances to segments and boxes.

/// `(cos, sin)` of `k * 30°`, exact to the last bit on every platform (no libm), so moves are deterministic.
pub fn heading(k: u32) -> [f64; 2] {
    const H: f64 = 0.866_025_403_784_438_6; // sqrt(3) / 2
    const TABLE: [[f64; 2]; 12] = [
        [1.0, 0.0],
        [H, 0.5],
        [0.5, H],
        [0.0, 1.0],
        [-0.5, H],
        [-H, 0.5],
        [-1.0, 0.0],
        [-H, -0.5],
        [-0.5, -H],
        [0.0, -1.0],
        [0.5, -H],
        [H, -0.5],
    ];
    TABLE[(k % 12) as usize]
}

/// Distance from point `p` to segment `a`–`b`.
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 { 0.0 } else { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) };
    let (cx, cy) = (a[0] + t * dx, a[1] + t * dy);
    ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt()
}

/// Distance from point `p` to the rectangle `min`–`max` (0 inside).
pub fn point_box_distance(p: [f64; 2], min: [f64; 2], max: [f64; 2]) -> f64 {
    let dx = (min[0] - p[0]).max(0.0).max(p[0] - max[0]);
    let dy = (min[1] - p[1]).max(0.0).max(p[1] - max[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Whether segments `p1`–`p2` and `q1`–`q2` cross (touching counts).
pub fn segments_cross(p1: [f64; 2], p2: [f64; 2], q1: [f64; 2], q2: [f64; 2]) -> bool {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// Rounds to a micrometre: keeps positions reached by different move orders identical.
pub fn snap(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_are_unit_and_match_trig() {
        for k in 0..12 {
            let [c, s] = heading(k);
            let a = f64::from(k) * 30f64.to_radians();
            assert!((c - a.cos()).abs() < 1e-12 && (s - a.sin()).abs() < 1e-12);
        }
    }

    #[test]
    fn distances() {
        assert!((point_segment_distance([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!((point_segment_distance([2.0, 0.0], [-1.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
        assert_eq!(point_box_distance([0.5, 0.5], [0.0, 0.0], [1.0, 1.0]), 0.0);
        assert!((point_box_distance([2.0, 0.5], [0.0, 0.0], [1.0, 1.0]) - 1.0).abs() < 1e-12);
        assert!(segments_cross([0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]));
        assert!(!segments_cross([0.0, 0.5], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]));
    }
}
