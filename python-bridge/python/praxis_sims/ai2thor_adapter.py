"""Ai2ThorEnv: praxis's action language on AI2-THOR's ``Controller.step``.

Real AI2-THOR needs your own install (``pip install ai2thor``) and its Unity build, which it downloads on first
use and which needs a display or a GPU-backed X server; praxis does not ship or fetch it. In CI this adapter runs
against ``praxis_sims.fake_ai2thor.FakeController``, which records the calls and returns scripted events.

Mapping (praxis -> AI2-THOR):

- ``navigate(forward|backward|left|right, n)`` -> ``MoveAhead|MoveBack|MoveLeft|MoveRight`` with
  ``moveMagnitude = n * 0.25``
- ``navigate(turn_left|turn_right, n)`` -> ``RotateLeft|RotateRight`` with ``degrees = n * 30``
- ``navigate(look_up|look_down, n)`` -> ``LookUp|LookDown`` with ``degrees = n * 30``
- ``interact_pixel(verb, x, y)`` -> ``PickupObject|PutObject|OpenObject|CloseObject|ToggleObjectOn|
  ToggleObjectOff`` with screen ``x = x / 1000``, ``y = y / 1000`` (AI2-THOR's [0, 1] screen coordinates)
- ``report(...)`` -> no call; the episode ends

Frames come from ``event.frame``, validity from ``event.metadata["lastActionSuccess"]`` and ``errorMessage``, and
the world state from ``event.metadata["objects"]`` and ``["agent"]`` (AI2-THOR's y is up: praxis x = THOR x,
praxis y = THOR z; heading converts from THOR's clockwise-from-north rotation).

A task's ``scene`` for this backend is ``{"thor_scene": "FloorPlan1", "init": {...optional Controller.reset
arguments}}``.
"""

import importlib
import math

from .protocol import info

MOVES = {"forward": "MoveAhead", "backward": "MoveBack", "left": "MoveLeft", "right": "MoveRight"}
TURNS = {"turn_left": "RotateLeft", "turn_right": "RotateRight", "look_up": "LookUp", "look_down": "LookDown"}
VERBS = {
    "pick": "PickupObject",
    "place": "PutObject",
    "open": "OpenObject",
    "close": "CloseObject",
    "activate": "ToggleObjectOn",
    "deactivate": "ToggleObjectOff",
}
MOVE_STEP_M = 0.25
TURN_STEP_DEG = 30.0


def load(path):
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


class Ai2ThorEnv:
    """The praxis env protocol over an AI2-THOR controller (``controller`` names its class, ``module:Class``)."""

    def __init__(self, controller="ai2thor.controller:Controller", width=640, height=480, controller_args=None):
        args = {"width": width, "height": height, "renderInstanceSegmentation": True, "gridSize": MOVE_STEP_M}
        args.update(controller_args or {})
        try:
            cls = load(controller)
        except ImportError as e:
            raise ImportError(
                f"{e}: real AI2-THOR needs your own install (pip install ai2thor, plus its Unity build); "
                "praxis tests use praxis_sims.fake_ai2thor:FakeController"
            ) from e
        self.controller = cls(**args)
        self.event = None
        self.seen = set()

    def reset(self, task, seed):
        scene = task.get("scene") or {}
        name = scene.get("thor_scene")
        if not name:
            raise ValueError("the task's scene has no \"thor_scene\" (an AI2-THOR scene name such as FloorPlan1)")
        self.event = self.controller.reset(scene=name, **scene.get("init", {}))
        self.seen = set()
        self.note_seen()
        return self.observation()

    def step(self, action):
        name = action.get("name")
        if name == "report":
            return self.observation(), info(True, None, True)
        if name == "navigate":
            direction, steps = action.get("direction"), int(action.get("steps", 1))
            if direction in MOVES:
                call = {"action": MOVES[direction], "moveMagnitude": steps * MOVE_STEP_M}
            elif direction in TURNS:
                call = {"action": TURNS[direction], "degrees": steps * TURN_STEP_DEG}
            else:
                return self.observation(), info(False, f"unknown direction {direction!r}")
        elif name == "interact_pixel":
            verb = action.get("verb")
            if verb not in VERBS:
                return self.observation(), info(False, f"unknown verb {verb!r}")
            x, y = action.get("x"), action.get("y")
            # A NaN or infinite pixel crosses as null: refused like one off the image, never sent to Unity.
            if not all(isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= 1000 for v in (x, y)):
                return self.observation(), info(False, f"pixel ({x}, {y}) is not on the image (0-1000)")
            call = {"action": VERBS[verb], "x": float(x) / 1000.0, "y": float(y) / 1000.0}
        elif name == "drop":
            call = {"action": "DropHandObject"}
        else:
            return self.observation(), info(False, f"unknown action {name!r}")
        self.event = self.controller.step(**call)
        meta = self.event.metadata
        ok = bool(meta.get("lastActionSuccess", False))
        self.note_seen()
        return self.observation(), info(ok, None if ok else (meta.get("errorMessage") or "the action failed"))

    def world_state(self):
        meta = self.event.metadata
        agent = meta.get("agent", {})
        pos, rot = agent.get("position", {}), agent.get("rotation", {})
        held = next((o["objectId"] for o in meta.get("objects", []) if o.get("isPickedUp")), None)
        masks = getattr(self.event, "instance_masks", None) or {}
        objects = {}
        by_id = {o["objectId"]: o for o in meta.get("objects", [])}
        for oid in sorted(by_id):
            o = by_id[oid]
            p = o.get("position", {})
            parents = o.get("parentReceptacles") or []
            parent = by_id.get(parents[0]) if parents else None
            inside = parent["objectId"] if parent is not None and parent.get("openable") else None
            on = parent["objectId"] if parent is not None and not parent.get("openable") else None
            objects[oid] = {
                "category": o.get("objectType", "").lower(),
                "position": [float(p.get("x", 0.0)), float(p.get("z", 0.0)), float(p.get("y", 0.0))],
                "is_on": bool(o["isToggled"]) if o.get("toggleable") else None,
                "is_open": bool(o["isOpen"]) if o.get("openable") else None,
                "inside": inside,
                "on": on,
                "distance_m": float(o.get("distance", 0.0)),
                "in_view": bool(o.get("visible", False)),
                "view_point": self.view_point(masks.get(oid)),
            }
        return {
            "agent": {
                "x": float(pos.get("x", 0.0)),
                "y": float(pos.get("z", 0.0)),
                "yaw_deg": (90.0 - float(rot.get("y", 0.0))) % 360.0,
                "tilt_deg": float(agent.get("cameraHorizon", 0.0)),
            },
            "held": held,
            "objects": objects,
            "seen": sorted(self.seen),
        }

    def close(self):
        stop = getattr(self.controller, "stop", None)
        if stop is not None:
            stop()

    def observation(self):
        return {"rgb": self.event.frame, "text": None}

    def note_seen(self):
        for o in self.event.metadata.get("objects", []):
            if o.get("visible"):
                self.seen.add(o["objectId"])

    def view_point(self, mask):
        """A pixel of the object's instance mask nearest its centroid, normalised to 0..1000."""
        if mask is None:
            return None
        import numpy as np

        ys, xs = np.nonzero(mask)
        if len(xs) == 0:
            return None
        k = int(np.argmin((xs - xs.mean()) ** 2 + (ys - ys.mean()) ** 2))
        h, w = mask.shape
        return [float(round((xs[k] + 0.5) / w * 1000)), float(round((ys[k] + 0.5) / h * 1000))]
