"""FakeEBAlfEnv, FakeEBHabEnv: fakes of EmbodiedBench's EB-ALFRED and EB-Habitat envs for tests. No simulator runs.

Written from EmbodiedBench's documented interface (constructor by subset, ``reset()`` taking the subset's episodes
in order, ``step(action_id)`` returning ``(obs, reward, done, info)`` with ``task_success``, ``task_progress``,
``env_feedback``, ``last_action_success``; ``language_skill_set`` indexed by id), so that the adapter in
``praxis_sims.embodiedbench`` is exercised the way the real envs would exercise it.

Its episodes come from the splits file given as ``splits_path`` (the real envs read their own), with two keys only
the fake reads: ``fake_plan``, the skill names that solve the episode in order (a skill that is not the next one of
the plan fails, and changes nothing), and ``fake_crash_at_step``, a step number at which ``step`` raises, as a
crashed simulator would. ``fake_instances`` adds EB-ALFRED's per-episode part of the list (``find a Cabinet_2``,
with open and close). Every call is appended to ``log_path`` as a JSON line.
"""

import json

import numpy as np

GLOBAL_SKILLS = [
    "find a Apple", "find a Fridge", "find a Cabinet", "find a Microwave", "find a Knife",
    "pick up the Apple", "pick up the Knife", "put down the object in hand", "drop the object in hand",
    "open the Fridge", "close the Fridge", "open the Cabinet", "close the Cabinet",
    "turn on the Microwave", "turn off the Microwave", "slice the Apple",
]
MAX_STEPS, MAX_INVALID = 30, 10


class _FakeEBEnv:
    def __init__(self, eval_set="base", exp_name="", down_sample_ratio=1.0, resolution=500, splits_path=None,
                 log_path=None, **kwargs):
        with open(splits_path, encoding="utf-8") as f:
            self.dataset = json.load(f)[eval_set]
        self.eval_set = eval_set
        self.resolution = resolution
        self.log_path = log_path
        self.number_of_episodes = len(self.dataset)
        self._current_episode_num = 0
        self.language_skill_set = list(GLOBAL_SKILLS)
        self.episode = None
        self.log({"init": eval_set, "resolution": resolution, **{k: v for k, v in kwargs.items()
                                                               if isinstance(v, (int, float, str, list))}})

    def log(self, entry):
        if self.log_path:
            with open(self.log_path, "a", encoding="utf-8") as f:
                f.write(json.dumps(entry, sort_keys=True) + "\n")

    def frame(self):
        shade = (self.steps * 40 + self._current_episode_num * 7) % 256
        return np.full((self.resolution, self.resolution, 3), shade, dtype=np.uint8)

    def reset(self):
        assert self._current_episode_num < self.number_of_episodes
        self.episode = self.dataset[self._current_episode_num]
        self.log({"reset": self.eval_set, "index": self._current_episode_num})
        self._current_episode_num += 1
        self.language_skill_set = list(GLOBAL_SKILLS)
        for name in self.episode.get("fake_instances", []):
            self.language_skill_set += [f"find a {name}", f"open the {name}", f"close the {name}"]
        self.steps, self.invalid, self.done_steps = 0, 0, 0
        return {"head_rgb": self.frame()}

    def step(self, action, reasoning=""):
        assert isinstance(action, int), "EmbodiedBench's step takes an action id"
        self.steps += 1
        name = self.language_skill_set[action]
        self.log({"step": action, "name": name})
        if self.episode.get("fake_crash_at_step") == self.steps:
            raise RuntimeError(f"the fake simulator crashed at step {self.steps} (scripted)")
        plan = self.episode.get("fake_plan", [])
        ok = self.done_steps < len(plan) and plan[self.done_steps] == name
        if ok:
            self.done_steps += 1
            feedback = "Last action executed successfully."
        else:
            self.invalid += 1
            feedback = f"Last action is invalid. Robot cannot {name} now."
        success = self.done_steps == len(plan) and len(plan) > 0
        done = success or self.steps >= MAX_STEPS or self.invalid >= MAX_INVALID
        info = {
            "task_success": float(success),
            "task_progress": self.done_steps / max(len(plan), 1),
            "env_feedback": feedback,
            "last_action_success": float(ok),
            "env_step": self.steps,
            "instruction": self.episode.get("instruction", ""),
            "action_id": action,
            "action_description": name,
            "reasoning": reasoning,
        }
        return {"head_rgb": self.frame()}, 0.0, done, info

    def close(self):
        self.log({"close": self.eval_set})


class FakeEBAlfEnv(_FakeEBEnv):
    """EBAlfEnv's shape: ``selected_indexes`` narrows the subset, ``_current_episode_num`` is the next episode."""

    def __init__(self, eval_set="base", exp_name="", down_sample_ratio=1.0, selected_indexes=(), detection_box=False,
                 resolution=500, **kwargs):
        super().__init__(eval_set, exp_name, down_sample_ratio, resolution, **kwargs)
        if selected_indexes:
            self.dataset = [self.dataset[i] for i in selected_indexes]
            self.number_of_episodes = len(self.dataset)


class _FakeHabitatGym:
    """The gym env inside EBHabEnv, which walks its dataset forward one reset at a time."""

    def __init__(self, outer):
        self.outer = outer

    def reset(self, return_info=False):
        self.outer.log({"skip": self.outer.eval_set})


class FakeEBHabEnv(_FakeEBEnv):
    """EBHabEnv's shape: ``start_epi_index`` walks forward at construction; ``env.reset`` skips an episode."""

    def __init__(self, eval_set="train", exp_name="", down_sample_ratio=1.0, start_epi_index=0, resolution=500,
                 recording=False, **kwargs):
        super().__init__(eval_set, exp_name, down_sample_ratio, resolution, **kwargs)
        self.env = _FakeHabitatGym(self)
        while start_epi_index >= 1 and self._current_episode_num < start_epi_index:
            self.env.reset(return_info=False)
            self._current_episode_num += 1

    def seed(self, seed=None):
        self.log({"seed": seed})
