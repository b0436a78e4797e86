//! A z-buffered triangle rasteriser writing colour and an object-id buffer together.

/// Colour and object id per pixel, rasterised in bands of rows.
///
/// Rasterising is deferred: `fill_triangle` only sets a triangle up; [`Canvas::resolve`] then draws the frame one
/// band of [`BAND_ROWS`] rows at a time (every triangle overlapping the band, in submission order), so the band's
/// depth and paint buffers stay in the core's cache while every triangle is tested against them, and then computes
/// each pixel's colour and id once. With geometry drawn near to far, most hidden pixels cost one compare.
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB8, row-major (filled by `resolve`).
    pub rgb: Vec<u8>,
    /// Object index + 1 per pixel; 0 for walls, floors and empty space (filled by `resolve`).
    pub ids: Vec<u16>,
    /// The band's 1 / depth per pixel (larger is nearer); 0 where nothing was drawn.
    band_depth: Vec<f32>,
    /// The band's paint index + 1 per pixel, 0 for background (u32, the width of a depth, so the span loop
    /// vectorises).
    band_paint: Vec<u32>,
    triangles: Vec<Triangle>,
    paints: Vec<Paint>,
    background: [u8; 3],
}

/// Rows per band: 16 x 640 pixels of depth and paint are 80 KiB, within a core's L2 with room to spare.
pub const BAND_ROWS: usize = 16;

/// A triangle set up for rasterising: counter-clockwise, with its pixel bounds and edge and depth slopes.
#[derive(Debug, Clone, Copy)]
struct Triangle {
    v: [ScreenVertex; 3],
    min_x: f32,
    max_x: f32,
    min_y: usize,
    max_y: usize,
    inv_area: f32,
    /// d(edge function)/dx of the edges (b, c), (c, a), (a, b).
    steps: [f32; 3],
    /// d(1/depth)/dx.
    diz: f32,
    paint: u32,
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
            ids: Vec::new(),
            band_depth: Vec::new(),
            band_paint: Vec::new(),
            triangles: Vec::new(),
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
        self.band_depth.resize(width * BAND_ROWS, 0.0);
        self.band_paint.resize(width * BAND_ROWS, 0);
        self.triangles.clear();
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

    /// Draws the triangles, then computes colours and ids from the paints, and counts what each object covers
    /// into `coverage` (indexed by object id - 1).
    pub fn resolve(&mut self, coverage: &mut [Coverage]) {
        let mut rgb_of: Vec<[u8; 3]> = Vec::with_capacity(self.paints.len() + 1);
        rgb_of.push(self.background);
        rgb_of.extend(self.paints.iter().map(|p| p.colour.map(|c| c.clamp(0.0, 255.0) as u8)));
        let mut id_of: Vec<u16> = Vec::with_capacity(self.paints.len() + 1);
        id_of.push(0);
        id_of.extend(self.paints.iter().map(|p| p.id));
        let w = self.width;
        for y0 in (0..self.height).step_by(BAND_ROWS) {
            let rows = BAND_ROWS.min(self.height - y0);
            let depth = &mut self.band_depth[..rows * w];
            let paints = &mut self.band_paint[..rows * w];
            depth.fill(0.0);
            paints.fill(0);
            for t in &self.triangles {
                if t.max_y >= y0 && t.min_y < y0 + rows {
                    rasterise(t, y0, rows, w, depth, paints);
                }
            }
            // Runs of one paint along a row are written and counted at once: objects are mostly contiguous.
            let ids = &mut self.ids[y0 * w..(y0 + rows) * w];
            let rgb = &mut self.rgb[y0 * w * 3..(y0 + rows) * w * 3];
            for (r, ((paints, ids), rgb)) in
                paints.chunks_exact(w).zip(ids.chunks_exact_mut(w)).zip(rgb.chunks_exact_mut(w * 3)).enumerate()
            {
                let y = (y0 + r) as u32;
                let mut x = 0;
                while x < w {
                    let p = paints[x];
                    let end = run_end(paints, x);
                    fill_rgb(&mut rgb[x * 3..end * 3], rgb_of[p as usize]);
                    let id = id_of[p as usize];
                    ids[x..end].fill(id);
                    if id != 0
                        && let Some(c) = coverage.get_mut(usize::from(id) - 1)
                    {
                        c.add_run(x as u32, end as u32 - 1, y);
                    }
                    x = end;
                }
            }
        }
    }

