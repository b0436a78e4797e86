//! Rendering the house from the agent's eye: an RGB frame and an object-id buffer of the same size.
//!
//! The world is a set of coloured boxes (walls, furniture parts, items) and floor tiles, rasterised with a
//! z-buffer. Faces are lit by one fixed light and dimmed with distance so depth reads; category labels and the
//! held object are drawn over the 3D view, and the id buffer is cleared under them so what cannot be seen cannot
//! be clicked.

mod camera;
mod id_runs;
mod model;
mod overlay;
pub(crate) mod pool;
mod raster;

use std::sync::Arc;

use glam::Vec3;

use crate::geometry::heading;
use crate::physics::CAMERA_HEIGHT_M;
use crate::pose::GridPose;
use crate::scene::Scene;
use camera::Camera;
pub use id_runs::IdRuns;
use praxis_envs::observation::Frame;
pub use raster::Coverage;
use raster::{Canvas, Paint};

/// Image size and field of view.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderConfig {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Text on the frame: each visible object's category above it, and the held object's name. Off, objects are
    /// told apart by sight alone (colour, shape, size, place), as in AI2-THOR's frames; the world, its ids under
    /// each pixel where no label covers them, and the text description are the same either way.
    pub labels: bool,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self { width: 640, height: 480, hfov_deg: 90.0, labels: true }
    }
}

/// Fewest pixels for an object to count as in view.
pub const MIN_VISIBLE_PIXELS: u32 = 12;

/// A rendered view.
pub struct Rendered {
    /// The RGB image.
    pub frame: Frame,
    /// Object index + 1 per pixel (index into `Scene::objects`), 0 for none, as runs per row.
    pub ids: IdRuns,
    /// Coverage per object index, after overlays.
    pub coverage: Vec<Coverage>,
    /// A visible pixel per object index (see [`Rendered::view_point`]).
    view_points: Vec<Option<[u32; 2]>>,
    /// Buffers kept between frames so that rendering allocates nothing in the steady state.
    canvas: Canvas,
    faces: Vec<Face>,
    order: Vec<(f32, usize)>,
    parts: Vec<model::Part>,
    quads: Vec<([Vec3; 4], [u8; 3], bool)>,
}

impl Rendered {
    /// A 1×1 view with no buffers yet, for [`render_into`] to grow on its first frame.
    pub fn empty() -> Self {
        Self {
            frame: Frame::black(1, 1),
            ids: IdRuns::default(),
            coverage: Vec::new(),
            view_points: Vec::new(),
            canvas: Canvas::new(1, 1, BACKGROUND),
            faces: Vec::new(),
            order: Vec::new(),
            parts: Vec::new(),
            quads: Vec::new(),
        }
    }

    /// The object index at a pixel.
    pub fn object_at(&self, x: u32, y: u32) -> Option<usize> {
        match self.ids.get(x as usize, y as usize) {
            0 => None,
            id => Some(usize::from(id) - 1),
        }
    }

    /// A pixel showing object `index`: the one nearest its visible centroid (computed once per render).
    pub fn view_point(&self, index: usize) -> Option<[u32; 2]> {
        self.view_points.get(index).copied().flatten()
    }
}

/// The object pixel nearest the centroid of its coverage: rows are searched outwards from the centroid's row,
/// and within a row outwards from its column, stopping once no nearer pixel can exist.
fn nearest_pixel(ids: &[u16], width: usize, c: &Coverage, index: usize) -> Option<[u32; 2]> {
    if c.pixels < MIN_VISIBLE_PIXELS {
        return None;
    }
    let want = index as u16 + 1;
    let [cx, cy] = c.centroid();
    let (x0, x1) = (c.bbox[0] as i64, c.bbox[2] as i64);
    let (y0, y1) = (c.bbox[1] as i64, c.bbox[3] as i64);
    let (icx, icy) = ((cx as i64).clamp(x0, x1), (cy as i64).clamp(y0, y1));
    let mut best: Option<([u32; 2], f64)> = None;
    for dy in 0..=(y1 - y0) {
        if let Some((_, bd)) = best
            && (dy as f64 - 1.0).max(0.0).powi(2) > bd
        {
            break;
        }
        for y in [icy - dy, icy + dy] {
            if y < y0 || y > y1 || (dy == 0 && y != icy) {
                continue;
            }
            let row = &ids[y as usize * width..(y as usize + 1) * width];
            // Nearest matching column on each side of the centroid's column.
            let left = (x0..=icx).rev().find(|&x| row[x as usize] == want);
            let right = (icx..=x1).find(|&x| row[x as usize] == want);
            for x in [left, right].into_iter().flatten() {
                let d = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some(([x as u32, y as u32], d));
                }
            }
            if dy == 0 {
                break;
            }
        }
    }
    best.map(|(p, _)| p)
}

