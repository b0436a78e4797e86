"""FAKE EBAlfEnv (EmbodiedBench's EB-ALFRED env), written from ``embodiedbench/envs/eb_alfred/EBAlfEnv.py`` at
b247936. Kept from the real one: the constructor's signature; the subset names (``spatial``, not EB-Habitat's
``spatial_relationship``); down-sampling and ``selected_indexes``; ``_current_episode_num`` as the next entry's
position, asserted ``<`` the count at reset; the instruction in ``episode_language_instruction``; the global skill
list followed by the scene's extra instances after each reset; step by id (or by name); the 30-step and
10-invalid caps and ending on success; progress as the goal conditions met now (not latched); feedback that starts
"Last action executed successfully." or "Last action is invalid."; ``seed`` re-randomising the scene. No AI2-THOR.
"""

import time

import numpy as np

from embodiedbench._fake_data import FakePlan, load, log

ValidEvalSets = ["base", "common_sense", "complex_instruction", "spatial", "visual_appearance", "long_horizon"]

# A short list of the real global list's shape: find, pick up, put down, drop, open/close, turn on/off, slice.
GLOBAL_SKILLS = [
    "find a Apple", "find a Fridge", "find a Cabinet", "find a Microwave", "find a Knife",
    "pick up the Apple", "pick up the Knife", "put down the object in hand", "drop the object in hand",
    "open the Fridge", "close the Fridge", "open the Cabinet", "close the Cabinet",
    "turn on the Microwave", "turn off the Microwave", "slice the Apple",
]


class EBAlfEnv:
    def __init__(self, eval_set='base', exp_name='', down_sample_ratio=1.0, selected_indexes=[], detection_box=False,
                 resolution=500):
        assert eval_set in ValidEvalSets
        self.resolution = resolution
        self.down_sample_ratio = down_sample_ratio
        dataset = load("eb_alfred", "splits.json")[eval_set]
        if 0 <= down_sample_ratio < 1:
            dataset = dataset[0:len(dataset):round(1 / down_sample_ratio)]
        if len(selected_indexes):
            dataset = [dataset[i] for i in selected_indexes]
        self.dataset = dataset
        self.eval_set = eval_set
        self.number_of_episodes = len(self.dataset)
        self._reset = False
        self._current_episode_num = 0
        self.selected_indexes = selected_indexes
        self._current_step = 0
        self._max_episode_steps = 30
        self._cur_invalid_actions = 0
        self._max_invalid_actions = 10
        self._episode_start_time = 0
        self.episode_language_instruction = ''
        self.language_skill_set = list(GLOBAL_SKILLS)
        self.scene_shade = 0
        self.plan = None
        log({"init": eval_set, "resolution": resolution, "exp_name": exp_name})

    def frame(self):
        shade = (self.scene_shade + self._current_step * 40 + self._current_episode_num * 7) % 256
        return np.full((self.resolution, self.resolution, 3), shade, dtype=np.uint8)

    def reset(self):
        assert self._current_episode_num < self.number_of_episodes
        task = self.dataset[self._current_episode_num]
        self.episode_language_instruction = task["instruction"]
        self.plan = FakePlan(task)
        self.language_skill_set = list(GLOBAL_SKILLS)
        for name in task.get("fake_instances", []):
            self.language_skill_set += [f"find a {name}", f"open the {name}", f"close the {name}"]
        log({"reset": self.eval_set, "index": self._current_episode_num})
        self._current_step = 0
        self._cur_invalid_actions = 0
        self._current_episode_num += 1
        self._reset = True
        self._episode_start_time = time.time()
        return {"head_rgb": self.frame()}

    def step(self, action, reasoning=''):
        assert self._reset, 'Reset env before stepping'
        self._current_step += 1
        if type(action) == int:
            name = self.language_skill_set[action]
        elif type(action) == str:
            name = action
        else:
            raise NotImplementedError
        log({"step": action, "name": name})
        ok = self.plan.try_skill(name, self._current_step)
        if not ok:
            self._cur_invalid_actions += 1
        info = {"task_success": float(self.plan.success()), "task_progress": self.plan.fraction()}
        done = (self._current_step >= self._max_episode_steps or info["task_success"]
                or self._cur_invalid_actions >= self._max_invalid_actions)
        info["instruction"] = self.episode_language_instruction
        info["env_step"] = self._current_step
        info["env_feedback"] = ("Last action executed successfully." if ok
                                else f"Last action is invalid. The fake cannot {name} now.")
        info["episode_elapsed_seconds"] = time.time() - self._episode_start_time
        info["last_action_success"] = float(ok)
        info["action_id"] = action
        info["action_description"] = name
        info["reasoning"] = reasoning
        return {"head_rgb": self.frame()}, 0.0, bool(done), info

    def seed(self, seed=None):
        # The real one re-randomises the scene's objects (ThorConnector.random_initilize).
        log({"seed": seed})
        self.scene_shade = (seed or 0) % 97

    def close(self):
        log({"close": self.eval_set})
