//! How each object looks: a handful of coloured boxes per object, chosen by category and state.

use glam::Vec3;

use crate::physics::enclosed;
use crate::scene::{Facing, Scene, SceneObject, Support};

/// An axis-aligned coloured box belonging to an object (or to the building when `id` is 0).
#[derive(Debug, Clone, Copy)]
pub struct Part {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
    /// Colour.
    pub colour: [u8; 3],
    /// Lit from within (screens, indicator lights, lamp shades).
    pub emissive: bool,
    /// Object index + 1, or 0.
    pub id: u16,
}

const WALL_HEIGHT_M: f32 = 2.5;
const INDICATOR_ON: [u8; 3] = [90, 255, 110];
const INDICATOR_OFF: [u8; 3] = [110, 25, 25];
const DARK: [u8; 3] = [30, 30, 34];

fn scale(c: [u8; 3], k: f32) -> [u8; 3] {
    [(c[0] as f32 * k).min(255.0) as u8, (c[1] as f32 * k).min(255.0) as u8, (c[2] as f32 * k).min(255.0) as u8]
}

/// Builds parts in an object-local frame: `u` runs along the front (left to right seen from the front), `v` from
/// the front face (0) to the back (1), `w` up; all in fractions of the object's size.
struct Local<'a> {
    o: &'a SceneObject,
    id: u16,
    out: &'a mut Vec<Part>,
}

impl Local<'_> {
    fn add(&mut self, u: [f32; 2], v: [f32; 2], w: [f32; 2], colour: [u8; 3], emissive: bool) {
        let [cx, cy, cz] = self.o.position.map(|c| c as f32);
        let [sx, sy, sz] = self.o.size.map(|c| c as f32);
        let (min, max) =
            (Vec3::new(cx - sx / 2.0, cy - sy / 2.0, cz), Vec3::new(cx + sx / 2.0, cy + sy / 2.0, cz + sz));
        // Map (u, v) fractions to world x/y given the facing; the front is at v = 0.
        let (xs, ys) = match self.o.facing {
            Facing::South => (u, v),
            Facing::North => ([1.0 - u[1], 1.0 - u[0]], [1.0 - v[1], 1.0 - v[0]]),
            Facing::East => ([1.0 - v[1], 1.0 - v[0]], u),
            Facing::West => (v, [1.0 - u[1], 1.0 - u[0]]),
        };
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let p_min = Vec3::new(lerp(min.x, max.x, xs[0]), lerp(min.y, max.y, ys[0]), lerp(min.z, max.z, w[0]));
        let p_max = Vec3::new(lerp(min.x, max.x, xs[1]), lerp(min.y, max.y, ys[1]), lerp(min.z, max.z, w[1]));
        self.out.push(Part { min: p_min, max: p_max, colour, emissive, id: self.id });
    }

    fn solid(&mut self, colour: [u8; 3]) {
        self.add([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], colour, false);
    }

    /// A box open at the front with its door swung out to the right, and a shelf at the inner floor.
    fn open_front(&mut self, colour: [u8; 3], inner_floor: f32, glow: bool) {
        let t = 0.06;
        let inner = if glow { [255, 235, 170] } else { scale(colour, 0.45) };
        self.add([0.0, 1.0], [1.0 - t, 1.0], [0.0, 1.0], inner, glow); // back
        self.add([0.0, t], [0.0, 1.0], [0.0, 1.0], colour, false); // left side
        self.add([1.0 - t, 1.0], [0.0, 1.0], [0.0, 1.0], colour, false); // right side
        self.add([0.0, 1.0], [0.0, 1.0], [1.0 - t, 1.0], colour, false); // top
        self.add([0.0, 1.0], [0.0, 1.0], [0.0, inner_floor.max(t)], colour, false); // bottom / shelf
        // The door, hinged at the right front edge, swung 90° out towards the viewer.
        let (width, depth) = match self.o.facing {
            Facing::North | Facing::South => (self.o.size[0], self.o.size[1]),
            Facing::East | Facing::West => (self.o.size[1], self.o.size[0]),
        };
        let door_len = if depth > 0.0 { (width / depth) as f32 } else { 1.0 };
        self.add([1.0, 1.0 + 0.05], [-door_len, 0.0], [0.02, 0.98], scale(colour, 0.85), false);
    }

    /// A box closed at the front, with a handle: upright at the left edge of a door (a fridge, a cabinet), or, for
    /// a drawer, two fronts one above the other with a bar across each, so a drawer is told from a cabinet by sight.
    fn closed_front(&mut self, colour: [u8; 3]) {
        self.solid(colour);
        if self.o.category == "drawer" {
            self.add([0.0, 1.0], [-0.02, 0.0], [0.48, 0.52], scale(colour, 0.6), false);
            self.add([0.3, 0.7], [-0.06, 0.0], [0.7, 0.78], DARK, false);
            self.add([0.3, 0.7], [-0.06, 0.0], [0.22, 0.3], DARK, false);
        } else {
            self.add([0.08, 0.14], [-0.06, 0.0], [0.35, 0.75], DARK, false);
        }
    }

    /// Open-topped container: floor plus four rims (a bowl, a sink).
    fn open_top(&mut self, colour: [u8; 3], floor: f32) {
        let t = 0.1;
        self.add([0.0, 1.0], [0.0, 1.0], [0.0, floor], colour, false);
        let rim = scale(colour, 0.8);
        self.add([0.0, t], [0.0, 1.0], [floor, 1.0], rim, false);
        self.add([1.0 - t, 1.0], [0.0, 1.0], [floor, 1.0], rim, false);
        self.add([0.0, 1.0], [0.0, t], [floor, 1.0], rim, false);
        self.add([0.0, 1.0], [1.0 - t, 1.0], [floor, 1.0], rim, false);
    }

    fn indicator(&mut self, on: bool) {
        let c = if on { INDICATOR_ON } else { INDICATOR_OFF };
        self.add([0.78, 0.92], [-0.05, 0.0], [0.8, 0.92], c, on);
    }
}

