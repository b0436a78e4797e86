"""EmbodiedBench's planner texts, read from the user's installed ``embodiedbench`` package (praxis ships no copy).

``read()`` returns what ``--protocol embodiedbench`` builds its requests from, as plain data:

- ``system_prompts``: ``alfred`` and ``habitat`` (``evaluator/config/system_prompts.py``; format strings with three
  ``{}`` slots: the last action id, the action list, the examples);
- ``examples``: ``alfred``, ``alfred_long_horizon`` and ``habitat`` (the evaluators' JSON files beside it);
- ``generation_guide``: the ``vlm`` and ``llm`` JSON schemas (``planner/planner_config/generation_guide.py``);
- ``templates``: the ``vlm`` and ``lang`` output templates some of its clients append
  (``planner/planner_utils.py``), or ``None`` with ``templates_error`` when that module cannot be imported (it
  imports its API clients' packages);
- ``source``: the folder the prompts were read from.
"""

import importlib
import json
import os


def read():
    prompts = importlib.import_module("embodiedbench.evaluator.config.system_prompts")
    folder = os.path.dirname(os.path.abspath(prompts.__file__))

    def examples(name):
        with open(os.path.join(folder, name), encoding="utf-8") as f:
            return [str(x) for x in json.load(f)]

    guide = importlib.import_module("embodiedbench.planner.planner_config.generation_guide")
    out = {
        "source": folder,
        "system_prompts": {"alfred": prompts.alfred_system_prompt, "habitat": prompts.habitat_system_prompt},
        "examples": {
            "alfred": examples("alfred_examples.json"),
            "alfred_long_horizon": examples("alfred_long_horizon_examples.json"),
            "habitat": examples("habitat_examples.json"),
        },
        "generation_guide": {"vlm": guide.vlm_generation_guide, "llm": guide.llm_generation_guide},
        "templates": None,
        "templates_error": None,
    }
    try:
        utils = importlib.import_module("embodiedbench.planner.planner_utils")
        out["templates"] = {"vlm": utils.template, "lang": utils.template_lang}
    except Exception as e:  # noqa: BLE001 - its API clients' packages may be missing; only some clients need it
        out["templates_error"] = f"{type(e).__name__}: {e}"
    return out


def _sha256_of_files(paths):
    import hashlib

    digest = hashlib.sha256()
    for path in paths:
        digest.update(os.path.basename(path).encode() + b"\0")
        with open(path, "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()


def fingerprint():
    """The SHA-256 over every file the protocol's text comes from (prompts, examples, schemas, the planner)."""
    modules = ["embodiedbench.evaluator.config.system_prompts", "embodiedbench.planner.planner_config.generation_guide",
               "embodiedbench.planner.vlm_planner"]
    paths = [os.path.abspath(importlib.import_module(m).__file__) for m in modules]
    folder = os.path.dirname(paths[0])
    paths += [os.path.join(folder, n) for n in
              ("alfred_examples.json", "alfred_long_horizon_examples.json", "habitat_examples.json")]
    return _sha256_of_files(paths)


class Planner:
    """The installed planner's own ``process_prompt``, with no model client: the text of each turn's prompt.

    ``prompt`` sets the planner's options, system prompt, examples and the episode's action list as EmbodiedBench's
    evaluator of the suite sets them (EB-ALFRED's long_horizon subset takes its own examples), then returns
    ``process_prompt(instruction, history)``.
    """

    def __init__(self, n_shots=10, chat_history=False, language_only=False, env_feedback=True):
        from embodiedbench.planner.vlm_planner import VLMPlanner

        texts = read()
        self.texts = texts
        # Not VLMPlanner(...): its constructor makes a model client, which praxis replaces.
        self.planner = VLMPlanner.__new__(VLMPlanner)
        self.planner.n_shot = n_shots
        self.planner.chat_history = chat_history
        self.planner.language_only = language_only
        self.planner.use_feedback = env_feedback

    def prompt(self, suite, subset, actions, instruction, history):
        texts = self.texts
        if suite == "alfred":
            examples = texts["examples"]["alfred_long_horizon" if subset == "long_horizon" else "alfred"]
        else:
            examples = texts["examples"]["habitat"]
        self.planner.system_prompt = texts["system_prompts"][suite]
        self.planner.examples = examples
        self.planner.set_actions(list(actions))
        return self.planner.process_prompt(instruction, prev_act_feedback=[[int(i), str(f)] for i, f in history])
