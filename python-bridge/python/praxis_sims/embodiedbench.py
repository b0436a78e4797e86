"""EBAlfred, EBHabitat: EmbodiedBench's own environments behind praxis's env protocol.

Real use needs your own EmbodiedBench install (its repository, ``pip install -e .`` in its conda environment, and
for EB-ALFRED AI2-THOR with an X server, for EB-Habitat Habitat 0.3 and its datasets); praxis does not ship or
fetch any of it. In CI these adapters run against the fake ``embodiedbench`` package of python-bridge/fakes,
written from EmbodiedBench's source (b247936) and laid out as the real one.

What praxis gets from EmbodiedBench, unchanged:

- the episode: a pack made by ``praxis pack import-eb`` refers to each by subset (``eval_set``) and position
  (``index``) in the env's own order; ``reset`` loads exactly that one, and then checks that the env's
  ``episode_language_instruction`` is the pack's instruction (a mismatch errors the episode, naming both);
- the skill list: the env's ``language_skill_set`` after the reset (EB-ALFRED appends the scene's instances per
  episode), returned by ``skill_names()``; praxis shows it numbered and sends the ids the model chose to
  ``step(action_id)`` as they are;
- the frame (``obs["head_rgb"]``), the feedback text (``info["env_feedback"]``, shown to the model word for word),
  whether the skill worked (``info["last_action_success"]``), and the verdict (``info["task_success"]``,
  ``info["task_progress"]`` as the env last reported it), which the pack's ``task_success`` goal reads through
  ``world_state()["task"]``.

praxis keeps its own loop, budgets (30 skills, 10 invalid actions), parsing, scoring, resume and recordings around
it; EmbodiedBench's ``done`` is passed on, so its own caps agree.

How an episode is addressed: EmbodiedBench takes a subset's episodes in order. The adapter keeps one
EmbodiedBench env per subset and, to reach episode ``index``, sets EB-ALFRED's episode counter
(``_current_episode_num``) before its ``reset()``; EB-Habitat's episodes come from habitat-lab's iterator, which
shuffles them (seeded) at construction, so position i of the walk is not position i of the dataset file and
the only way to episode i is to walk: the adapter resets through the ones before ``index`` (as EmbodiedBench's own
``start_epi_index`` does), and starts the env again when asked for an earlier one. ``python -m
praxis_sims.eb_export`` writes the splits file of that walk, which is what ``pack import-eb`` needs for
EB-Habitat. Both suites refuse ``index >= number_of_episodes`` (EBHabEnv itself would cycle into another
episode).

Seeds: EmbodiedBench never seeds its envs, and neither does the adapter unless ``--env-args`` says
``"seed_episodes": true`` (then each episode's praxis seed, its low 32 bits, goes to the env's ``seed()`` before its
reset).

Python-global state: habitat-lab seeds and shuffles with Python's global ``random`` (and numpy's global
generator), so envs sharing one interpreter would draw from one stream in an order set by thread timing. Each
adapter keeps its env's own copy of both generators' states and swaps it in around every call into the env,
under one lock for the interpreter: each env sees the stream it would see alone in its own process, as
EmbodiedBench runs it. The cost: calls into EmbodiedBench envs of one interpreter run one at a time (EmbodiedBench
runs one env at a time anyway; praxis still overlaps the model calls). Other module-level state (caches) is still
shared; a separate process per env is the cure for that.
"""

import importlib
import random
import threading

import numpy as np

from .protocol import info

ALFRED_CLASS = "embodiedbench.envs.eb_alfred.EBAlfEnv:EBAlfEnv"
HABITAT_CLASS = "embodiedbench.envs.eb_habitat.EBHabEnv:EBHabEnv"

# One interpreter-wide lock: while an env's generator states are swapped in, no other env may draw.
_GLOBALS_LOCK = threading.Lock()


def load(path):
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def plain(value):
    """A numpy scalar or bool as the plain Python number praxis reads."""
    return value.item() if hasattr(value, "item") else value


class OwnGlobals:
    """An env's own states of Python's and numpy's global generators, swapped in for the length of a ``with``.

    A new env's states are those of generators seeded 0, so a run does not depend on what ran before it.
    """

    def __init__(self):
        self.python = random.Random(0).getstate()
        self.numpy = np.random.RandomState(0).get_state()

    def __enter__(self):
        _GLOBALS_LOCK.acquire()
        self.outer = (random.getstate(), np.random.get_state())
        random.setstate(self.python)
        np.random.set_state(self.numpy)
        return self

    def __exit__(self, *exc):
        self.python, self.numpy = random.getstate(), np.random.get_state()
        random.setstate(self.outer[0])
        np.random.set_state(self.outer[1])
        _GLOBALS_LOCK.release()
        return False