/// Appends the parts of one object.
pub fn object_parts(scene: &Scene, o: &SceneObject, id: u16, out: &mut Vec<Part>) {
    if enclosed(scene, o) {
        return; // hidden inside something closed
    }
    let colour = o.rgb();
    let open = o.is_open == Some(true);
    let on = o.is_on == Some(true);
    let mut l = Local { o, id, out };
    if o.sliced {
        // Four slices with gaps, the cut faces pale: sliced is seen at a glance, whatever the item.
        for k in 0..4 {
            let u0 = k as f32 * 0.26;
            l.add([u0, u0 + 0.2], [0.0, 1.0], [0.0, 1.0], colour, false);
            l.add([u0 + 0.2, u0 + 0.22], [0.05, 0.95], [0.05, 0.95], [238, 228, 196], false);
        }
        return;
    }
    match o.category.as_str() {
        "fridge" | "cabinet" | "drawer" => {
            let inner = o.category_info().map_or(0.1, |c| c.inner_floor) as f32;
            if open { l.open_front(colour, inner, false) } else { l.closed_front(colour) }
        }
        "microwave" | "oven" => {
            let inner = o.category_info().map_or(0.1, |c| c.inner_floor) as f32;
            if open {
                l.open_front(colour, inner, on);
            } else {
                l.solid(colour);
                let window = if on { [255, 170, 60] } else { DARK };
                l.add([0.1, 0.68], [-0.03, 0.0], [0.2, 0.8], window, on);
            }
            l.indicator(on);
        }
        "sink" => l.open_top(colour, 0.75),
        "faucet" => {
            // A pipe at the back, a spout over the basin, and running water when on.
            l.add([0.3, 0.7], [0.7, 1.0], [0.0, 1.0], colour, false);
            l.add([0.35, 0.65], [0.1, 0.7], [0.82, 1.0], colour, false);
            if on {
                l.add([0.4, 0.6], [0.12, 0.3], [-0.6, 0.82], [120, 175, 255], true);
            }
        }
        "bowl" => l.open_top(colour, 0.25),
        "table" => {
            l.add([0.0, 1.0], [0.0, 1.0], [0.93, 1.0], colour, false);
            for (u, v) in [
                ([0.03, 0.09], [0.05, 0.13]),
                ([0.91, 0.97], [0.05, 0.13]),
                ([0.03, 0.09], [0.87, 0.95]),
                ([0.91, 0.97], [0.87, 0.95]),
            ] {
                l.add(u, v, [0.0, 0.93], scale(colour, 0.7), false);
            }
        }
        "sofa" => {
            l.add([0.0, 1.0], [0.0, 1.0], [0.0, 0.55], colour, false);
            l.add([0.0, 1.0], [0.75, 1.0], [0.55, 1.0], scale(colour, 0.85), false);
            l.add([0.0, 0.1], [0.0, 0.75], [0.55, 0.75], scale(colour, 0.9), false);
            l.add([0.9, 1.0], [0.0, 0.75], [0.55, 0.75], scale(colour, 0.9), false);
        }
        "bed" => {
            l.add([0.0, 1.0], [0.0, 1.0], [0.0, 0.8], colour, false);
            l.add([0.0, 1.0], [0.0, 0.85], [0.8, 1.0], [225, 225, 235], false);
            l.add([0.15, 0.85], [0.86, 0.98], [0.8, 1.0], [250, 250, 250], false);
            l.add([0.0, 1.0], [0.98, 1.0], [0.0, 1.7], scale(colour, 0.7), false);
        }
        "lamp" | "desk_lamp" => {
            l.add([0.2, 0.8], [0.2, 0.8], [0.0, 0.04], DARK, false);
            l.add([0.45, 0.55], [0.45, 0.55], [0.0, 0.8], DARK, false);
            let shade = if on { [255, 236, 140] } else { scale(colour, 0.9) };
            l.add([0.0, 1.0], [0.0, 1.0], [0.8, 1.0], shade, on);
        }
        "television" => {
            l.add([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], DARK, false);
            let screen = if on { [70, 150, 255] } else { [18, 18, 22] };
            l.add([0.04, 0.96], [-0.05, 0.0], [0.08, 0.94], screen, on);
            l.indicator(on);
        }
        "toaster" | "coffee_machine" | "kettle" => {
            l.solid(colour);
            if o.category == "kettle" {
                // A handle at one side and a spout at the other: a kettle is told from a toaster by sight.
                l.add([1.0, 1.25], [0.35, 0.65], [0.3, 0.85], scale(colour, 0.8), false);
                l.add([-0.3, 0.0], [0.4, 0.6], [0.55, 0.7], scale(colour, 0.8), false);
            }
            if o.category == "toaster" {
                // Its two slots on top, glowing when on; dark when off, so a toaster is seen as one either way.
                let slot = if on { [255, 120, 30] } else { DARK };
                l.add([0.2, 0.8], [0.3, 0.4], [1.0, 1.02], slot, on);
                l.add([0.2, 0.8], [0.6, 0.7], [1.0, 1.02], slot, on);
            }
            if o.category == "coffee_machine" {
                // The dark recess at the front where the cup goes: told from a toaster by sight.
                l.add([0.25, 0.75], [-0.02, 0.0], [0.08, 0.55], DARK, false);
            }
            l.indicator(on);
        }
        "apple" => {
            l.solid(colour);
            l.add([0.45, 0.55], [0.45, 0.55], [1.0, 1.25], [90, 60, 30], false);
        }
        "mug" => {
            l.solid(colour);
            l.add([1.0, 1.3], [0.4, 0.6], [0.25, 0.75], colour, false);
        }
        "bottle" => {
            l.add([0.0, 1.0], [0.0, 1.0], [0.0, 0.7], colour, false);
            l.add([0.3, 0.7], [0.3, 0.7], [0.7, 1.0], colour, false);
        }
        "box" => {
            l.solid(colour);
            l.add([0.45, 0.55], [-0.01, 1.01], [0.0, 1.01], [210, 190, 140], false);
        }
        _ => l.solid(colour),
    }
}