/// The light's direction (from surfaces towards the light).
fn light() -> Vec3 {
    Vec3::new(0.45, 0.25, 0.86).normalize()
}

/// A face to draw: corners, outward normal, colour, object id, emissive.
struct Face {
    corners: [Vec3; 4],
    normal: Vec3,
    colour: [u8; 3],
    id: u16,
    emissive: bool,
}

fn draw_face(canvas: &mut Canvas, cam: &Camera, face: &Face, clipped: &mut Vec<Vec3>) {
    if face.normal.dot(cam.eye() - face.corners[0]) <= 0.0 {
        return; // back face
    }
    let cam_space = face.corners.map(|p| cam.to_camera(p));
    if cam.outside_frustum(&cam_space) {
        return;
    }
    Camera::clip_near(&cam_space, clipped);
    if clipped.len() < 3 {
        return;
    }
    // Lit by one fixed light, and dimmed with the face's distance so depth reads (emissive faces are neither).
    let shade = if face.emissive {
        1.0
    } else {
        let near = face_distance(face, cam.eye()).sqrt();
        let dim = 0.5 + 0.5 * (1.2 / near.max(0.1)).min(1.0);
        (0.62 + 0.38 * face.normal.dot(light()).max(0.0)) * dim
    };
    let Some(paint) = canvas.add_paint(Paint { colour: face.colour.map(|c| f32::from(c) * shade), id: face.id }) else {
        return;
    };
    let first = cam.project(clipped[0]);
    for i in 1..clipped.len() - 1 {
        canvas.fill_triangle([first, cam.project(clipped[i]), cam.project(clipped[i + 1])], paint);
    }
}

fn box_faces(part: &model::Part, out: &mut Vec<Face>) {
    let (a, b) = (part.min, part.max);
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let faces = [
        ([v(a.x, a.y, b.z), v(b.x, a.y, b.z), v(b.x, b.y, b.z), v(a.x, b.y, b.z)], Vec3::Z),
        ([v(a.x, a.y, a.z), v(a.x, b.y, a.z), v(b.x, b.y, a.z), v(b.x, a.y, a.z)], Vec3::NEG_Z),
        ([v(b.x, a.y, a.z), v(b.x, b.y, a.z), v(b.x, b.y, b.z), v(b.x, a.y, b.z)], Vec3::X),
        ([v(a.x, a.y, a.z), v(a.x, a.y, b.z), v(a.x, b.y, b.z), v(a.x, b.y, a.z)], Vec3::NEG_X),
        ([v(a.x, b.y, a.z), v(a.x, b.y, b.z), v(b.x, b.y, b.z), v(b.x, b.y, a.z)], Vec3::Y),
        ([v(a.x, a.y, a.z), v(b.x, a.y, a.z), v(b.x, a.y, b.z), v(a.x, a.y, b.z)], Vec3::NEG_Y),
    ];
    for (corners, normal) in faces {
        out.push(Face { corners, normal, colour: part.colour, id: part.id, emissive: part.emissive });
    }
}

/// Distance from the eye to the nearest point of a face's bounding box: the near-to-far drawing order.
fn face_distance(face: &Face, eye: Vec3) -> f32 {
    let min = face.corners.iter().fold(Vec3::splat(f32::MAX), |m, c| m.min(*c));
    let max = face.corners.iter().fold(Vec3::splat(f32::MIN), |m, c| m.max(*c));
    eye.clamp(min, max).distance_squared(eye)
}

