"""MujocoHouseEnv: the built-in house scenes in MuJoCo, under praxis's action language.

The agent moves like the built-in world's (0.25 m steps, 30 degree turns and tilts, camera 1.5 m up, 90 degree
horizontal field of view at 640x480) so the same packs, budgets and oracle plans apply; everything else is MuJoCo:
the frames are MuJoCo renders (EGL or OSMesa, shadows and MSAA off), a move is refused when the agent's collision
cylinder touches a wall or floor-standing fixture, a click is resolved to an object through the segmentation
render, doors and drawers are driven by position actuators until their joint settles, a picked item is carried
(hidden, without collisions, gravity-compensated), a placed item is set above its slot and left to settle, and
the predicates are read back from the physics state: open when the joint is past half its range, inside or on
by the item's geometry against its receptacle or surface (a fixture, such as a microwave on a counter, where the
scene stands it; slots on a surface keep clear of it). An item directly inside a microwave that is on becomes
heated, inside a fridge that is closed cooled, and stays so, as in the built-in world.
"""

import math

import mujoco
import numpy as np

from ..protocol import info
from .camera import OffscreenCamera
from .labels import label_files
from .mjcf import AGENT_RADIUS_M, HIDDEN_GROUP, SLAB_GROUP, build_mjcf

MOVE_STEP_M = 0.25
CAMERA_HEIGHT_M = 1.5
INTERACTION_RANGE_M = 1.5
MIN_VISIBLE_PIXELS = 12
TILT_MIN, TILT_MAX = -1, 2  # in 30 degree steps; positive looks down
HELD_Z_M = 1.0
DROP_AHEAD_M = 0.4  # the built-in world's (envs/house/src/world.rs)
SETTLE_STEPS = 250
ACTUATE_MAX_STEPS = 2500

HEADING = [
    (1.0, 0.0), (math.sqrt(3) / 2, 0.5), (0.5, math.sqrt(3) / 2), (0.0, 1.0), (-0.5, math.sqrt(3) / 2),
    (-math.sqrt(3) / 2, 0.5), (-1.0, 0.0), (-math.sqrt(3) / 2, -0.5), (-0.5, -math.sqrt(3) / 2), (0.0, -1.0),
    (0.5, -math.sqrt(3) / 2), (math.sqrt(3) / 2, -0.5),
]


def snap(v):
    return round(v * 1e6) / 1e6


def point_box_distance(p, lo, hi):
    dx = max(lo[0] - p[0], 0.0, p[0] - hi[0])
    dy = max(lo[1] - p[1], 0.0, p[1] - hi[1])
    return math.hypot(dx, dy)


# How far a settled item may sit from its slot (see `placement`).
SETTLE_DRIFT_M = 0.02