/// Appends the walls, as boxes with id 0.
pub fn wall_parts(scene: &Scene, out: &mut Vec<Part>) {
    let t = crate::physics::WALL_HALF_THICKNESS_M as f32;
    for w in &scene.walls {
        let (a, b) = (w.a.map(|c| c as f32), w.b.map(|c| c as f32));
        let min = Vec3::new(a[0].min(b[0]) - t, a[1].min(b[1]) - t, 0.0);
        let max = Vec3::new(a[0].max(b[0]) + t, a[1].max(b[1]) + t, WALL_HEIGHT_M);
        out.push(Part { min, max, colour: w.colour, emissive: false, id: 0 });
    }
}

/// Floor tiles (checkered, 0.5 m) and a ceiling per room, as flat quads: (corners, colour, facing up).
pub fn floor_quads(scene: &Scene, out: &mut Vec<([Vec3; 4], [u8; 3], bool)>) {
    const TILE: f32 = 0.5;
    for room in &scene.rooms {
        let (x0, y0) = (room.min[0] as f32, room.min[1] as f32);
        let (x1, y1) = (room.max[0] as f32, room.max[1] as f32);
        let nx = ((x1 - x0) / TILE).ceil() as i32;
        let ny = ((y1 - y0) / TILE).ceil() as i32;
        for i in 0..nx {
            for j in 0..ny {
                let (ax, ay) = (x0 + i as f32 * TILE, y0 + j as f32 * TILE);
                let (bx, by) = ((ax + TILE).min(x1), (ay + TILE).min(y1));
                let colour = if (i + j) % 2 == 0 { room.floor } else { scale(room.floor, 0.85) };
                let q =
                    [Vec3::new(ax, ay, 0.0), Vec3::new(bx, ay, 0.0), Vec3::new(bx, by, 0.0), Vec3::new(ax, by, 0.0)];
                out.push((q, colour, true));
            }
        }
        let h = WALL_HEIGHT_M;
        let q = [Vec3::new(x0, y0, h), Vec3::new(x1, y0, h), Vec3::new(x1, y1, h), Vec3::new(x0, y1, h)];
        out.push((q, [236, 234, 228], false));
    }
}

/// Whether an object is drawn at all: items in the agent's hand are drawn as an overlay instead.
pub fn drawn(o: &SceneObject, held: Option<&str>) -> bool {
    held != Some(o.id.as_str())
        && !matches!(&o.support, Some(Support::Inside(p) | Support::On(p)) if Some(p.as_str()) == held)
}
