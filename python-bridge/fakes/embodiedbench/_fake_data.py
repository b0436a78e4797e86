"""Where the fake envs find their episodes, and where they log each call.

``$FAKE_EMBODIEDBENCH_DATA/eb_alfred/splits.json`` has the real ``data/splits/splits.json``'s shape (subset ->
entries ``{task, repeat_idx, instruction}``); ``$FAKE_EMBODIEDBENCH_DATA/eb_habitat/{subset}.json`` stands in for
the real ``datasets/{subset}.pickle``: a list of ``{episode_id, scene_id, instruction}`` in the dataset file's
order. Entries of both may carry keys only the fake reads:

- ``fake_plan``: the skill names that solve the episode, in order (any other skill fails and changes nothing);
- ``fake_crash_at_step``: the step at which ``step`` raises, as a crashed simulator would;
- ``fake_instances`` (EB-ALFRED): receptacle instances whose skills the reset appends (``find a Cabinet_2``, with
  open and close).

Every call is appended to ``calls.jsonl`` in the same folder, one JSON object per line.
"""

import json
import os


def folder():
    path = os.environ.get("FAKE_EMBODIEDBENCH_DATA")
    if not path:
        raise RuntimeError("the fake embodiedbench package needs FAKE_EMBODIEDBENCH_DATA (a folder of its episodes)")
    return path


def load(*parts):
    with open(os.path.join(folder(), *parts), encoding="utf-8") as f:
        return json.load(f)


def log(entry):
    with open(os.path.join(folder(), "calls.jsonl"), "a", encoding="utf-8") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")


class FakePlan:
    """An episode's scripted solution: the next skill of ``fake_plan`` works, any other fails."""

    def __init__(self, entry):
        self.entry = entry
        self.plan = list(entry.get("fake_plan", []))
        self.done = 0

    def try_skill(self, name, step):
        if self.entry.get("fake_crash_at_step") == step:
            raise RuntimeError(f"the fake simulator crashed at step {step} (scripted)")
        ok = self.done < len(self.plan) and self.plan[self.done] == name
        if ok:
            self.done += 1
        return ok

    def success(self):
        return bool(self.plan) and self.done == len(self.plan)

    def fraction(self):
        return self.done / max(len(self.plan), 1)
