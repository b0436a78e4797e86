"""FAKE EBHabEnv (EmbodiedBench's EB-Habitat env), written from ``embodiedbench/envs/eb_habitat/EBHabEnv.py`` at
b247936 and habitat-lab's ``EpisodeIterator`` (``habitat/core/dataset.py``). Kept from the real ones:

- the constructor's signature, and its walk of ``start_epi_index`` resets through the inner gym env;
- the episode order: habitat-lab's iterator as EmbodiedBench configures it (cycle, shuffle, group by scene,
  seed 100), which seeds Python's and numpy's *global* generators at construction and shuffles with the global
  one, so the i-th reset is not the dataset file's i-th episode;
- ``number_of_episodes`` as the dataset's count times ``down_sample_ratio`` (a float), ``reset`` asserting only
  ``_current_episode_num <= number_of_episodes``, and the iterator cycling (reshuffled) past the end;
- the instruction from the reset's ``lang_goal`` in ``episode_language_instruction``;
- one skill list for every episode, in the real list's wording shape (navigate to / pick up the / place at the /
  open the / close the), with feedback "Last action executed successfully" plus what is held or open, or "Last
  action is invalid." plus a hint;
- ``task_progress`` latched (the fraction of the plan ever reached), 1.0 on success; success from
  ``predicate_task_success``; the 30-step and 10-invalid caps; ``episode_elapsed_seconds`` as a 1-tuple (the
  real one's trailing comma);
- ``seed`` reaching the simulator, which moves the spawn pose (here: the frame's shade).

No Habitat runs; the dataset is ``$FAKE_EMBODIEDBENCH_DATA/eb_habitat/{subset}.json`` (see ``_fake_data``).
"""

import random
import time

import numpy as np

from embodiedbench._fake_data import FakePlan, load, log

ValidEvalSets = ['base', 'common_sense', 'complex_instruction', 'spatial_relationship', 'visual_appearance',
                 'long_horizon']

RECEPTACLES = ["table 1", "table 2", "TV stand", "sofa", "refrigerator", "cabinet 4"]
OBJECTS = ["apple", "bowl", "can"]
SKILLS = ([f"navigate to the {r}" for r in RECEPTACLES] + [f"pick up the {o}" for o in OBJECTS]
          + [f"place at the {r}" for r in RECEPTACLES]
          + ["open the refrigerator", "close the refrigerator", "open the cabinet 4", "close the cabinet 4"])


class _EpisodeIterator:
    """habitat-lab's EpisodeIterator with the options EmbodiedBench leaves at their defaults."""

    def __init__(self, episodes, cycle=True, shuffle=True, group_by_scene=True, seed=100):
        if seed:
            random.seed(seed)
            np.random.seed(seed)
        self.episodes = list(episodes)
        self.cycle, self.shuffle, self.group_by_scene = cycle, shuffle, group_by_scene
        if shuffle:
            random.shuffle(self.episodes)
        if group_by_scene:
            self.episodes = self._group_scenes(self.episodes)
        self._iterator = iter(self.episodes)

    def __next__(self):
        episode = next(self._iterator, None)
        if episode is None:
            if not self.cycle:
                raise StopIteration
            self._iterator = iter(self.episodes)
            if self.shuffle:
                rest = list(self._iterator)
                random.shuffle(rest)
                self._iterator = iter(self._group_scenes(rest) if self.group_by_scene else rest)
            episode = next(self._iterator)
        return episode

    @staticmethod
    def _group_scenes(episodes):
        order = {}
        for e in episodes:
            order.setdefault(e["scene_id"], len(order))
        return sorted(episodes, key=lambda e: order[e["scene_id"]])


class _LanguageRearrangeGym:
    """The gym env inside EBHabEnv (``self.env``): episodes from the iterator, skills by id."""

    def __init__(self, eval_set, episodes, resolution):
        self.eval_set = eval_set
        self.resolution = resolution
        self.number_of_episodes = len(episodes)
        self.iterator = _EpisodeIterator(episodes)
        self.episode = None
        self.plan = None
        self.best = 0.0
        self.spawn = np.random.RandomState(0)
        self.shade = 0
        self.steps = 0

    def frame(self):
        return np.full((self.resolution, self.resolution, 3), (self.shade + self.steps * 40) % 256, dtype=np.uint8)

    def reset(self, return_info=False):
        self.episode = next(self.iterator)
        self.plan, self.best, self.steps = FakePlan(self.episode), 0.0, 0
        self.shade = int(self.spawn.randint(0, 200))
        log({"gym_reset": self.eval_set, "episode_id": self.episode["episode_id"]})
        obs = {"head_rgb": self.frame()}
        return (obs, {"lang_goal": self.episode["instruction"]}) if return_info else obs

    def step(self, action):
        self.steps += 1
        name = SKILLS[action]
        ok = self.plan.try_skill(name, self.steps)
        self.best = max(self.best, self.plan.fraction())
        success = self.plan.success()
        info = {"was_prev_action_invalid": not ok, "predicate_task_success": float(success),
                "task_progress": self.best, "action": name}
        return {"head_rgb": self.frame()}, 0.0, success, info

    def seed(self, seed=None):
        self.spawn = np.random.RandomState(seed)


