//! The egocentric pinhole camera: world to camera space, near-plane clipping, projection.

use glam::Vec3;

use super::raster::ScreenVertex;

/// Nearest depth drawn, metres.
const NEAR_M: f32 = 0.05;

/// A pinhole camera at the agent's eye.
pub struct Camera {
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    focal_px: f32,
    half_w: f32,
    half_h: f32,
}

impl Camera {
    /// A camera at `eye` with heading `yaw_deg` (counter-clockwise from east) and `tilt_deg` (positive down).
    pub fn new(eye: Vec3, heading: [f64; 2], tilt_deg: f64, width: u32, height: u32, hfov_deg: f64) -> Self {
        let (c, s) = (heading[0] as f32, heading[1] as f32);
        let tilt = (tilt_deg as f32).to_radians();
        let forward = Vec3::new(c * tilt.cos(), s * tilt.cos(), -tilt.sin());
        let right = Vec3::new(s, -c, 0.0);
        let up = right.cross(forward);
        let half_w = width as f32 / 2.0;
        let focal_px = half_w / ((hfov_deg as f32).to_radians() / 2.0).tan();
        Self { eye, right, up, forward, focal_px, half_w, half_h: height as f32 / 2.0 }
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// World point to camera space (x right, y up, z forward).
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        let d = p - self.eye;
        Vec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// Projects a camera-space point with `z >= NEAR_M`.
    pub fn project(&self, p: Vec3) -> ScreenVertex {
        let inv_z = 1.0 / p.z;
        ScreenVertex {
            x: self.half_w + self.focal_px * p.x * inv_z,
            y: self.half_h - self.focal_px * p.y * inv_z,
            inv_z,
        }
    }

    /// Clips a camera-space convex polygon against the near plane (Sutherland–Hodgman), in place into `out`.
    pub fn clip_near(poly: &[Vec3], out: &mut Vec<Vec3>) {
        out.clear();
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            let a_in = a.z >= NEAR_M;
            let b_in = b.z >= NEAR_M;
            if a_in {
                out.push(a);
            }
            if a_in != b_in {
                let t = (NEAR_M - a.z) / (b.z - a.z);
                out.push(a + (b - a) * t);
            }
        }
    }

    /// Whether a camera-space polygon lies wholly outside the horizontal or vertical field of view.
    pub fn outside_frustum(&self, poly: &[Vec3]) -> bool {
        let kx = self.half_w / self.focal_px;
        let ky = self.half_h / self.focal_px;
        poly.iter().all(|p| p.x > p.z * kx)
            || poly.iter().all(|p| p.x < -p.z * kx)
            || poly.iter().all(|p| p.y > p.z * ky)
            || poly.iter().all(|p| p.y < -p.z * ky)
            || poly.iter().all(|p| p.z < NEAR_M)
    }
}
