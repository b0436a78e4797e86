"""The protocol every praxis Python env follows (see python-bridge/README.md for the whole contract).

A class with::

    reset(task: dict, seed: int) -> obs
    step(action: dict) -> (obs, info)
    world_state() -> dict
    close() -> None

``obs`` is ``{"rgb": numpy uint8 array (H, W, 3), "text": str | None}``; ``info`` is
``{"valid": bool, "reason": str | None, "done": bool}``, and may say ``"target": str | None``, the object id an
``interact_pixel`` resolved to (``ground`` selects it without touching it, in reach or not). ``task`` is ``{"id", "instruction", "scene"}``; raise
``ValueError`` from ``reset`` when the task does not fit the backend (praxis reports it as an invalid task).
``action`` is one of::

    {"name": "navigate", "direction": "forward|backward|left|right|turn_left|turn_right|look_up|look_down",
     "steps": int}
    {"name": "interact_pixel", "verb": "pick|place|open|close|activate|deactivate|slice|ground", "x": float, "y": float}
    {"name": "report", "status": "success|failure", "answer": str (optional)}
    {"name": "drop"}  (let go of what is held: it falls at the agent's feet; a skill's action, not a model's)

with ``x``, ``y`` in 0..1000 image coordinates (0, 0 is the top-left corner). ``world_state()`` returns the facts
the goal predicates read::

    {"agent": {"x", "y", "yaw_deg", "tilt_deg"} | None, "held": str | None, "seen": [object ids],
     "objects": {id: {"category", "position": [x, y, z], "is_on", "is_open", "inside", "on", "distance_m",
                      "in_view", "view_point": [x, y] | None}}}

in metres (x east, y north, z up), plain Python numbers (not numpy scalars).

An env that runs skills itself (EmbodiedBench's, through ``praxis_sims.embodiedbench``) also has a class attribute
``runs_skills = True`` and a method ``skill_names() -> list[str]`` (the episode's numbered list, read after every
reset); it takes ``{"name": "skill", "id": int}`` actions, may add ``"feedback": str`` to ``info`` (the skill's
outcome in its own words, shown to the model as it is), and reports its own verdict as ``world_state()["task"] =
{"success": bool, "progress": float}``, which a ``"task_success"`` goal reads.
"""

from typing import Any, Optional, Protocol


class PraxisEnv(Protocol):
    """What praxis calls. All calls come from one thread, the env's own, for the env's whole life."""

    def reset(self, task: dict, seed: int) -> dict: ...

    def step(self, action: dict) -> tuple[dict, dict]: ...

    def world_state(self) -> dict: ...

    def close(self) -> None: ...


def info(valid: bool = True, reason: Optional[str] = None, done: bool = False) -> dict[str, Any]:
    """The ``info`` dict ``step`` returns."""
    return {"valid": valid, "reason": reason, "done": done}
