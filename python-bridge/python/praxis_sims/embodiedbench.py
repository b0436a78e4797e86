"""EBAlfred, EBHabitat: EmbodiedBench's own environments behind praxis's env protocol.

Real use needs your own EmbodiedBench install (its repository, ``pip install -e .`` in its conda environment, and
for EB-ALFRED AI2-THOR with an X server, for EB-Habitat Habitat 0.3 and its datasets); praxis does not ship or
fetch any of it. In CI these adapters run against ``praxis_sims.fake_embodiedbench``, a fake written from
EmbodiedBench's documented interface.

What praxis gets from EmbodiedBench, unchanged:

- the episode: a pack made by ``praxis pack import-eb`` refers to each by subset (``eval_set``) and position
  (``index``); ``reset`` loads exactly that one;
- the skill list: the env's ``language_skill_set`` after the reset (EB-ALFRED appends the scene's instances per
  episode), returned by ``skill_names()``; praxis shows it numbered and sends the ids the model chose to
  ``step(action_id)`` as they are;
- the frame (``obs["head_rgb"]``), the feedback text (``info["env_feedback"]``, shown to the model word for word),
  whether the skill worked (``info["last_action_success"]``), and the verdict (``info["task_success"]``,
  ``info["task_progress"]``), which the pack's ``task_success`` goal reads through ``world_state()["task"]``.

praxis keeps its own loop, budgets (30 skills, 10 invalid actions), parsing, scoring, resume and recordings around
it; EmbodiedBench's ``done`` is passed on, so its own caps agree.

How an episode is addressed: EmbodiedBench takes a subset's episodes in order. The adapter keeps one
EmbodiedBench env per subset and, to reach episode ``index``, sets EB-ALFRED's episode counter
(``_current_episode_num``) before its ``reset()``; EB-Habitat's episodes can only be walked forward, so the adapter
resets through the ones before ``index`` (as EmbodiedBench's own ``start_epi_index`` does), and starts the env
again when asked for an earlier one. Episodes of a pack in order therefore cost one reset each.
"""

import importlib

from .protocol import info

ALFRED_CLASS = "embodiedbench.envs.eb_alfred.EBAlfEnv:EBAlfEnv"
HABITAT_CLASS = "embodiedbench.envs.eb_habitat.EBHabEnv:EBHabEnv"


def load(path):
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def plain(value):
    """A numpy scalar or bool as the plain Python number praxis reads."""
    return value.item() if hasattr(value, "item") else value


class _EmbodiedBenchEnv:
    """The shared adapter; EBAlfred and EBHabitat differ only in the class they load and how they seek."""

    runs_skills = True
    suite = ""
    default_class = ""

    def __init__(self, env_class=None, resolution=500, exp_name="praxis", env_kwargs=None):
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
        self.env = None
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
        self.seek(eval_set, index, seed)
        obs = self.env.reset()
        self.task = {"success": False, "progress": 0.0}
        self.frame = obs["head_rgb"]
        return {"rgb": self.frame, "text": None}

    def step(self, action):
        if action.get("name") != "skill":
            # EmbodiedBench's high-level envs act by skill id only.
            return self.observation(), info(False, f"EB-{self.suite} acts by skill id only, not {action.get('name')}")
        obs, _reward, done, step_info = self.env.step(int(action["id"]))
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
            self.env.close()
        self.env = None

    def start(self, eval_set, **extra):
        self.drop()
        self.env = self.cls(eval_set=eval_set, exp_name=self.exp_name, resolution=self.resolution,
                            **{**self.env_kwargs, **extra})
        self.eval_set = eval_set


class EBAlfred(_EmbodiedBenchEnv):
    """EB-ALFRED (``EBAlfEnv``); one AI2-THOR process per env."""

    suite = "alfred"
    default_class = ALFRED_CLASS

    def seek(self, eval_set, index, seed):
        if self.env is None or self.eval_set != eval_set:
            # The whole subset (down_sample_ratio 1), so positions are the splits file's.
            self.start(eval_set, down_sample_ratio=1.0, selected_indexes=[])
        if index >= self.env.number_of_episodes:
            raise ValueError(f"EB-ALFRED's {eval_set} has {self.env.number_of_episodes} episodes, no index {index}")
        self.env._current_episode_num = index


class EBHabitat(_EmbodiedBenchEnv):
    """EB-Habitat (``EBHabEnv``); one Habitat simulator per env."""

    suite = "habitat"
    default_class = HABITAT_CLASS

    def seek(self, eval_set, index, seed):
        if self.env is None or self.eval_set != eval_set or self.env._current_episode_num > index:
            self.start(eval_set, down_sample_ratio=1.0, start_epi_index=index)
        # Walk forward to the episode, as EBHabEnv's own start_epi_index does.
        while self.env._current_episode_num < index:
            self.env.env.reset(return_info=False)
            self.env._current_episode_num += 1
        if hasattr(self.env, "seed"):
            self.env.seed(seed)
