"""Builds an MJCF model from a praxis house scene (the same scene JSON the built-in world renders).

Rooms become floor slabs, walls become boxes, fixtures become static bodies shaped by what they do (solid
furniture; tables with legs; sofas with a seat and a back; open-top sinks and bowls; cabinets, fridges, ovens and
microwaves as hollow carcasses with a hinged door on a position actuator; drawers with a front on a slide joint),
small items become free bodies, powered devices get an indicator geom whose colour shows the state, and every
object carries a label textured with its category name. The agent is a mocap body with an invisible cylinder
that collides with walls and floor-standing fixtures only.

Collision bits: walls and floor-standing fixtures have conaffinity 2 so the agent (contype 2, conaffinity 0)
touches them; items and supports use bit 1 among themselves; doors use bit 4 alone, so an opening door never
jams on a neighbour (it is driven by its actuator, not pushed).
"""

import math
from dataclasses import dataclass, field
from typing import Optional

AGENT_RADIUS_M = 0.17  # a hair under the built-in world's 0.18 m: never stricter than the plans made for it
WALL_HALF_THICKNESS_M = 0.05
WALL_HEIGHT_M = 2.6
PANEL_M = 0.03
HIDDEN_GROUP = 3  # geoms in this group are not rendered (the agent's body, a held item)
# Floor and ceiling slabs: drawn in the frame, left out of the segmentation pass, since a slab cannot come between
# the camera (above the floor, below the ceiling) and an object (the same): they only cost fill.
SLAB_GROUP = 1
DOOR_OPEN_RAD = 1.9
FACING_ANGLE = {"north": 0.0, "east": -math.pi / 2, "south": math.pi, "west": math.pi / 2}


@dataclass
class ObjectInfo:
    """What the env needs to know about one object's parts in the compiled model."""

    index: int
    id: str
    category: str
    cat: dict
    size: list  # world-axis extents [x, y, z]
    local: list  # local extents [width, depth, height] (front is local +y)
    body: str
    geoms: list = field(default_factory=list)
    joint: Optional[str] = None  # the door's hinge or the drawer front's slide
    joint_open: float = 0.0  # the joint value when fully open
    actuator: Optional[str] = None
    indicator: list = field(default_factory=list)  # geoms that light up when on
    free: bool = False  # a free body (items)


def rgba(rgb, alpha=1.0):
    return f"{rgb[0] / 255:.4f} {rgb[1] / 255:.4f} {rgb[2] / 255:.4f} {alpha}"


def fmt(*values):
    return " ".join(f"{v:.6g}" for v in values)


