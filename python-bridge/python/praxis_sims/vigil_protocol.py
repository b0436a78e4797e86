"""VIGIL's prompt text, built by the user's installed ``vigil`` package (praxis ships none of it), for
``praxis run --protocol vigil``.

``Texts(profile, prompt_policy_name, prompt_policy_version, coord_mode, coord_prompt_mode)`` resolves the agent
profile and its prompt policy as VIGIL's agent does (``vigil.agent.profiles.get_profile``,
``vigil.agent.prompts.with_prompt_policy``); then

- ``system_prompt(instruction)`` is ``build_agent_system_prompt`` with the coordinate hint as grounding rule, as
  ``OpenAIModelAgent._build_system_prompt`` builds it;
- ``observation_text(step_index, previous_action, width, height, tail)`` is ``build_agent_observation_text`` of an
  ``AgentObservation`` carrying what VIGIL's runner puts in one (the step, the previous action, the image size; no
  episode id, which VIGIL once leaked into frame labels), with its tail for the current turn and without for the
  history, as the agent keeps it;
- ``record()`` is what the run records: the profile, the policy, VIGIL's hashes of them and where the package is.
"""

import importlib
import os


class Texts:
    def __init__(self, profile=None, prompt_policy_name=None, prompt_policy_version=None, coord_mode=None,
                 coord_prompt_mode=None):
        self._prompts = importlib.import_module("vigil.agent.prompts")
        profiles = importlib.import_module("vigil.agent.profiles")
        self._types = importlib.import_module("vigil.agent.types")
        resolved = profiles.get_profile(profile)
        if prompt_policy_name or prompt_policy_version:
            resolved = self._prompts.with_prompt_policy(resolved, prompt_policy_name, prompt_policy_version)
        self._profile = resolved
        self._coord_mode = coord_mode
        self._hint = self._prompts.build_interact_pixel_system_hint(coord_mode, coord_prompt_mode=coord_prompt_mode)

    def system_prompt(self, instruction):
        rules = [self._hint] if self._hint.strip() else []
        return self._prompts.build_agent_system_prompt(
            task_instruction=instruction, profile=self._profile, grounding_rules=rules
        )

    def observation_text(self, step_index, previous_action, width, height, tail):
        metadata = {"image_size": {"width": int(width), "height": int(height)}}
        if previous_action is not None:
            metadata["previous_action"] = previous_action
        observation = self._types.AgentObservation(
            episode_id="",
            step_index=int(step_index),
            instruction="",
            image_path="current.png" if tail else None,
            metadata=metadata,
        )
        return self._prompts.build_agent_observation_text(
            observation, coord_mode=self._coord_mode, include_tail=bool(tail), multimodal=bool(tail)
        )

    def record(self):
        meta = self._prompts.get_prompt_policy_metadata(profile=self._profile)
        return {
            "profile": str(self._profile.name),
            "policy_name": str(meta.get("policy_name", "")),
            "policy_version": str(meta.get("policy_version", "")),
            "policy_sha256": str(meta.get("policy_sha256", "")),
            "rendered_prompt_sha256": str(meta.get("rendered_prompt_sha256", "")),
            "source": os.path.dirname(os.path.abspath(self._prompts.__file__)),
        }