class MujocoHouseEnv:
    """The praxis env protocol over a MuJoCo model rebuilt from each task's house scene."""

    def __init__(
        self, catalogue, colours=None, width=640, height=480, hfov_deg=90.0, max_navigate_steps=10, labels=True
    ):
        self.catalogue = {c["name"]: c for c in catalogue}
        self.target = None  # the object this step's interact_pixel resolved to
        self.catalogue_list = catalogue
        self.colours = colours or {}
        self.width, self.height = width, height
        self.fovy = math.degrees(2 * math.atan(math.tan(math.radians(hfov_deg) / 2) * height / width))
        self.max_navigate_steps = max_navigate_steps
        # Off: no category text on any object, so objects are told apart by sight alone (--labels off).
        self.labels = label_files(self.catalogue) if labels else {}
        self.model = None
        self.renderer = None  # an OffscreenCamera, made at the first reset: on the thread that will use it
        self.support_cache = None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.options = mujoco.MjvOption()
        self.options.geomgroup[HIDDEN_GROUP] = 0
        self.object_options = mujoco.MjvOption()  # the segmentation pass's: without the slabs either
        self.object_options.geomgroup[HIDDEN_GROUP] = 0
        self.object_options.geomgroup[SLAB_GROUP] = 0
        # Pixel coordinates of the flattened frame, and the row and column numbers, made once rather than per render.
        self.pixel_ys, self.pixel_xs = np.divmod(np.arange(width * height), width)
        self.row_numbers, self.col_numbers = np.arange(height), np.arange(width)

    # --- protocol -------------------------------------------------------------------------------------------

    def reset(self, task, seed):
        scene = task["scene"]
        for o in scene.get("objects", []):
            if o.get("category") not in self.catalogue:
                raise ValueError(f"object {o.get('id')!r}: unknown category {o.get('category')!r}")
        xml, objects = build_mjcf(scene, self.catalogue_list, self.colours, self.labels)
        xml = xml.replace('fovy="73.7398"', f'fovy="{self.fovy:.4f}"')
        xml = xml.replace('offwidth="640" offheight="480"', f'offwidth="{self.width}" offheight="{self.height}"')
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.rng = np.random.default_rng(seed)  # the house has no randomness; kept for backends built on this one
        self.objects = objects
        self.by_id = {o.id: o for o in objects}
        self.rooms = [(r["min"], r["max"]) for r in scene["rooms"]]
        m = self.model
        # int16: the object map made through it is a quarter of int64's bytes to scan; scenes hold far fewer objects.
        if len(objects) >= 2**15:
            raise ValueError(f"the scene has {len(objects)} objects; the MuJoCo backend takes at most {2**15 - 1}")
        self.geom_to_object = np.full(m.ngeom + 1, -1, dtype=np.int16)
        for o in objects:
            o.geom_ids = [m.geom(g).id for g in o.geoms]
            for g in o.geom_ids:
                self.geom_to_object[g] = o.index
            o.body_id = m.body(o.body).id
            o.qpos_adr = m.jnt_qposadr[m.joint(f"{o.body}_free").id] if o.free else None
            o.qvel_adr = m.jnt_dofadr[m.joint(f"{o.body}_free").id] if o.free else None
            o.joint_adr = m.jnt_qposadr[m.joint(o.joint).id] if o.joint else None
            o.actuator_id = m.actuator(o.actuator).id if o.actuator else None
            o.contype = [int(m.geom_contype[g]) for g in o.geom_ids]
            o.conaffinity = [int(m.geom_conaffinity[g]) for g in o.geom_ids]
            o.group = [int(m.geom_group[g]) for g in o.geom_ids]
            o.is_on = None
        self.agent_geom = m.geom("agent_body").id
        self.agent_mocap = m.body_mocapid[m.body("agent").id]
        for o, src in zip(objects, scene["objects"]):
            # What a fixture stands on (an appliance on a counter) never changes: kept from the scene, since the
            # geometric support test below is for items. Slots on a surface must avoid it, as the built-in world's do.
            support = {} if o.free else (src.get("support") or {})
            o.fixed_inside, o.fixed_on = support.get("inside"), support.get("on")
            if o.joint:
                q = o.joint_open if src.get("is_open") else 0.0
                self.data.qpos[o.joint_adr] = q
                self.data.ctrl[o.actuator_id] = q
            if o.cat["toggleable"]:
                self.set_power(o, bool(src.get("is_on")))
        agent = scene["agent"]
        self.x, self.y = float(agent["x"]), float(agent["y"])
        self.yaw = int(agent.get("yaw_steps", 0)) % 12
        self.tilt = max(TILT_MIN, min(TILT_MAX, int(agent.get("tilt_steps", 0))))
        self.held = None
        held = agent.get("held")
        mujoco.mj_forward(m, self.data)
        if held is not None:
            if held not in self.by_id or not self.by_id[held].free:
                raise ValueError(f"the agent starts holding {held!r}, which is not a pickable item of the scene")
            self.hold(self.by_id[held])
        self.settle(SETTLE_STEPS)
        if not self.free_at(self.x, self.y):
            raise ValueError(f"the agent's start ({self.x}, {self.y}) is not free floor")
        self.step_index = 0
        self.over = False
        self.seen = set()
        self.heated, self.cooled = set(), set()
        self.sliced = set()
        self.cleaned = set()
        for o, src in zip(self.objects, scene["objects"]):
            if src.get("sliced"):
                self.mark_sliced(o)
        self.support_cache = None
        self.update_temperatures()
        if self.renderer is None:
            self.renderer = OffscreenCamera(self.width, self.height)
        self.renderer.load(m)
        self.render()
        return self.observation()

    def step(self, action):
        if self.model is None:
            raise RuntimeError("step before reset")
        self.step_index += 1
        self.support_cache = None  # the action may move things; world_state and the temperatures read it after
        name = action.get("name")
        self.target = None
        if name == "navigate":
            valid, reason, changed = self.navigate(action.get("direction"), int(action.get("steps", 1)))
        elif name == "interact_pixel":
            reason = self.interact(action.get("verb"), action.get("x"), action.get("y"))
            valid, changed = reason is None, reason is None and action.get("verb") != "ground"
        elif name == "report":
            self.over = True
            valid, reason, changed = True, None, False
        elif name == "drop":
            reason = self.drop()
            valid, changed = reason is None, reason is None
        else:
            valid, reason, changed = False, f"unknown action {name!r}", False
        self.update_temperatures()
        if changed:
            self.render()
        return self.observation(), {**info(valid, reason, self.over), "target": self.target}

    def world_state(self):
        here = (self.x, self.y)
        objects = {}
        supports = self.settled_supports()
        for o in self.objects:
            held = self.held is o
            pos = self.position(o)
            vp = self.view_points.get(o.index)
            # Items by their geometry; fixtures as the scene stands them (the built-in world reports both).
            inside, on = supports.get(o.index, (None, None)) if o.free else (o.fixed_inside, o.fixed_on)
            lo, hi = self.footprint(o)
            objects[o.id] = {
                "category": o.category,
                "position": [snap(self.x), snap(self.y), HELD_Z_M] if held else [snap(v) for v in pos],
                "is_on": o.is_on,
                "is_open": self.is_open(o),
                "inside": None if held else inside,
                "on": None if held else on,
                "distance_m": 0.0 if held else snap(point_box_distance(here, lo, hi)),
                "in_view": vp is not None,
                "view_point": vp,
            }
            if o.id in self.heated:
                objects[o.id]["heated"] = True
            if o.id in self.cooled:
                objects[o.id]["cooled"] = True
            if o.id in self.sliced:
                objects[o.id]["sliced"] = True
            if o.id in self.cleaned:
                objects[o.id]["cleaned"] = True
        return {
            "agent": {"x": self.x, "y": self.y, "yaw_deg": self.yaw * 30.0, "tilt_deg": self.tilt * 30.0},
            "held": self.held.id if self.held else None,
            "objects": objects,
            "seen": sorted(self.seen),
        }

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    # --- the agent ------------------------------------------------------------------------------------------

    def room_at(self, x, y):
        return any(lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] for lo, hi in self.rooms)

    def free_at(self, x, y):
        """Whether the agent's cylinder fits at (x, y): in a room and touching no wall or floor-standing fixture."""
        if not self.room_at(x, y):
            return False
        d = self.data
        d.mocap_pos[self.agent_mocap] = [x, y, 0.0]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        n = d.ncon
        hit = bool(n) and bool(np.any((d.contact.geom1[:n] == self.agent_geom) | (d.contact.geom2[:n] == self.agent_geom)))
        d.mocap_pos[self.agent_mocap] = [self.x, self.y, 0.0]
        return not hit

    def navigate(self, direction, steps):
        if steps < 1 or steps > self.max_navigate_steps:
            return False, f"steps must be 1 to {self.max_navigate_steps}", False
        offsets = {"forward": 0, "left": 3, "backward": 6, "right": 9}
        if direction in offsets:
            dx, dy = HEADING[(self.yaw + offsets[direction]) % 12]
            for done in range(steps):
                nx, ny = snap(self.x + MOVE_STEP_M * dx), snap(self.y + MOVE_STEP_M * dy)
                if not self.free_at(nx, ny):
                    return False, f"blocked after {done} of {steps} steps", done > 0
                self.x, self.y = nx, ny
                self.data.mocap_pos[self.agent_mocap] = [nx, ny, 0.0]
            if self.held is not None:
                self.hold(self.held)
            return True, None, True
        if direction == "turn_left":
            self.yaw = (self.yaw + steps) % 12
        elif direction == "turn_right":
            self.yaw = (self.yaw + 12 - steps % 12) % 12
        elif direction in ("look_up", "look_down"):
            want = self.tilt + (steps if direction == "look_down" else -steps)
            got = max(TILT_MIN, min(TILT_MAX, want))
            changed = got != self.tilt
            self.tilt = got
            if got != want:
                return False, "the camera cannot tilt further", changed
        else:
            return False, f"unknown direction {direction!r}", False
        return True, None, True

    # --- interaction ----------------------------------------------------------------------------------------

    def interact(self, verb, x, y):
        if not isinstance(x, (int, float)) or not isinstance(y, (int, float)) or not (0 <= x <= 1000 and 0 <= y <= 1000):
            return "pixel coordinates must be numbers from 0 to 1000"
        px = int(min(max(math.floor(x / 1000 * self.width), 0), self.width - 1))
        py = int(min(max(math.floor(y / 1000 * self.height), 0), self.height - 1))
        index = int(self.object_map[py, px])
        if index < 0:
            return "nothing to interact with at that pixel"
        target = self.objects[index]
        self.target = target.id
        if verb == "ground":
            # Selects what is under the pixel, in reach or not, and changes nothing (VIGIL's `ground`).
            return None
        lo, hi = self.footprint(target)
        d = point_box_distance((self.x, self.y), lo, hi)
        if d > INTERACTION_RANGE_M:
            return f"the {target.category} is out of reach ({d:.1f} m; reach is {INTERACTION_RANGE_M} m)"
        blocker = self.blocker(verb, target)
        if blocker:
            return blocker
        if verb == "pick":
            self.hold(target)
        elif verb == "place":
            return self.place(target)
        elif verb in ("open", "close"):
            self.actuate(target, target.joint_open if verb == "open" else 0.0)
            if self.is_open(target) != (verb == "open"):
                return f"the {target.category} is stuck"
        elif verb in ("activate", "deactivate"):
            self.set_power(target, verb == "activate")
        elif verb == "slice":
            self.mark_sliced(target)
        return None

    def mark_sliced(self, o):
        """Slices an item: it stays one body; its geoms turn halfway to the pale colour of a cut face (keeping their
        hue, so "the red apple" is still red), so a frame shows it."""
        self.sliced.add(o.id)
        for g in o.geom_ids:
            r, gr, b, a = self.model.geom_rgba[g]
            self.model.geom_rgba[g] = [(r + 0.93) / 2, (gr + 0.89) / 2, (b + 0.77) / 2, a]

    def blocker(self, verb, target):
        cat, name = target.cat, target.category
        if verb == "pick":
            if self.held is not None:
                return f"hands are full (holding {self.held.id})"
            if not cat["pickable"]:
                return f"the {name} cannot be picked up"
            if self.enclosed(target):
                return f"the {name} is inside something closed"
            return None
        if verb == "place":
            if self.held is None:
                return "nothing in hand to place"
            if cat["receptacle"] and self.is_open(target) is False:
                return f"the {name} is closed"
            if not cat["receptacle"] and not cat["surface"]:
                return f"nothing can be placed in or on the {name}"
            return None
        if verb in ("open", "close"):
            state = self.is_open(target)
            if state is None:
                return f"the {name} cannot be opened or closed"
            if state == (verb == "open"):
                return f"the {name} is already {'open' if state else 'closed'}"
            return None
        if verb == "slice":
            if not cat.get("sliceable"):
                return f"the {name} cannot be sliced"
            if target.id in self.sliced:
                return f"the {name} is already sliced"
            if self.held is None or self.held.category != "knife":
                return "slicing needs a knife in hand"
            if self.enclosed(target):
                return f"the {name} is inside something closed"
            return None
        if verb in ("activate", "deactivate"):
            if target.is_on is None:
                return f"the {name} cannot be switched on or off"
            if target.is_on == (verb == "activate"):
                return f"the {name} is already {'on' if target.is_on else 'off'}"
            return None
        return f"unknown verb {verb!r}"

    def hold(self, o):
        """Carries an item: hidden, collision-free, gravity-compensated, at the agent."""
        m, d = self.model, self.data
        for g in o.geom_ids:
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
            m.geom_group[g] = HIDDEN_GROUP
        m.body_gravcomp[o.body_id] = 1.0
        d.qpos[o.qpos_adr:o.qpos_adr + 7] = [self.x, self.y, HELD_Z_M, 1, 0, 0, 0]
        d.qvel[o.qvel_adr:o.qvel_adr + 6] = 0
        mujoco.mj_forward(m, d)
        self.held = o

    def place(self, target):
        item = self.held
        inside = bool(target.cat["receptacle"])
        spot = self.placement(item, target, inside)
        if spot is None:
            return f"no room left on the {target.category}"
        m, d = self.model, self.data
        for g, ct, ca, gr in zip(item.geom_ids, item.contype, item.conaffinity, item.group):
            m.geom_contype[g], m.geom_conaffinity[g], m.geom_group[g] = ct, ca, gr
        m.body_gravcomp[item.body_id] = 0.0
        angle = 0.0
        d.qpos[item.qpos_adr:item.qpos_adr + 7] = [spot[0], spot[1], spot[2] + 0.005, math.cos(angle / 2), 0, 0, math.sin(angle / 2)]
        d.qvel[item.qvel_adr:item.qvel_adr + 6] = 0
        self.held = None
        self.settle(SETTLE_STEPS)
        return None

    def drop(self):
        """Lets go of what is held: it falls to the floor just ahead of the agent's feet, as the built-in world drops
        it (DROP_AHEAD_M), and settles."""
        item = self.held
        if item is None:
            return "nothing is held"
        m, d = self.model, self.data
        for g, ct, ca, gr in zip(item.geom_ids, item.contype, item.conaffinity, item.group):
            m.geom_contype[g], m.geom_conaffinity[g], m.geom_group[g] = ct, ca, gr
        m.body_gravcomp[item.body_id] = 0.0
        yaw = math.radians(self.yaw * 30.0)
        x, y = self.x + DROP_AHEAD_M * math.cos(yaw), self.y + DROP_AHEAD_M * math.sin(yaw)
        d.qpos[item.qpos_adr:item.qpos_adr + 7] = [x, y, 0.005, 1, 0, 0, 0]  # the body frame is at its base
        d.qvel[item.qvel_adr:item.qvel_adr + 6] = 0
        self.held = None
        self.settle(SETTLE_STEPS)
        return None

    def placement(self, item, target, inside):
        """The built-in world's slot rule: the first free slot along the target's longer side. Items here sit where
        the physics settled them, up to a couple of centimetres from the slot they were put in, so a slot the built-in
        world finds clear by a hair would read as taken: the clearance allows SETTLE_DRIFT_M for it."""
        cat = target.cat
        tx, ty, tz = self.position(target)
        w, dpt, h = target.size
        z = tz + h * (cat["inner_floor"] if inside else cat["top"])
        along_x = w >= dpt
        length = w if along_x else dpt
        isize = max(item.size[0], item.size[1])
        usable = max(length - isize, 0.0)
        supports = self.supports()
        occupants = [
            o for o in self.objects
            if o is not item and (target.id in supports.get(o.index, (None, None)) or target.id in (o.fixed_inside, o.fixed_on))
        ]
        for frac in (0.5, 0.25, 0.75, 0.125, 0.875, 0.375, 0.625):
            off = (frac - 0.5) * usable
            x, y = (tx + off, ty) if along_x else (tx, ty + off)
            clear = True
            for o in occupants:
                ox, oy, _ = self.position(o)
                gap = (max(o.size[0], o.size[1]) + isize) / 2
                if max(abs(ox - x), abs(oy - y)) < gap * 0.9 - SETTLE_DRIFT_M:
                    clear = False
                    break
            if clear:
                return [snap(x), snap(y), snap(z)]
        return None

    def actuate(self, o, target_q):
        """Drives the door or drawer joint with its actuator until it settles at the target."""
        d = self.data
        d.ctrl[o.actuator_id] = target_q
        for i in range(ACTUATE_MAX_STEPS // 50):
            mujoco.mj_step(self.model, d, nstep=50)
            if self.held is not None:
                self.pin_held()
            q, v = d.qpos[o.joint_adr], d.qvel[self.model.jnt_dofadr[self.model.joint(o.joint).id]]
            if abs(q - target_q) < 0.02 * max(o.joint_open, 0.1) and abs(v) < 0.02:
                break
        mujoco.mj_forward(self.model, d)

    def settle(self, steps):
        mujoco.mj_step(self.model, self.data, nstep=steps)
        if self.held is not None:
            self.pin_held()
        mujoco.mj_forward(self.model, self.data)

    def pin_held(self):
        o, d = self.held, self.data
        d.qpos[o.qpos_adr:o.qpos_adr + 7] = [self.x, self.y, HELD_Z_M, 1, 0, 0, 0]
        d.qvel[o.qvel_adr:o.qvel_adr + 6] = 0

    def set_power(self, o, on):
        o.is_on = bool(on)
        colour = {"television": [0.55, 0.75, 1.0, 1], "lamp": [1.0, 0.93, 0.55, 1]}.get(o.category, [0.2, 1.0, 0.3, 1])
        for g in o.indicator:
            self.model.geom_rgba[self.model.geom(g).id] = colour if on else [0.12, 0.12, 0.12, 1]

    # --- reading the physics --------------------------------------------------------------------------------

    def position(self, o):
        """The centre of the object's base, from the physics state."""
        return [float(v) for v in self.data.xpos[o.body_id]]

    def footprint(self, o):
        x, y, _ = self.position(o)
        w, dpt, _ = o.size
        return (x - w / 2, y - dpt / 2), (x + w / 2, y + dpt / 2)

    def is_open(self, o):
        if o.joint is None:
            return None
        return bool(self.data.qpos[o.joint_adr] > 0.5 * o.joint_open)

    def supports(self):
        """``{index: (inside, on)}`` for items, read from geometry: inside a receptacle's interior, else resting on
        a surface's top (within 4 cm)."""
        out = {}
        for o in self.objects:
            if not o.free or o is self.held:
                continue
            x, y, z = self.position(o)
            inside = on = None
            best = None
            for r in self.objects:
                if r is o:
                    continue
                (lx, ly), (hx, hy) = self.footprint(r)
                if not (lx <= x <= hx and ly <= y <= hy):
                    continue
                rz = self.position(r)[2]
                h = r.size[2]
                if r.cat["receptacle"] and rz + h * r.cat["inner_floor"] - 0.03 <= z <= rz + h - 0.01:
                    gap = abs(z - (rz + h * r.cat["inner_floor"]))
                    if best is None or gap < best[0]:
                        best, inside, on = (gap, "inside"), r.id, None
                elif r.cat["surface"] and abs(z - (rz + h * r.cat["top"])) < 0.04:
                    gap = abs(z - (rz + h * r.cat["top"]))
                    if best is None or gap < best[0]:
                        best, inside, on = (gap, "on"), None, r.id
            out[o.index] = (inside, on)
        return out

    def update_temperatures(self):
        """What is directly inside a heating appliance that is on is heated, inside a closed cooling one cooled, and
        inside a receptacle whose faucet runs cleaned; all last (the built-in world's rule)."""
        for index, (inside, _) in self.settled_supports().items():
            if inside is None:
                continue
            r = self.by_id[inside]
            if r.cat.get("heats") and r.is_on:
                self.heated.add(self.objects[index].id)
            if r.cat.get("cools") and self.is_open(r) is False:
                self.cooled.add(self.objects[index].id)
            if any(f.cat.get("cleans") and f.is_on and f.fixed_on == r.id for f in self.objects):
                self.cleaned.add(self.objects[index].id)

    def settled_supports(self):
        """`supports()` of the state after the last reset or step, computed once for the temperatures and the
        world state (an action's own placement and reach checks call `supports()` as things move)."""
        if self.support_cache is None:
            self.support_cache = self.supports()
        return self.support_cache

    def enclosed(self, o):
        supports = self.supports()
        current = o
        for _ in range(8):
            inside, on = supports.get(current.index, (None, None))
            parent = inside or on
            if parent is None:
                return False
            p = self.by_id[parent]
            if inside and self.is_open(p) is False:
                return True
            current = p
        return False

    # --- rendering ------------------------------------------------------------------------------------------

    def render(self):
        yaw, tilt = math.radians(self.yaw * 30.0), math.radians(self.tilt * 30.0)
        forward = np.array([math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), -math.sin(tilt)])
        eye = np.array([self.x, self.y, CAMERA_HEIGHT_M])
        cam = self.camera
        cam.lookat[:] = eye + forward
        cam.distance = 1.0
        cam.azimuth = self.yaw * 30.0
        cam.elevation = -self.tilt * 30.0
        r = self.renderer
        r.update(self.data, cam, self.options)
        self.rgb = r.rgb()
        r.update(self.data, cam, self.object_options)
        self.object_map = r.objects(self.geom_to_object)
        self.view_points = self.find_view_points()
        for i in self.view_points:
            self.seen.add(self.objects[i].id)

    def find_view_points(self):
        """For each object with enough pixels, the visible pixel nearest its pixels' centroid (normalised); of
        pixels equally near, the first in raster order."""
        points = {}
        # A compare and a count per object: for a scene's few dozen, a third of one np.bincount of the frame.
        for i in range(len(self.objects)):
            mask = self.object_map == i
            count = int(np.count_nonzero(mask))
            if count < MIN_VISIBLE_PIXELS:
                continue
            px, py = self.nearest_to_centroid(mask, count)
            points[i] = [
                float(round((px + 0.5) / self.width * 1000)),
                float(round((py + 0.5) / self.height * 1000)),
            ]
        return points

    def nearest_to_centroid(self, mask, count):
        """The pixel of `mask` nearest the centroid of its pixels, the first in raster order of equals.

        The centroid is the pixel coordinates' sums over the count, the sums taken per row and column (integers:
        exact, so the means are bit for bit those of numpy's mean over the pixels). When the centroid's own pixel is
        the object's, the nearest pixel is within that pixel's distance of the centroid, so only a window around
        it is searched, in raster order, with the same arithmetic as a search of every pixel; otherwise (a ring, an
        L) every pixel is."""
        cx = float(np.dot(mask.sum(axis=0), self.col_numbers)) / count
        cy = float(np.dot(mask.sum(axis=1), self.row_numbers)) / count
        x0, y0 = int(cx), int(cy)
        if mask[y0, x0]:
            reach = math.sqrt((x0 - cx) ** 2 + (y0 - cy) ** 2) + 1.0  # one pixel of margin over any rounding
            xlo, ylo = max(int(cx - reach), 0), max(int(cy - reach), 0)
            xhi, yhi = min(int(cx + reach) + 1, self.width - 1), min(int(cy + reach) + 1, self.height - 1)
            wy, wx = np.nonzero(mask[ylo:yhi + 1, xlo:xhi + 1])
            px, py = wx + xlo, wy + ylo
        else:
            pixels = np.flatnonzero(mask.ravel())
            px, py = self.pixel_xs[pixels], self.pixel_ys[pixels]
        k = int(np.argmin((px - cx) ** 2 + (py - cy) ** 2))
        return int(px[k]), int(py[k])

    def observation(self):
        visible = sorted(self.objects[i].category for i in self.view_points)
        text = "You see: " + (", ".join(visible) if visible else "nothing in particular") + "."
        if self.held is not None:
            text += f" You hold the {self.held.category}."
        return {"rgb": self.rgb, "text": text}
