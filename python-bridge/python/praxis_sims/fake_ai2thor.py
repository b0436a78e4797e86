"""FakeController: a fake AI2-THOR controller for tests. It runs no simulator.

It records every ``reset`` and ``step`` call (appending one JSON line per call to ``log_path`` when given) and
returns events shaped like AI2-THOR's: a ``frame`` (H x W x 3 uint8, a flat colour that changes with each call
since the reset), and ``metadata`` with ``lastActionSuccess``, ``errorMessage``, ``agent`` and ``objects``. Actions named in ``fail``
fail with an error message, as AI2-THOR's do. Opening, closing, toggling and picking change the scripted objects,
so the adapter's world-state mapping is exercised too.
"""

import json

import numpy as np


class FakeEvent:
    def __init__(self, frame, metadata):
        self.frame = frame
        self.metadata = metadata
        self.instance_masks = {}


class FakeController:
    def __init__(self, width=640, height=480, log_path=None, fail=(), **kwargs):
        self.width, self.height = width, height
        self.log_path = log_path
        self.fail = set(fail)
        self.init_args = {"width": width, "height": height, **kwargs}
        self.calls = []
        # The frame's shade follows the calls since the last reset: a reset renders its scene afresh, as Unity does.
        self.since_reset = 0
        self.objects = {}
        self.agent = {}
        self.log({"init": self.init_args})

    def log(self, entry):
        self.calls.append(entry)
        if self.log_path:
            with open(self.log_path, "a", encoding="utf-8") as f:
                f.write(json.dumps(entry, sort_keys=True) + "\n")

    def reset(self, scene, **kwargs):
        self.log({"reset": scene, **kwargs})
        self.since_reset = 0
        self.agent = {"position": {"x": 1.0, "y": 0.9, "z": 2.0}, "rotation": {"x": 0, "y": 0.0, "z": 0}, "cameraHorizon": 0.0}
        self.objects = {
            "Fridge|1": {"objectId": "Fridge|1", "objectType": "Fridge", "position": {"x": 2.0, "y": 0.0, "z": 3.0},
                         "openable": True, "isOpen": False, "toggleable": False, "isToggled": False, "visible": True,
                         "distance": 1.2, "parentReceptacles": None, "isPickedUp": False},
            "Apple|2": {"objectId": "Apple|2", "objectType": "Apple", "position": {"x": 2.0, "y": 0.5, "z": 3.0},
                        "openable": False, "isOpen": False, "toggleable": False, "isToggled": False, "visible": False,
                        "distance": 1.3, "parentReceptacles": ["Fridge|1"], "isPickedUp": False},
            "Lamp|3": {"objectId": "Lamp|3", "objectType": "DeskLamp", "position": {"x": 0.0, "y": 0.8, "z": 1.0},
                       "openable": False, "isOpen": False, "toggleable": True, "isToggled": False, "visible": True,
                       "distance": 1.4, "parentReceptacles": None, "isPickedUp": False},
        }
        return self.event(True, "")

    def step(self, action, **kwargs):
        self.log({"action": action, **kwargs})
        self.since_reset += 1
        if action in self.fail:
            return self.event(False, f"{action} failed (scripted)")
        if action == "OpenObject":
            self.objects["Fridge|1"]["isOpen"] = True
            self.objects["Apple|2"]["visible"] = True
        elif action == "CloseObject":
            self.objects["Fridge|1"]["isOpen"] = False
        elif action in ("ToggleObjectOn", "ToggleObjectOff"):
            self.objects["Lamp|3"]["isToggled"] = action == "ToggleObjectOn"
        elif action == "PickupObject":
            self.objects["Apple|2"]["isPickedUp"] = True
            self.objects["Apple|2"]["parentReceptacles"] = None
        elif action in ("RotateLeft", "RotateRight"):
            sign = -1 if action == "RotateLeft" else 1
            self.agent["rotation"]["y"] = (self.agent["rotation"]["y"] + sign * kwargs.get("degrees", 90)) % 360
        return self.event(True, "")

    def event(self, ok, error):
        shade = (self.since_reset * 37 + 11) % 256
        frame = np.full((self.height, self.width, 3), shade, dtype=np.uint8)
        metadata = {
            "lastActionSuccess": ok,
            "errorMessage": error,
            "agent": json.loads(json.dumps(self.agent)),
            "objects": [json.loads(json.dumps(o)) for o in self.objects.values()],
        }
        return FakeEvent(frame, metadata)

    def stop(self):
        self.log({"stop": True})