class EBHabEnv:
    def __init__(self, eval_set='train', exp_name='', down_sample_ratio=1.0, start_epi_index=0, resolution=500,
                 recording=True):
        assert eval_set in ValidEvalSets
        self.eval_set = eval_set
        self.resolution = resolution
        log({"init": eval_set, "resolution": resolution, "start_epi_index": start_epi_index,
             "recording": recording})
        self.dataset = load("eb_habitat", f"{eval_set}.json")
        self.env = _LanguageRearrangeGym(eval_set, self.dataset, resolution)
        self.down_sample_ratio = down_sample_ratio
        self.number_of_episodes = self.env.number_of_episodes * down_sample_ratio
        self._reset = False
        self._current_episode_num = 0
        while start_epi_index >= 1 and self._current_episode_num < start_epi_index:
            self.env.reset(return_info=False)
            self._current_episode_num += 1
        self._current_step = 0
        self._max_episode_steps = 30
        self._cur_invalid_actions = 0
        self._max_invalid_actions = 10
        self._episode_start_time = 0
        self.is_holding = False
        self.episode_language_instruction = ''
        self.language_skill_set = list(SKILLS)

    def current_episode(self, all_info=False):
        return self.env.episode

    def reset(self, **kwargs):
        assert self._current_episode_num <= self.number_of_episodes
        obs, info = self.env.reset(return_info=True, **kwargs)
        self.episode_language_instruction = info['lang_goal']
        log({"reset": self.eval_set, "index": self._current_episode_num,
             "episode_id": self.env.episode["episode_id"]})
        self._current_step = 0
        self._cur_invalid_actions = 0
        self._current_episode_num += 1
        self.is_holding = False
        self._reset = True
        self._episode_start_time = time.time()
        return obs

    def feedback(self, info):
        action = info['action']
        if info['was_prev_action_invalid']:
            text = 'Last action is invalid.'
            if 'pick' in action:
                text += ' The fake cannot pick that up from here, or the hands are full.'
            elif 'place' in action:
                text += ' The fake cannot place here, or holds nothing.'
            elif 'open' in action or 'close' in action:
                text += ' The fake finds it already so, or too far.'
            return text
        text = 'Last action executed successfully'
        if 'pick' in action:
            self.is_holding = True
            return text + ' and you are holding {}.'.format(action.split('pick up the ')[1])
        if 'place' in action:
            self.is_holding = False
            return text + ' and you are holding nothing.'
        if action.startswith('open') or action.startswith('close'):
            state = 'open' if action.startswith('open') else 'closed'
            return text + ' and now {} is {}.'.format(action.split(' the ')[1], state)
        return text + '.'

    def step(self, action, reasoning='', **kwargs):
        assert self._reset, 'Reset env before stepping'
        self._current_step += 1
        log({"step": action, "name": SKILLS[action]})
        obs, reward, done, info = self.env.step(action)
        if info['was_prev_action_invalid']:
            self._cur_invalid_actions += 1
        if self._current_step >= self._max_episode_steps or self._cur_invalid_actions >= self._max_invalid_actions:
            done = True
        info['env_feedback'] = self.feedback(info)
        info['env_step'] = self._current_step
        info['episode_elapsed_seconds'] = time.time() - self._episode_start_time,
        info['action_id'] = action
        info['action_description'] = self.language_skill_set[action]
        info['reasoning'] = reasoning
        info['instruction'] = self.episode_language_instruction
        info['last_action_success'] = 1 - float(info['was_prev_action_invalid'])
        info['task_success'] = info['predicate_task_success']
        if info['task_success']:
            info['task_progress'] = 1.0
        return obs, reward, done, info

    def seed(self, seed=None):
        log({"seed": seed})
        self.env.seed(seed)

    def close(self):
        log({"close": self.eval_set})
