//! A z-buffered triangle rasteriser writing colour and an object-id buffer together.

/// Colour, inverse depth and object id per pixel.
///
/// Rasterising is deferred: triangles write only inverse depth and a paint index; [`Canvas::resolve`] then
/// computes each pixel's colour and id once. With geometry drawn near to far, most hidden pixels cost one compare.
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB8, row-major (filled by `resolve`).
    pub rgb: Vec<u8>,
    /// 1 / depth (larger is nearer); 0 where nothing was drawn.
    pub inv_depth: Vec<f32>,
    /// Object index + 1 per pixel; 0 for walls, floors and empty space (filled by `resolve`).
    pub ids: Vec<u16>,
    /// Paint index + 1 per pixel, 0 for background.
    paint_of: Vec<u16>,
    paints: Vec<Paint>,
    background: [u8; 3],
}

/// What one object covers in the id buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Pixels showing the object.
    pub pixels: u32,
    /// Bounding box: min x, min y, max x, max y (a superset once overlays have covered some pixels).
    pub bbox: [u32; 4],
    /// Sum of x and y over its pixels (for the centroid).
    sum: [u64; 2],
}

impl Default for Coverage {
    fn default() -> Self {
        Self { pixels: 0, bbox: [u32::MAX, u32::MAX, 0, 0], sum: [0, 0] }
    }
}

impl Coverage {
    /// Counts a pixel.
    pub fn add(&mut self, x: u32, y: u32) {
        self.pixels += 1;
        self.sum[0] += u64::from(x);
        self.sum[1] += u64::from(y);
        self.bbox = [self.bbox[0].min(x), self.bbox[1].min(y), self.bbox[2].max(x), self.bbox[3].max(y)];
    }

    /// Counts the pixels `x0..=x1` of row `y`.
    pub fn add_run(&mut self, x0: u32, x1: u32, y: u32) {
        let n = x1 - x0 + 1;
        self.pixels += n;
        self.sum[0] += (u64::from(x0) + u64::from(x1)) * u64::from(n) / 2;
        self.sum[1] += u64::from(y) * u64::from(n);
        self.bbox = [self.bbox[0].min(x0), self.bbox[1].min(y), self.bbox[2].max(x1), self.bbox[3].max(y)];
    }

    /// Uncounts a pixel hidden by an overlay (the box is left as it was: still a superset).
    pub fn remove(&mut self, x: u32, y: u32) {
        self.pixels = self.pixels.saturating_sub(1);
        self.sum[0] = self.sum[0].saturating_sub(u64::from(x));
        self.sum[1] = self.sum[1].saturating_sub(u64::from(y));
    }

    /// Centroid of the visible pixels.
    pub fn centroid(&self) -> [f64; 2] {
        let n = f64::from(self.pixels.max(1));
        [self.sum[0] as f64 / n, self.sum[1] as f64 / n]
    }
}

/// `f32::ceil` without a libm call (the baseline x86-64 target has no rounding instruction); exact for the
/// screen-sized values used here and saturating beyond them.
fn ceil(v: f32) -> f32 {
    let t = v.clamp(-1.0e6, 1.0e6) as i32 as f32;
    if t < v { t + 1.0 } else { t }
}

/// `f32::floor` without a libm call; see [`ceil`].
fn floor(v: f32) -> f32 {
    let t = v.clamp(-1.0e6, 1.0e6) as i32 as f32;
    if t > v { t - 1.0 } else { t }
}

/// A projected vertex: screen x, y in pixels and 1 / camera depth.
#[derive(Debug, Clone, Copy)]
pub struct ScreenVertex {
    /// Pixels from the left.
    pub x: f32,
    /// Pixels from the top.
    pub y: f32,
    /// 1 / depth.
    pub inv_z: f32,
}