class Builder:
    def __init__(self, catalogue, colours, label_files):
        self.catalogue = {c["name"]: c for c in catalogue}
        self.colours = colours
        self.label_files = label_files
        self.assets = []
        self.actuators = []
        self.objects = []

    def geom(self, name, centre, half, colour, contype, conaffinity, group=0, material=None, mass=None):
        extra = f' material="{material}"' if material else ""
        if mass is not None:
            extra += f' mass="{mass:.4g}"'
        return (
            f'<geom name="{name}" type="box" pos="{fmt(*centre)}" size="{fmt(*half)}" rgba="{colour}" '
            f'contype="{contype}" conaffinity="{conaffinity}" group="{group}" friction="1 0.02 0.002"{extra}/>'
        )

    def build(self, scene):
        parts = []
        for i, room in enumerate(scene["rooms"]):
            (x0, y0), (x1, y1) = room["min"], room["max"]
            parts.append(
                self.geom(f"floor{i}", [(x0 + x1) / 2, (y0 + y1) / 2, -0.05], [(x1 - x0) / 2, (y1 - y0) / 2, 0.05],
                          rgba(room["floor"]), 1, 1, group=SLAB_GROUP)
            )
            # A ceiling, so the view above the walls is not a black void (no collisions: nothing reaches it).
            parts.append(
                self.geom(f"ceiling{i}", [(x0 + x1) / 2, (y0 + y1) / 2, WALL_HEIGHT_M + 0.02],
                          [(x1 - x0) / 2, (y1 - y0) / 2, 0.02], "0.93 0.93 0.91 1", 0, 0, group=SLAB_GROUP)
            )
        for i, wall in enumerate(scene["walls"]):
            (ax, ay), (bx, by) = wall["a"], wall["b"]
            length = math.hypot(bx - ax, by - ay)
            angle = math.atan2(by - ay, bx - ax)
            parts.append(
                f'<geom name="wall{i}" type="box" pos="{fmt((ax + bx) / 2, (ay + by) / 2, WALL_HEIGHT_M / 2)}" '
                f'euler="0 0 {angle:.6g}" size="{fmt(length / 2 + WALL_HALF_THICKNESS_M, WALL_HALF_THICKNESS_M, WALL_HEIGHT_M / 2)}" '
                f'rgba="{rgba(wall["colour"])}" contype="1" conaffinity="3"/>'
            )
        for i, o in enumerate(scene["objects"]):
            parts.append(self.object(i, o))
        for category, path in sorted(self.label_files.items()):
            self.assets.append(f'<texture name="label_{category}" type="2d" file="{path}"/>')
            self.assets.append(f'<material name="label_{category}" texture="label_{category}"/>')
        agent = scene["agent"]
        parts.append(
            f'<body name="agent" mocap="true" pos="{fmt(agent["x"], agent["y"], 0)}">'
            f'<geom name="agent_body" type="cylinder" size="{fmt(AGENT_RADIUS_M, 0.8)}" pos="0 0 0.9" '
            f'contype="2" conaffinity="0" group="{HIDDEN_GROUP}" rgba="1 1 1 0"/></body>'
        )
        return f"""<mujoco model="praxis-house">
  <compiler angle="radian"/>
  <option timestep="0.004" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480" fovy="73.7398"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <map znear="0.02" zfar="60"/>
  </visual>
  <asset>{''.join(self.assets)}</asset>
  <worldbody>
    <light directional="true" dir="0.3 0.2 -1" diffuse="0.35 0.35 0.35" castshadow="false"/>
    {''.join(parts)}
  </worldbody>
  <actuator>{''.join(self.actuators)}</actuator>
</mujoco>"""

    def object(self, index, o):
        cat = self.catalogue[o["category"]]
        w, d, h = o["size"]
        facing = o.get("facing", "south")
        local = [w, d, h] if facing in ("north", "south") else [d, w, h]
        colour = rgba(self.colours.get(o["colour"], [128, 128, 128]))
        name = f"o{index}"
        info = ObjectInfo(index, o["id"], o["category"], cat, [w, d, h], local, name)
        self.objects.append(info)
        x, y, z = o["position"]
        angle = FACING_ANGLE.get(facing, 0.0)
        is_item = cat["kind"] == "item"
        blocks = not is_item and o.get("support") is None
        aff = 3 if blocks else 1
        lw, ld, lh = local
        geoms = []

        def add(part, centre, half, col=colour, contype=1, conaffinity=aff, mass=None):
            gname = f"{name}_{part}"
            info.geoms.append(gname)
            geoms.append(self.geom(gname, centre, half, col, contype, conaffinity, mass=mass))

        # The category's name on the front: on the door or drawer front for openables, so it moves with it.
        label = ""
        if o["category"] in self.label_files:
            lwid = min(0.9 * lw, 0.6)
            lhei = min(0.3 * lh, lwid / 4, 0.15)
            lz = max(lhei / 2, lh * (0.9 if cat["openable"] else 0.6) - lhei / 2)
            gname = f"{name}_label"
            info.geoms.append(gname)
            if cat["openable"]:
                centre = [0 if o["category"] == "drawer" else lw / 2, PANEL_M / 2 + 0.003, lz]
            else:
                centre = [0, ld / 2 + 0.003, lz]
            label = self.geom(gname, centre, [lwid / 2, 0.002, lhei / 2], "1 1 1 1", 0, 0, material=f"label_{o['category']}")
            if not cat["openable"]:
                geoms.append(label)
                label = ""
        children = ""
        if cat["openable"]:
            floor = max(lh * cat["inner_floor"], 0.01)
            t = PANEL_M
            add("base", [0, 0, floor / 2], [lw / 2, ld / 2, floor / 2])
            add("top", [0, 0, lh - t / 2], [lw / 2, ld / 2, t / 2])
            add("back", [0, -ld / 2 + t / 2, (floor + lh) / 2], [lw / 2, t / 2, (lh - floor) / 2])
            add("left", [-lw / 2 + t / 2, 0, (floor + lh) / 2], [t / 2, ld / 2, (lh - floor) / 2])
            add("right", [lw / 2 - t / 2, 0, (floor + lh) / 2], [t / 2, ld / 2, (lh - floor) / 2])
            joint = f"{name}_door_joint"
            info.joint, info.actuator = joint, f"{name}_door_motor"
            door_geom = f"{name}_door"
            info.geoms.append(door_geom)
            door_colour = rgba([min(255, c + 25) for c in self.colours.get(o["colour"], [128, 128, 128])])
            dark = "0.08 0.08 0.08 1"

            def cue(part, centre, half, col=dark):
                # What tells a drawer from a cabinet by sight (as the built-in world draws them): out of the physics.
                gname = f"{name}_{part}"
                info.geoms.append(gname)
                return self.geom(gname, centre, half, col, 0, 0, mass=0.001)

            if o["category"] == "drawer":
                info.joint_open = 0.6 * ld
                face = t / 2 + 0.01
                children = (
                    f'<body name="{name}_front" pos="0 {fmt(ld / 2 + t / 2)} 0">'
                    f'<joint name="{joint}" type="slide" axis="0 1 0" range="0 {fmt(info.joint_open)}" damping="40"/>'
                    + self.geom(door_geom, [0, 0, (floor + lh) / 2], [lw / 2, t / 2, (lh - floor) / 2], door_colour, 4, 4, mass=2.0)
                    + cue("split", [0, t / 2 + 0.002, lh * 0.5], [lw / 2, 0.003, lh * 0.02])
                    + cue("bar_top", [0, face, lh * 0.74], [lw * 0.2, 0.01, lh * 0.04])
                    + cue("bar_low", [0, face, lh * 0.26], [lw * 0.2, 0.01, lh * 0.04])
                    + label
                    + "</body>"
                )
                self.actuators.append(
                    f'<position name="{info.actuator}" joint="{joint}" kp="400" ctrlrange="0 {fmt(info.joint_open)}"/>'
                )
            else:
                info.joint_open = DOOR_OPEN_RAD
                children = (
                    f'<body name="{name}_door_body" pos="{fmt(-lw / 2, ld / 2 + t / 2, 0)}">'
                    f'<joint name="{joint}" type="hinge" axis="0 0 1" range="0 {DOOR_OPEN_RAD}" damping="3"/>'
                    + self.geom(door_geom, [lw / 2, 0, (floor + lh) / 2], [lw / 2, t / 2, (lh - floor) / 2], door_colour, 4, 4, mass=2.0)
                    + cue("handle", [lw * 0.89, t / 2 + 0.01, lh * 0.55], [lw * 0.03, 0.01, lh * 0.2])
                    + label
                    + "</body>"
                )
                self.actuators.append(
                    f'<position name="{info.actuator}" joint="{joint}" kp="30" ctrlrange="0 {DOOR_OPEN_RAD}"/>'
                )
        elif cat["receptacle"]:  # open-top: sink, bowl
            floor = max(lh * cat["inner_floor"], 0.01)
            t = min(PANEL_M, lw / 6)
            add("base", [0, 0, floor / 2], [lw / 2, ld / 2, floor / 2], mass=0.3 if is_item else None)
            for part, c, half in [
                ("back", [0, -ld / 2 + t / 2, (floor + lh) / 2], [lw / 2, t / 2, (lh - floor) / 2]),
                ("front", [0, ld / 2 - t / 2, (floor + lh) / 2], [lw / 2, t / 2, (lh - floor) / 2]),
                ("left", [-lw / 2 + t / 2, 0, (floor + lh) / 2], [t / 2, ld / 2, (lh - floor) / 2]),
                ("right", [lw / 2 - t / 2, 0, (floor + lh) / 2], [t / 2, ld / 2, (lh - floor) / 2]),
            ]:
                add(part, c, half, mass=0.05 if is_item else None)
        elif o["category"] == "table":
            add("top", [0, 0, lh - 0.02], [lw / 2, ld / 2, 0.02])
            for k, (sx, sy) in enumerate([(-1, -1), (-1, 1), (1, -1), (1, 1)]):
                add(f"leg{k}", [sx * (lw / 2 - 0.04), sy * (ld / 2 - 0.04), (lh - 0.04) / 2], [0.03, 0.03, (lh - 0.04) / 2])
        elif cat["surface"] and cat["top"] < 0.99:  # a sofa: seat and back
            seat = lh * cat["top"]
            add("seat", [0, 0.1 * ld, seat / 2], [lw / 2, 0.4 * ld, seat / 2])
            add("back", [0, -0.4 * ld, lh / 2], [lw / 2, 0.1 * ld, lh / 2])
        else:
            add("body", [0, 0, lh / 2], [lw / 2, ld / 2, lh / 2], mass=0.3 if is_item else None)
            if o["category"] == "kettle":
                # A handle at one side and a spout at the other, as the built-in world draws a kettle: told from a
                # toaster by sight. Out of the physics, and all but massless.
                shade = rgba([int(c * 0.8) for c in self.colours.get(o["colour"], [128, 128, 128])])
                add("handle", [lw * 0.62, 0, lh * 0.575], [lw * 0.12, ld * 0.15, lh * 0.275], shade, 0, 0, mass=0.001)
                add("spout", [-lw * 0.65, 0, lh * 0.625], [lw * 0.15, ld * 0.1, lh * 0.075], shade, 0, 0, mass=0.001)
            elif o["category"] == "toaster":
                # Its two slots on top, and a coffee machine's cup recess below: each told from the other by sight.
                for k, v in enumerate((-0.15, 0.15)):
                    add(f"slot{k}", [0, v * ld, lh + 0.002], [lw * 0.3, ld * 0.05, 0.003], "0.08 0.08 0.08 1", 0, 0, mass=0.001)
            elif o["category"] == "coffee_machine":
                add("recess", [0, ld / 2 + 0.003, lh * 0.315], [lw * 0.25, 0.004, lh * 0.235], "0.08 0.08 0.08 1", 0, 0, mass=0.001)

        if cat["toggleable"]:
            off = "0.12 0.12 0.12 1"
            if o["category"] == "television":
                part, centre, half = "screen", [0, ld / 2 + 0.004, lh * 0.55], [lw * 0.45, 0.004, lh * 0.4]
            elif o["category"] == "lamp":
                part, centre, half = "shade", [0, 0, lh * 0.85], [lw * 0.42, ld * 0.42, lh * 0.12]
            else:
                part, centre, half = "power", [lw * 0.35, ld / 2 + 0.004, lh * 0.8], [min(0.04, lw * 0.1), 0.004, min(0.03, lh * 0.1)]
            gname = f"{name}_{part}"
            info.geoms.append(gname)
            info.indicator.append(gname)
            # The indicator overlaps the body's face by a few mm: contype 0 keeps it out of the physics.
            geoms.append(self.geom(gname, centre, half, off, 0, 0))
        if is_item:
            info.free = True
            return (
                f'<body name="{name}" pos="{fmt(x, y, z + 0.001)}" euler="0 0 {angle:.6g}"><freejoint name="{name}_free"/>'
                + "".join(geoms) + "</body>"
            )
        return f'<body name="{name}" pos="{fmt(x, y, z)}" euler="0 0 {angle:.6g}">' + "".join(geoms) + children + "</body>"


def build_mjcf(scene, catalogue, colours, label_files):
    """Returns the MJCF text and the per-object part tables, in scene order."""
    builder = Builder(catalogue, colours, label_files)
    xml = builder.build(scene)
    return xml, builder.objects
