//! Seeded scene generation: rooms in a row, fixtures along the long walls, items on surfaces and in receptacles.

use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::catalogue::{COLOURS, category};
use super::geometry::snap;
use super::physics::{is_free, placement};
use super::scene::{AgentStart, Facing, Room, Scene, SceneObject, Support, Wall};

/// A room type: name, floor colour, wall colour, and fixtures with the probability of each.
type RoomType = (&'static str, [u8; 3], [u8; 3], &'static [(&'static str, f64)]);

/// Room types with their fixtures.
const ROOMS: &[RoomType] = &[
    (
        "kitchen",
        [205, 190, 160],
        [226, 214, 190],
        &[
            ("counter", 1.0),
            ("fridge", 0.95),
            ("sink", 0.8),
            ("oven", 0.6),
            ("cabinet", 0.7),
            ("table", 0.7),
            ("counter", 0.4),
        ],
    ),
    (
        "living_room",
        [150, 110, 80],
        [200, 206, 214],
        &[("sofa", 0.95), ("shelf", 0.8), ("lamp", 0.8), ("table", 0.7), ("cabinet", 0.4), ("drawer", 0.3)],
    ),
    (
        "bedroom",
        [170, 160, 150],
        [205, 220, 205],
        &[("bed", 1.0), ("lamp", 0.8), ("drawer", 0.8), ("shelf", 0.5), ("table", 0.4), ("cabinet", 0.3)],
    ),
];

/// Things that stand on other fixtures: (category, probability, preferred supports).
const ON_FIXTURES: &[(&str, f64, &[&str])] = &[
    ("toaster", 0.75, &["counter"]),
    ("microwave", 0.7, &["counter"]),
    ("coffee_machine", 0.5, &["counter"]),
    ("television", 0.8, &["shelf", "table", "drawer"]),
];

/// Items and where they may start.
const ITEMS: &[(&str, &[&str])] = &[
    ("apple", &["table", "counter", "fridge", "bowl"]),
    ("mug", &["table", "counter", "cabinet", "shelf"]),
    ("bowl", &["table", "counter"]),
    ("plate", &["table", "counter"]),
    ("book", &["shelf", "table", "bed", "sofa", "drawer"]),
    ("bread", &["counter", "table", "fridge"]),
    ("box", &["shelf", "table", "bed"]),
    ("remote", &["sofa", "table", "shelf", "drawer"]),
    ("bottle", &["fridge", "counter", "table", "cabinet"]),
    ("kettle", &["counter"]),
];

const FIXTURE_COLOURS: &[(&str, &[&str])] = &[
    ("fridge", &["white", "grey"]),
    ("counter", &["grey", "brown", "white"]),
    ("sink", &["grey", "white"]),
    ("oven", &["black", "grey"]),
    ("cabinet", &["brown", "white", "blue"]),
    ("table", &["brown", "white", "black"]),
    ("sofa", &["blue", "green", "red", "grey"]),
    ("shelf", &["brown", "white"]),
    ("lamp", &["yellow", "white", "orange"]),
    ("drawer", &["brown", "white", "purple"]),
    ("bed", &["blue", "purple", "green", "red"]),
    ("toaster", &["red", "grey", "black"]),
    ("microwave", &["white", "black", "grey"]),
    ("coffee_machine", &["black", "red"]),
    ("television", &["black"]),
];

/// A builder for one scene.
struct Builder {
    rng: ChaCha8Rng,
    objects: Vec<SceneObject>,
}

impl Builder {
    fn next_id(&self, cat: &str) -> String {
        let n = self.objects.iter().filter(|o| o.category == cat).count() + 1;
        format!("{cat}_{n}")
    }

    fn colour_for(&mut self, cat: &str) -> String {
        let used: Vec<&str> = self.objects.iter().filter(|o| o.category == cat).map(|o| o.colour.as_str()).collect();
        let options: Vec<&str> = match FIXTURE_COLOURS.iter().find(|(c, _)| *c == cat) {
            Some((_, list)) => list.to_vec(),
            None => COLOURS.iter().map(|(n, _)| *n).collect(),
        };
        let free: Vec<&str> = options.iter().copied().filter(|c| !used.contains(c)).collect();
        let pool = if free.is_empty() {
            COLOURS.iter().map(|(n, _)| *n).filter(|c| !used.contains(c)).collect()
        } else {
            free
        };
        pool.choose(&mut self.rng).copied().unwrap_or("grey").to_string()
    }

    fn make(&mut self, cat: &str, room: &str, facing: Facing) -> Option<SceneObject> {
        let info = category(cat)?;
        let [w, d, h] = info.size;
        let size = match facing {
            Facing::North | Facing::South => [w, d, h],
            Facing::East | Facing::West => [d, w, h],
        };
        let colour = self.colour_for(cat);
        let is_open = info.openable.then_some(false);
        let is_on = info.toggleable.then_some(false);
        Some(SceneObject {
            id: self.next_id(cat),
            category: cat.to_string(),
            position: [0.0, 0.0, 0.0],
            size,
            facing,
            colour,
            is_open,
            is_on,
            sliced: false,
            support: None,
            room: room.to_string(),
        })
    }
}

/// Generates a scene from a seed: 1 to 3 rooms (`rooms` fixes the count).
pub fn generate_scene(seed: u64, rooms: Option<usize>) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_rooms = rooms.unwrap_or_else(|| [1, 2, 2, 3, 3][rng.random_range(0..5)]).clamp(1, 3);
    let mut types: Vec<usize> = (0..ROOMS.len()).collect();
    types.shuffle(&mut rng);
    types.truncate(n_rooms);
    let depth = [4.0, 4.5, 5.0][rng.random_range(0..3)];

    let mut b = Builder { rng, objects: Vec::new() };
    let mut room_list = Vec::new();
    let mut x0 = 0.0;
    for &t in &types {
        let width = [4.0, 4.5, 5.0, 5.5][b.rng.random_range(0..4)];
        let (name, floor, wall, _) = ROOMS[t];
        room_list.push(Room { name: name.to_string(), min: [x0, 0.0], max: [x0 + width, depth], floor, wall });
        x0 += width;
    }
    let walls = build_walls(&room_list, depth);

    for (ri, &t) in types.iter().enumerate() {
        let room = room_list[ri].clone();
        // Two bands (south wall facing north, north wall facing south), filled left to right.
        let mut cursors = [room.min[0] + 0.25, room.min[0] + 0.25];
        for (cat, p) in ROOMS[t].3 {
            if b.rng.random::<f64>() >= *p {
                continue;
            }
            let band = b.rng.random_range(0..2usize);
            let facing = if band == 0 { Facing::North } else { Facing::South };
            let Some(mut o) = b.make(cat, &room.name, facing) else { continue };
            let [w, d, _] = o.size;
            let mut placed = false;
            for k in [band, 1 - band] {
                let start = cursors[k];
                if start + w <= room.max[0] - 0.25 {
                    let y = if k == 0 { room.min[1] + 0.06 + d / 2.0 } else { room.max[1] - 0.06 - d / 2.0 };
                    o.facing = if k == 0 { Facing::North } else { Facing::South };
                    o.position = [snap(start + w / 2.0), snap(y), 0.0];
                    cursors[k] = start + w + b.rng.random_range(0.2..0.6);
                    placed = true;
                    break;
                }
            }
            if placed {
                b.objects.push(o);
            }
        }
    }

    for (cat, p, supports) in ON_FIXTURES {
        if b.rng.random::<f64>() >= *p {
            continue;
        }
        let hosts: Vec<SceneObject> =
            b.objects.iter().filter(|o| supports.contains(&o.category.as_str())).cloned().collect();
        let Some(host) = hosts.choose(&mut b.rng).cloned() else { continue };
        let Some(mut o) = b.make(cat, &host.room, host.facing) else { continue };
        let tmp = scene_of(&room_list, &walls, &b.objects);
        if let Some(spot) = placement(&tmp, &o, &host, false) {
            // Appliances sit at the front edge of their support so they face the room.
            o.position = spot;
            o.support = Some(Support::On(host.id.clone()));
            b.objects.push(o);
        }
    }

    let n_items = b.rng.random_range(5..10);
    for _ in 0..n_items {
        let (cat, hosts) = ITEMS[b.rng.random_range(0..ITEMS.len())];
        let candidates: Vec<SceneObject> = b
            .objects
            .iter()
            .filter(|o| {
                hosts.contains(&o.category.as_str()) && o.support.is_none()
                    || o.category == "bowl" && hosts.contains(&"bowl")
            })
            .cloned()
            .collect();
        let Some(host) = candidates.choose(&mut b.rng).cloned() else { continue };
        let Some(mut o) = b.make(cat, &host.room, host.facing) else { continue };
        let inside = host.category_info().is_some_and(|c| c.receptacle);
        let tmp = scene_of(&room_list, &walls, &b.objects);
        if let Some(spot) = placement(&tmp, &o, &host, inside) {
            o.position = spot;
            o.support = Some(if inside { Support::Inside(host.id.clone()) } else { Support::On(host.id.clone()) });
            b.objects.push(o);
        }
    }

    b.objects.sort_by(|a, c| a.id.cmp(&c.id));
    let mut scene = scene_of(&room_list, &walls, &b.objects);
    scene.agent = random_start(&scene, &mut b.rng);
    scene
}

fn scene_of(rooms: &[Room], walls: &[Wall], objects: &[SceneObject]) -> Scene {
    Scene {
        rooms: rooms.to_vec(),
        walls: walls.to_vec(),
        objects: objects.to_vec(),
        agent: AgentStart { x: 0.0, y: 0.0, yaw_steps: 0, tilt_steps: 0, held: None },
    }
}

/// Outer walls plus interior walls with a 1 m doorway in the middle.
fn build_walls(rooms: &[Room], depth: f64) -> Vec<Wall> {
    let x_end = rooms.last().map_or(0.0, |r| r.max[0]);
    let colour = |r: &Room| r.wall;
    let mut walls = Vec::new();
    for r in rooms {
        walls.push(Wall { a: [r.min[0], 0.0], b: [r.max[0], 0.0], colour: colour(r) });
        walls.push(Wall { a: [r.min[0], depth], b: [r.max[0], depth], colour: colour(r) });
    }
    if let Some(first) = rooms.first() {
        walls.push(Wall { a: [0.0, 0.0], b: [0.0, depth], colour: colour(first) });
    }
    if let Some(last) = rooms.last() {
        walls.push(Wall { a: [x_end, 0.0], b: [x_end, depth], colour: colour(last) });
    }
    let door_lo = snap(((depth / 2.0 - 0.5) * 4.0).round() / 4.0);
    for pair in rooms.windows(2) {
        let x = pair[0].max[0];
        walls.push(Wall { a: [x, 0.0], b: [x, door_lo], colour: colour(&pair[0]) });
        walls.push(Wall { a: [x, door_lo + 1.0], b: [x, depth], colour: colour(&pair[0]) });
    }
    walls
}

/// A free floor cell on the 0.25 m grid, any heading, level camera.
pub fn random_start(scene: &Scene, rng: &mut ChaCha8Rng) -> AgentStart {
    let cells = free_cells(scene);
    let (x, y) = cells.choose(rng).copied().unwrap_or((0.5, 0.5));
    AgentStart { x, y, yaw_steps: rng.random_range(0..12), tilt_steps: 0, held: None }
}

/// Every free cell of the 0.25 m grid, west to east then south to north.
pub fn free_cells(scene: &Scene) -> Vec<(f64, f64)> {
    let max_x = scene.rooms.iter().map(|r| r.max[0]).fold(0.0, f64::max);
    let max_y = scene.rooms.iter().map(|r| r.max[1]).fold(0.0, f64::max);
    let mut out = Vec::new();
    let (nx, ny) = ((max_x / 0.25) as i64, (max_y / 0.25) as i64);
    for i in 0..=nx {
        for j in 0..=ny {
            let (x, y) = (i as f64 * 0.25, j as f64 * 0.25);
            if is_free(scene, x, y) {
                out.push((x, y));
            }
        }
    }
    out
}
