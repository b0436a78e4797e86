"""Test doubles for the bridge (named as such; no simulator behind them).

- ``NullEnv``: answers every call at once with a preallocated frame; what is left of a step's time through
  praxis-python is the bridge's own cost (the benchmark uses it).
- ``ListFrameEnv``: returns frames as nested Python lists, not arrays (the bridge must convert them).
- ``RaisingEnv``: raises in ``step`` (the bridge must carry the traceback into the env error); with ``on_task``,
  only in the episode of that id (the server's tests: one play's env fails, the others' do not).
- ``SceneEnv``: reports the task's scene objects as its world state, so goals evaluate and episodes run to their
  budget.
- ``CrashingEnv``: dies natively (segfault, ``os._exit``, abort, out of memory) at one step of one episode: the
  worker processes' tests.
- ``SlowEnv``: takes its time over each step (a simulator busy when praxis is killed).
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


class SceneEnv(NullEnv):
    """NullEnv whose world state lists the task's scene objects where the scene puts them, so goals evaluate (to
    false: nothing moves) and episodes run to their budget: a stand-in world for tests of what runs around an env.
    ``tag`` is ignored: a test passes one so it can find its own worker processes by their command line."""

    def __init__(self, tag=None, **kwargs):
        super().__init__(**kwargs)

    def reset(self, task, seed):
        self.objects = {}
        for o in task["scene"].get("objects", []):
            support = o.get("support") or {}
            self.objects[o["id"]] = {
                "category": o["category"],
                "position": list(o["position"]),
                "distance_m": 1.0,
                "in_view": False,
                "on": support.get("on"),
                "inside": support.get("inside"),
            }
        return super().reset(task, seed)

    def world_state(self):
        return {"agent": None, "objects": self.objects, "seen": []}


class CrashingEnv(SceneEnv):
    """Dies at step ``at_step`` of the episode ``on_task``, the way native simulators die: ``segfault`` (a read of
    address 0 through ctypes), ``exit`` (``os._exit(7)``, no clean-up), ``memory`` (allocates until the process's
    memory limit, so Python raises MemoryError), ``abort`` (``os.abort()``), ``hang`` (never returns, as a simulator
    that stopped answering; with ``once_file``, only while that file does not exist yet, which the hang creates, so a
    rerun goes through). Every other episode runs as NullEnv."""

    def __init__(self, mode="segfault", on_task=None, at_step=3, once_file=None, **kwargs):
        super().__init__(**kwargs)
        self.mode, self.on_task, self.at_step, self.once_file = mode, on_task, at_step, once_file
        self.task, self.steps = None, 0

    def reset(self, task, seed):
        self.task, self.steps = task["id"], 0
        return super().reset(task, seed)

    def step(self, action):
        self.steps += 1
        if self.task == self.on_task and self.steps == self.at_step:
            import os
            import sys
            if self.mode == "hang" and self.once_file is not None:
                if os.path.exists(self.once_file):
                    return super().step(action)
                open(self.once_file, "w").close()
            print(f"CrashingEnv: {self.mode} at step {self.steps} of {self.task}", file=sys.stderr, flush=True)
            if self.mode == "segfault":
                import ctypes
                ctypes.string_at(0)
            elif self.mode == "exit":
                import os
                os._exit(7)
            elif self.mode == "abort":
                import os
                os.abort()
            elif self.mode == "hang":
                import time
                while True:
                    time.sleep(3600)
            elif self.mode == "memory":
                hoard = []
                while True:
                    hoard.append(bytearray(64 << 20))
        return super().step(action)


class SlowEnv(SceneEnv):
    """Sleeps ``step_secs`` in every step: a simulator still working when praxis is killed."""

    def __init__(self, step_secs=0.2, **kwargs):
        super().__init__(**kwargs)
        self.step_secs = step_secs

    def step(self, action):
        import time
        time.sleep(self.step_secs)
        return super().step(action)