/// How a triangle is coloured.
#[derive(Debug, Clone, Copy)]
pub struct Paint {
    /// Final colour (lighting and distance already applied), 0–255 per channel.
    pub colour: [f32; 3],
    /// Object index + 1, or 0.
    pub id: u16,
}

impl Canvas {
    /// A canvas cleared to `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        let mut c = Self {
            width: 0,
            height: 0,
            rgb: Vec::new(),
            inv_depth: Vec::new(),
            ids: Vec::new(),
            paint_of: Vec::new(),
            paints: Vec::new(),
            background,
        };
        c.reset(width, height, background);
        c
    }

    /// Clears the canvas for a new frame, keeping its buffers (no allocation when the size is unchanged).
    /// `rgb` and `ids` are not cleared: `resolve` writes every pixel of both.
    pub fn reset(&mut self, width: usize, height: usize, background: [u8; 3]) {
        let n = width * height;
        self.width = width;
        self.height = height;
        self.background = background;
        self.rgb.resize(n * 3, 0);
        self.ids.resize(n, 0);
        self.inv_depth.clear();
        self.inv_depth.resize(n, 0.0);
        self.paint_of.clear();
        self.paint_of.resize(n, 0);
        self.paints.clear();
    }

    /// Registers a paint; returns its handle for `fill_triangle`, or `None` when the canvas has no room for more.
    pub fn add_paint(&mut self, paint: Paint) -> Option<u16> {
        if self.paints.len() >= usize::from(u16::MAX) - 1 {
            return None;
        }
        self.paints.push(paint);
        Some(self.paints.len() as u16)
    }

    /// Computes colours and ids from the paints, and counts what each object covers into `coverage` (indexed by
    /// object id - 1).
    pub fn resolve(&mut self, coverage: &mut [Coverage]) {
        let mut rgb_of: Vec<[u8; 3]> = Vec::with_capacity(self.paints.len() + 1);
        rgb_of.push(self.background);
        rgb_of.extend(self.paints.iter().map(|p| p.colour.map(|c| c.clamp(0.0, 255.0) as u8)));
        let mut id_of: Vec<u16> = Vec::with_capacity(self.paints.len() + 1);
        id_of.push(0);
        id_of.extend(self.paints.iter().map(|p| p.id));
        let w = self.width;
        // Runs of one paint along a row are written and counted at once: objects are mostly contiguous.
        for (y, ((paints, ids), rgb)) in self
            .paint_of
            .chunks_exact(w)
            .zip(self.ids.chunks_exact_mut(w))
            .zip(self.rgb.chunks_exact_mut(w * 3))
            .enumerate()
        {
            let mut x = 0;
            while x < w {
                let p = paints[x];
                let mut end = x + 1;
                while end < w && paints[end] == p {
                    end += 1;
                }
                let colour = rgb_of[usize::from(p)];
                for px in rgb[x * 3..end * 3].chunks_exact_mut(3) {
                    px[0] = colour[0];
                    px[1] = colour[1];
                    px[2] = colour[2];
                }
                let id = id_of[usize::from(p)];
                ids[x..end].fill(id);
                if id != 0
                    && let Some(c) = coverage.get_mut(usize::from(id) - 1)
                {
                    c.add_run(x as u32, end as u32 - 1, y as u32);
                }
                x = end;
            }
        }
    }

    /// Fills a triangle with depth test; pixel centres inside or on an edge are covered.
    ///
    /// Each row's covered span is solved from the three edge functions, so the inner loop only interpolates depth
    /// and writes: no per-pixel inside tests.
    pub fn fill_triangle(&mut self, v: [ScreenVertex; 3], paint: u16) {
        let [mut a, mut b, c] = v;
        let edge = |p: ScreenVertex, q: ScreenVertex, x: f32, y: f32| (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x);
        let mut area = edge(a, b, c.x, c.y);
        if area.abs() < 1e-6 || !area.is_finite() {
            return;
        }
        if area < 0.0 {
            std::mem::swap(&mut a, &mut b);
            area = -area;
        }
        let min_x = a.x.min(b.x).min(c.x).floor().max(0.0);
        let max_x = a.x.max(b.x).max(c.x).ceil().min(self.width as f32 - 1.0);
        let min_y = a.y.min(b.y).min(c.y).floor().max(0.0);
        let max_y = a.y.max(b.y).max(c.y).ceil().min(self.height as f32 - 1.0);
        if max_x < min_x || max_y < min_y {
            return;
        }
        let inv_area = 1.0 / area;
        // Edge functions are linear in x: w(x) = w(x0) + step * (x - x0).
        let edges = [(b, c), (c, a), (a, b)];
        let steps = edges.map(|(p, q)| -(q.y - p.y));
        // Inverse depth is linear in screen space too.
        let diz = (steps[0] * a.inv_z + steps[1] * b.inv_z + steps[2] * c.inv_z) * inv_area;
        for y in (min_y as usize)..=(max_y as usize) {
            let py = y as f32 + 0.5;
            let x0 = min_x + 0.5;
            let w0 = edges.map(|(p, q)| edge(p, q, x0, py));
            // Solve each edge for the covered x range on this row.
            let (mut lo, mut hi) = (min_x, max_x);
            let mut empty = false;
            for k in 0..3 {
                let (w, s) = (w0[k], steps[k]);
                if s > 0.0 {
                    lo = lo.max(min_x + ceil(-w / s));
                } else if s < 0.0 {
                    hi = hi.min(min_x + floor(w / -s));
                } else if w < 0.0 {
                    empty = true;
                }
            }
            if empty || hi < lo {
                continue;
            }
            let (lo, hi) = (lo as usize, hi as usize);
            let t = (lo as f32) - min_x;
            let iz0 = ((w0[0] + steps[0] * t) * a.inv_z
                + (w0[1] + steps[1] * t) * b.inv_z
                + (w0[2] + steps[2] * t) * c.inv_z)
                * inv_area;
            let row = y * self.width;
            let depth = &mut self.inv_depth[row + lo..=row + hi];
            let paints = &mut self.paint_of[row + lo..=row + hi];
            // Branch-free and indexed from the span start (an i32 index converts to f32 in one vector
            // instruction), so the compiler can vectorise it.
            let n = depth.len().min(paints.len());
            for k in 0..n {
                let iz = iz0 + diz * (k as i32 as f32);
                let nearer = iz > depth[k];
                depth[k] = if nearer { iz } else { depth[k] };
                paints[k] = if nearer { paint } else { paints[k] };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearer_triangle_wins_and_ids_follow() {
        let mut c = Canvas::new(10, 10, [0, 0, 0]);
        let v = |x, y, z: f32| ScreenVertex { x, y, inv_z: 1.0 / z };
        let far = c.add_paint(Paint { colour: [255.0, 0.0, 0.0], id: 1 }).unwrap();
        let near = c.add_paint(Paint { colour: [0.0, 255.0, 0.0], id: 2 }).unwrap();
        c.fill_triangle([v(0.0, 0.0, 5.0), v(10.0, 0.0, 5.0), v(0.0, 10.0, 5.0)], far);
        c.fill_triangle([v(0.0, 0.0, 1.0), v(0.0, 10.0, 1.0), v(10.0, 0.0, 1.0)], near);
        c.resolve(&mut [Coverage::default(); 2]);
        assert_eq!(c.ids[0], 2);
        assert_eq!(&c.rgb[0..3], &[0, 255, 0]);
        assert_eq!(c.ids[99], 0, "bottom-right corner is outside both");
        c.fill_triangle([v(0.0, 0.0, 9.0), v(10.0, 0.0, 9.0), v(0.0, 10.0, 9.0)], far);
        c.resolve(&mut [Coverage::default(); 2]);
        assert_eq!(c.ids[0], 2, "farther triangle does not overwrite");
    }
}