/// Renders the scene from the agent's pose.
pub fn render(scene: &Scene, pose: &GridPose, held: Option<&str>, config: &RenderConfig) -> Rendered {
    let mut out = Rendered::empty();
    render_into(&mut out, scene, pose, held, config);
    out
}

const BACKGROUND: [u8; 3] = [45, 45, 50];

/// [`render`] into an earlier view, reusing its buffers.
pub fn render_into(out: &mut Rendered, scene: &Scene, pose: &GridPose, held: Option<&str>, config: &RenderConfig) {
    let (eye, yaw_steps, tilt_steps) = ([pose.x, pose.y], pose.yaw, pose.tilt);
    let (w, h) = (config.width.max(1) as usize, config.height.max(1) as usize);
    let canvas = &mut out.canvas;
    // Pixels and ids go into the buffers most recently freed by any view (still in cache: see `pool`); pixels fall
    // back to this view's last buffer if no one holds it any more. The view keeps only the ids' runs.
    let last = std::mem::replace(&mut out.frame, Frame::black(0, 0));
    canvas.rgb = pool::FRAMES.take(Arc::try_unwrap(last.rgb).unwrap_or_default());
    canvas.ids = pool::IDS.take(Vec::new());
    canvas.reset(w, h, BACKGROUND);
    let eye3 = Vec3::new(eye[0] as f32, eye[1] as f32, CAMERA_HEIGHT_M as f32);
    let cam = Camera::new(eye3, heading(yaw_steps), f64::from(tilt_steps) * 30.0, w as u32, h as u32, config.hfov_deg);

    let quads = &mut out.quads;
    quads.clear();
    model::floor_quads(scene, quads);
    let parts = &mut out.parts;
    parts.clear();
    model::wall_parts(scene, parts);
    for (i, o) in scene.objects.iter().enumerate() {
        if model::drawn(o, held) {
            model::object_parts(scene, o, i as u16 + 1, parts);
        }
    }
    let faces = &mut out.faces;
    faces.clear();
    faces.extend(quads.iter().map(|(corners, colour, up)| Face {
        corners: *corners,
        normal: if *up { Vec3::Z } else { Vec3::NEG_Z },
        colour: *colour,
        id: 0,
        emissive: false,
    }));
    for part in parts.iter() {
        box_faces(part, faces);
    }
    // Near to far: hidden pixels then fail the depth test and cost one compare. Ties keep build order.
    let order = &mut out.order;
    order.clear();
    order.extend(faces.iter().enumerate().map(|(i, f)| (face_distance(f, eye3), i)));
    order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut clipped = Vec::with_capacity(8);
    for &(_, i) in order.iter() {
        draw_face(canvas, &cam, &faces[i], &mut clipped);
    }
    let cov = &mut out.coverage;
    cov.clear();
    cov.resize(scene.objects.len(), Coverage::default());
    canvas.resolve(cov);

    if config.labels {
        draw_labels(canvas, cov, scene, eye3, w);
    }
    if let Some(held_id) = held
        && let Some(o) = scene.object(held_id)
    {
        let name = o.category.replace('_', " ");
        overlay::held(canvas, cov, config.labels.then_some(name.as_str()), o.rgb());
    }
    // Hand the finished pixels to the view (the pool gets them back once observers drop them) and keep the ids as
    // runs; the dense ids go straight back to the pool.
    finish(out, w, h);
}

