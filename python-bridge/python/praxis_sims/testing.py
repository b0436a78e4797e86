"""Test doubles for the bridge (named as such; no simulator behind them).

- ``NullEnv``: answers every call at once with a preallocated frame; what is left of a step's time through
  praxis-python is the bridge's own cost (the benchmark uses it).
- ``ListFrameEnv``: returns frames as nested Python lists, not arrays (the bridge must convert them).
- ``RaisingEnv``: raises in ``step`` (the bridge must carry the traceback into the env error); with ``on_task``,
  only in the episode of that id (the server's tests: one play's env fails, the others' do not).
"""

import numpy as np

from .protocol import info


class NullEnv:
    def __init__(self, width=640, height=480):
        self.frame = np.zeros((height, width, 3), dtype=np.uint8)
        self.frame[:, :, 0] = 200

    def reset(self, task, seed):
        return {"rgb": self.frame, "text": f"task {task['id']} seed {seed}"}

    def step(self, action):
        return {"rgb": self.frame}, info(True, None, action["name"] == "report")

    def world_state(self):
        return {"agent": None, "objects": {}, "seen": []}

    def close(self):
        pass


class ListFrameEnv(NullEnv):
    def reset(self, task, seed):
        return {"rgb": [[[1, 2, 3], [4, 5, 6]]], "text": None}


class RaisingEnv(NullEnv):
    def __init__(self, on_task=None, **kwargs):
        super().__init__(**kwargs)
        self.on_task = on_task
        self.task = None

    def reset(self, task, seed):
        self.task = task["id"]
        return super().reset(task, seed)

    def step(self, action):
        if self.on_task is None or self.task == self.on_task:
            raise RuntimeError(f"the simulator fell over on {action['name']}")
        return super().step(action)