    /// Queues a triangle, drawn with depth test by [`Canvas::resolve`]; pixel centres inside or on an edge are
    /// covered.
    pub fn fill_triangle(&mut self, v: [ScreenVertex; 3], paint: u16) {
        let [mut a, mut b, c] = v;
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
        let steps = [(b, c), (c, a), (a, b)].map(|(p, q)| -(q.y - p.y));
        // Inverse depth is linear in screen space too.
        let diz = (steps[0] * a.inv_z + steps[1] * b.inv_z + steps[2] * c.inv_z) * inv_area;
        self.triangles.push(Triangle {
            v: [a, b, c],
            min_x,
            max_x,
            min_y: min_y as usize,
            max_y: max_y as usize,
            inv_area,
            steps,
            diz,
            paint: u32::from(paint),
        });
    }
}

/// The edge function of (p, q) at (x, y): positive on the inside of a counter-clockwise triangle.
fn edge(p: ScreenVertex, q: ScreenVertex, x: f32, y: f32) -> f32 {
    (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x)
}

/// Rows whose spans are solved together: the same per-row arithmetic in lanes, which LLVM vectorises.
const ROW_LANES: usize = 4;

/// Draws the rows of `t` within the band of `rows` rows from `y0` into the band's buffers.
///
/// Each row's covered span is solved from the three edge functions, so the inner loop only interpolates depth
/// and writes: no per-pixel inside tests. The spans are solved [`ROW_LANES`] rows at a time, each lane doing
/// exactly the scalar operations of one row (so every row gets the span and depth it would get alone).
fn rasterise(t: &Triangle, y0: usize, rows: usize, w: usize, depth: &mut [f32], paints: &mut [u32]) {
    let (first, last) = (t.min_y.max(y0), t.max_y.min(y0 + rows - 1));
    let mut y = first;
    while y <= last {
        let spans = row_spans(t, y);
        for (j, &(lo, hi, iz0)) in spans.iter().enumerate().take(last + 1 - y) {
            if hi < lo {
                continue;
            }
            let (lo, hi) = (lo as usize, hi as usize);
            let row = (y + j - y0) * w;
            depth_test_span(&mut depth[row + lo..=row + hi], &mut paints[row + lo..=row + hi], iz0, t.diz, t.paint);
        }
        y += ROW_LANES;
    }
}

/// The covered span (first and last pixel, empty when last < first) and the inverse depth at its first pixel, for
/// the rows `y..y + ROW_LANES` of `t` (rows past the triangle come out empty or are ignored by the caller).
fn row_spans(t: &Triangle, y: usize) -> [(f32, f32, f32); ROW_LANES] {
    let [a, b, c] = t.v;
    let edges = [(b, c), (c, a), (a, b)];
    let (min_x, max_x, steps) = (t.min_x, t.max_x, t.steps);
    let x0 = min_x + 0.5;
    let py: [f32; ROW_LANES] = std::array::from_fn(|j| (y + j) as f32 + 0.5);
    let w0: [[f32; ROW_LANES]; 3] = edges.map(|(p, q)| py.map(|py| edge(p, q, x0, py)));
    let mut lo = [min_x; ROW_LANES];
    let mut hi = [max_x; ROW_LANES];
    for k in 0..3 {
        let s = steps[k];
        for j in 0..ROW_LANES {
            let wk = w0[k][j];
            if s > 0.0 {
                lo[j] = lo[j].max(min_x + ceil(-wk / s));
            } else if s < 0.0 {
                hi[j] = hi[j].min(min_x + floor(wk / -s));
            } else if wk < 0.0 {
                hi[j] = -1.0; // on the wrong side of a horizontal edge: nothing on this row
            }
        }
    }
    std::array::from_fn(|j| {
        let x = lo[j] - min_x;
        let iz0 = ((w0[0][j] + steps[0] * x) * a.inv_z
            + (w0[1][j] + steps[1] * x) * b.inv_z
            + (w0[2][j] + steps[2] * x) * c.inv_z)
            * t.inv_area;
        (lo[j], hi[j], iz0)
    })
}