/// Category labels above the visible objects, covering the ids under them.
fn draw_labels(canvas: &mut Canvas, cov: &mut [Coverage], scene: &Scene, eye3: Vec3, w: usize) {
    // Labels, far to near so nearer labels sit on top.
    let before = cov.to_vec();
    let mut visible: Vec<(usize, f32)> = before
        .iter()
        .enumerate()
        .filter(|(_, c)| c.pixels >= MIN_VISIBLE_PIXELS)
        .map(|(i, _)| {
            let p = scene.objects[i].position;
            (i, Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32).distance(eye3))
        })
        .collect();
    // Nearer objects claim their label spot first; a farther label that would overlap moves up.
    visible.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut placed: Vec<[i32; 4]> = Vec::new();
    let mut labels = Vec::new();
    for (i, _) in visible {
        let c = &before[i];
        let name = scene.objects[i].category.replace('_', " ");
        let scale = if c.bbox[2] - c.bbox[0] >= 90 && w >= 480 { 2 } else { 1 };
        let tw = name.len() as i32 * 8 * scale + 4;
        let cx = ((c.bbox[0] + c.bbox[2]) / 2) as i32;
        let x = (cx - tw / 2).clamp(0, (w as i32 - tw).max(0));
        let lh = 8 * scale + 4;
        let mut y = (c.bbox[1] as i32 - 8 * scale - 6).max(0);
        for _ in 0..4 {
            let clash = placed.iter().any(|r| x < r[2] && x + tw > r[0] && y < r[3] && y + lh > r[1]);
            if !clash {
                break;
            }
            y = (y - lh - 1).max(0);
        }
        placed.push([x, y, x + tw, y + lh]);
        labels.push((name, x, y, scale));
    }
    // Drawn far to near, so where labels still overlap the nearer one is on top.
    for (name, x, y, scale) in labels.into_iter().rev() {
        overlay::label(canvas, cov, &name, x, y, scale);
    }
}

/// Hands the finished pixels to the view (the pool gets them back once observers drop them) and keeps the ids as
/// runs; the dense ids go straight back to the pool.
fn finish(out: &mut Rendered, w: usize, h: usize) {
    let canvas = &mut out.canvas;
    out.frame.width = w as u32;
    out.frame.height = h as u32;
    out.frame.rgb = pool::FRAMES.give(std::mem::take(&mut canvas.rgb));
    let ids = std::mem::take(&mut canvas.ids);
    out.view_points.clear();
    out.view_points.extend(out.coverage.iter().enumerate().map(|(i, c)| nearest_pixel(&ids, w, c, i)));
    out.ids.fill_from(&ids, w);
    pool::IDS.put(ids);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate_scene;

    #[test]
    fn held_frames_are_left_alone() {
        let scene = generate_scene(3, None);
        let pose = GridPose { x: scene.agent.x, y: scene.agent.y, yaw: 0, tilt: 0 };
        let config = RenderConfig::default();
        let mut view = render(&scene, &pose, None, &config);
        render_into(&mut view, &scene, &GridPose { yaw: 1, ..pose }, None, &config);
        // An observer that keeps its frame gets to keep it unchanged; the next render goes elsewhere. (Which
        // free buffer it goes to is the pool's business, tested there: other tests render at the same time.)
        let held = view.frame.clone();
        let copy = held.rgb.to_vec();
        render_into(&mut view, &scene, &GridPose { yaw: 2, ..pose }, None, &config);
        assert_ne!(view.frame.rgb.as_ptr(), held.rgb.as_ptr());
        assert_eq!(*held.rgb, copy);
        assert_ne!(*view.frame.rgb, copy, "a turned view differs");
    }

    #[test]
    fn the_object_at_each_pixel_comes_from_the_runs_as_from_the_dense_buffer() {
        let scene = generate_scene(5, None);
        let view = render(
            &scene,
            &GridPose { x: scene.agent.x, y: scene.agent.y, yaw: 3, tilt: 0 },
            None,
            &RenderConfig::default(),
        );
        let dense = view.ids.to_dense();
        assert_eq!(dense.len(), 640 * 480);
        assert!(dense.iter().any(|&id| id != 0), "some object is in view");
        for (i, &id) in dense.iter().enumerate() {
            let want = (id != 0).then(|| usize::from(id) - 1);
            assert_eq!(view.object_at((i % 640) as u32, (i / 640) as u32), want, "pixel {i}");
        }
        assert_eq!(view.object_at(640, 0), None);
    }
}