class _EmbodiedBenchEnv:
    """The shared adapter; EBAlfred and EBHabitat differ only in the class they load and how they seek."""

    runs_skills = True
    suite = ""
    default_class = ""

    def __init__(self, env_class=None, resolution=500, exp_name="praxis", env_kwargs=None, seed_episodes=False):
        self.env_class = env_class or self.default_class
        try:
            self.cls = load(self.env_class)
        except ImportError as e:
            raise ImportError(
                f"{e}: {self.env_class} is EmbodiedBench's; install EmbodiedBench (its repository, pip install -e .) "
                "in the Python praxis uses (PRAXIS_VENV), or pass --env-args '{\"env_class\": \"module:Class\"}'"
            ) from e
        self.resolution = resolution
        self.exp_name = exp_name
        self.env_kwargs = dict(env_kwargs or {})
        self.seed_episodes = bool(seed_episodes)
        self.env = None
        self.globals = OwnGlobals()
        self.eval_set = None
        self.task = {"success": False, "progress": 0.0}
        self.frame = None

    # The protocol.

    def reset(self, task, seed):
        ref = (task.get("scene") or {}).get("embodiedbench")
        if not isinstance(ref, dict):
            raise ValueError(
                "the task is no EmbodiedBench episode (its scene has no \"embodiedbench\" reference): "
                "make the pack with praxis pack import-eb"
            )
        if ref.get("suite") != self.suite:
            raise ValueError(f"the episode is EB-{ref.get('suite')}'s and this env runs EB-{self.suite}'s")
        eval_set, index = ref.get("eval_set"), ref.get("index")
        if not isinstance(eval_set, str) or not isinstance(index, int) or index < 0:
            raise ValueError("the reference needs \"eval_set\" (a subset name) and \"index\" (from 0)")
        with self.globals:
            self.seek(eval_set, index)
            if self.seed_episodes:
                # Simulators' seeds are 32-bit (habitat-sim's, numpy's RandomState); praxis's are 64-bit.
                self.env.seed(seed & 0xFFFFFFFF)
            obs = self.env.reset()
            loaded = str(getattr(self.env, "episode_language_instruction", "") or "").strip()
        expected = str(task.get("instruction") or "").strip()
        if loaded != expected:
            raise ValueError(
                f"EB-{self.suite}'s env loaded another episode at {eval_set}[{index}]: its instruction is "
                f"{loaded!r}, the pack's is {expected!r}. The pack's positions are not the env's order; make the "
                f"splits file from the env itself (python -m praxis_sims.eb_export --suite {self.suite} --out "
                f"splits.json) and import that (praxis pack import-eb splits.json --suite {self.suite})"
            )
        self.task = {"success": False, "progress": 0.0}
        self.frame = obs["head_rgb"]
        return {"rgb": self.frame, "text": None}

    def step(self, action):
        if action.get("name") != "skill":
            # EmbodiedBench's high-level envs act by skill id only.
            return self.observation(), info(False, f"EB-{self.suite} acts by skill id only, not {action.get('name')}")
        skill = action.get("id")
        count = len(self.env.language_skill_set)
        if not isinstance(skill, int) or not 0 <= skill < count:
            # praxis's parser keeps plans to the list; this guards any other caller (EmbodiedBench would raise).
            return self.observation(), info(False, f"no skill {skill!r}: this episode's skills are 0 to {count - 1}")
        with self.globals:
            obs, _reward, done, step_info = self.env.step(skill)
        self.frame = obs["head_rgb"]
        self.task = {
            "success": bool(plain(step_info.get("task_success", 0.0))),
            "progress": float(plain(step_info.get("task_progress", 0.0))),
        }
        ok = bool(plain(step_info.get("last_action_success", 0.0)))
        feedback = step_info.get("env_feedback")
        result = info(ok, None if ok else feedback, bool(done))
        result["feedback"] = feedback
        return self.observation(), result

    def world_state(self):
        # No objects: the goal is EmbodiedBench's own verdict.
        return {"agent": None, "held": None, "seen": [], "objects": {}, "task": dict(self.task)}

    def skill_names(self):
        return [str(name) for name in self.env.language_skill_set]

    def close(self):
        self.drop()

    # Helpers.

    def observation(self):
        return {"rgb": self.frame, "text": None}

    def drop(self):
        if self.env is not None and hasattr(self.env, "close"):
            with self.globals:
                self.env.close()
        self.env = None

    def start(self, eval_set, **extra):
        """Makes the subset's env (called with the env's globals swapped in)."""
        if self.env is not None and hasattr(self.env, "close"):
            self.env.close()
        self.env = self.cls(eval_set=eval_set, exp_name=self.exp_name, resolution=self.resolution,
                            **{**extra, **self.env_kwargs})
        self.eval_set = eval_set

    def check_index(self, eval_set, index):
        count = int(self.env.number_of_episodes)
        if index >= count:
            raise ValueError(
                f"EB-{self.suite}'s {eval_set} has {count} episodes, no index {index} (EmbodiedBench's env would run "
                "another episode in its place): the pack was made from another list of episodes"
            )


class EBAlfred(_EmbodiedBenchEnv):
    """EB-ALFRED (``EBAlfEnv``); one AI2-THOR process per env."""

    suite = "alfred"
    default_class = ALFRED_CLASS

    def seek(self, eval_set, index):
        if self.env is None or self.eval_set != eval_set:
            # The whole subset (down_sample_ratio 1), so positions are the splits file's.
            self.start(eval_set, down_sample_ratio=1.0, selected_indexes=[])
        self.check_index(eval_set, index)
        self.env._current_episode_num = index


class EBHabitat(_EmbodiedBenchEnv):
    """EB-Habitat (``EBHabEnv``); one Habitat simulator per env."""

    suite = "habitat"
    default_class = HABITAT_CLASS

    def seek(self, eval_set, index):
        if self.env is None or self.eval_set != eval_set or self.env._current_episode_num > index:
            # Habitat's own video of each episode is off: praxis records the frames.
            self.start(eval_set, down_sample_ratio=1.0, start_epi_index=index, recording=False)
        self.check_index(eval_set, index)
        # Walk forward to the episode, as EBHabEnv's own start_epi_index does.
        while self.env._current_episode_num < index:
            self.env.env.reset(return_info=False)
            self.env._current_episode_num += 1