/// The end (exclusive) of the run of equal values (paints, ids) starting at `x`: eight at a time while whole
/// chunks match (a fixed-size compare the compiler vectorises), then one by one.
pub(super) fn run_end<T: Copy + PartialEq>(values: &[T], x: usize) -> usize {
    let p = values[x];
    let mut end = x + 1;
    while let Some(chunk) = values.get(end..end + 8) {
        if chunk.iter().fold(true, |all, &q| all & (q == p)) {
            end += 8;
        } else {
            break;
        }
    }
    while end < values.len() && values[end] == p {
        end += 1;
    }
    end
}

/// Fills an RGB8 run with one colour. Short runs (floor-tile edges, labels) pixel by pixel; long ones (walls,
/// near tiles) by writing 16 pixels, then doubling the filled part with `memcpy`.
fn fill_rgb(run: &mut [u8], colour: [u8; 3]) {
    if run.len() <= 48 {
        for px in run.chunks_exact_mut(3) {
            px.copy_from_slice(&colour);
        }
        return;
    }
    for px in run[..48].chunks_exact_mut(3) {
        px.copy_from_slice(&colour);
    }
    let mut filled = 48;
    while filled < run.len() {
        let n = filled.min(run.len() - filled);
        run.copy_within(..n, filled);
        filled += n;
    }
}

/// Lane offsets 0..8 of one chunk of a span.
const LANES: [f32; 8] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// The depth test and write along one row span: pixel `k` has inverse depth `iz0 + diz * k`.
///
/// Chunks of eight, branch-free, with depth and paint of the same width, so LLVM vectorises it on the baseline
/// target (this loop is most of a frame's cost). `base + LANES[j]` is the exact integer `k` (spans are far
/// shorter than 2^24), so every pixel gets the same depth as `iz0 + diz * k` would give it.
fn depth_test_span(depth: &mut [f32], paints: &mut [u32], iz0: f32, diz: f32, paint: u32) {
    let n = depth.len().min(paints.len());
    let (depth, paints) = (&mut depth[..n], &mut paints[..n]);
    let mut depth_chunks = depth.chunks_exact_mut(8);
    let mut paint_chunks = paints.chunks_exact_mut(8);
    let mut k0 = 0usize;
    for (d, p) in (&mut depth_chunks).zip(&mut paint_chunks) {
        let base = k0 as f32;
        for j in 0..8 {
            keep_nearer(iz0 + diz * (base + LANES[j]), &mut d[j], &mut p[j], paint);
        }
        k0 += 8;
    }
    for (j, (d, p)) in depth_chunks.into_remainder().iter_mut().zip(paint_chunks.into_remainder()).enumerate() {
        keep_nearer(iz0 + diz * ((k0 + j) as f32), d, p, paint);
    }
}

/// One pixel's depth test and write. The selects are bit masks: LLVM turns `if` selects here into branches,
/// masks into vector code.
#[inline(always)]
fn keep_nearer(iz: f32, depth: &mut f32, paint_of: &mut u32, paint: u32) {
    let mask = 0u32.wrapping_sub(u32::from(iz > *depth));
    *depth = f32::from_bits((iz.to_bits() & mask) | (depth.to_bits() & !mask));
    *paint_of = (paint & mask) | (*paint_of & !mask);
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
