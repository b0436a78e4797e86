"""FAKE ``vigil.agent.prompts``: the functions praxis calls, with the real signatures and the real rules for what
goes in (the policy names and versions it accepts, the coordinate hint's modes, the frame metadata's keys and their
order, ``image_size`` left out in normalized_1000 mode); every text is a FAKE placeholder naming what it was built
from, so a test can tell VIGIL's text from praxis's."""

import hashlib
import json

from vigil.agent.profiles import _with_metadata, get_profile

_POLICIES = {
    "native_embodied_public_evidence": {"2026-04-27-state-report-labels", "2026-04-18"},
    "native_embodied_public_evidence_neutral_report": {"2026-05-02-neutral-report"},
}
_DEFAULT_VERSIONS = {
    "native_embodied_public_evidence": "2026-04-27-state-report-labels",
    "native_embodied_public_evidence_neutral_report": "2026-05-02-neutral-report",
}


def normalize_prompt_policy_name(raw):
    name = str(raw or "").strip() or "native_embodied_public_evidence"
    if name not in _POLICIES:
        raise ValueError(f"Unsupported prompt policy: {name}. Supported values: {', '.join(sorted(_POLICIES))}")
    return name


def normalize_prompt_policy_version(raw, prompt_policy_name=None):
    name = normalize_prompt_policy_name(prompt_policy_name)
    version = str(raw or "").strip() or _DEFAULT_VERSIONS[name]
    if version not in _POLICIES[name]:
        raise ValueError(f"Unsupported prompt policy version for {name}: {version}.")
    return version


def with_prompt_policy(profile, prompt_policy_name, prompt_policy_version=None):
    name = normalize_prompt_policy_name(prompt_policy_name)
    metadata = dict(profile.metadata or {})
    metadata["prompt_policy_name"] = name
    metadata["prompt_policy_version"] = normalize_prompt_policy_version(prompt_policy_version, name)
    return _with_metadata(profile, metadata)


def _policy(profile):
    profile = profile or get_profile()
    name = normalize_prompt_policy_name(profile.metadata.get("prompt_policy_name"))
    return name, normalize_prompt_policy_version(profile.metadata.get("prompt_policy_version"), name)


def build_interact_pixel_system_hint(coord_mode, *, coord_prompt_mode=None):
    mode = str(coord_prompt_mode or "").strip().lower()
    if mode in {"none", "off", "disabled"}:
        return ""
    if str(coord_mode or "").strip().lower() == "normalized_1000":
        return "FAKE-VIGIL HINT normalized_1000"
    if mode == "explicit":
        return "FAKE-VIGIL HINT pixels"
    return ""


def build_agent_system_prompt(*, task_instruction, profile=None, action_schema=None, grounding_rules=None,
                              memory_block=None):
    name, version = _policy(profile)
    rules = " | ".join(str(r) for r in (grounding_rules or []) if str(r).strip())
    return f"FAKE-VIGIL SYSTEM policy={name}@{version} rules=[{rules}]\nTask: {task_instruction}"


def get_prompt_policy_metadata(*, profile=None):
    name, version = _policy(profile)
    canonical = json.dumps({"policy_name": name, "policy_version": version}, sort_keys=True)
    metadata = {
        "policy_name": name,
        "policy_version": version,
        "policy_sha256": hashlib.sha256(canonical.encode()).hexdigest(),
    }
    if profile is not None:
        rendered = build_agent_system_prompt(task_instruction="__PROMPT_POLICY_SENTINEL__", profile=profile)
        metadata["render_profile_name"] = profile.name
        metadata["rendered_prompt_sha256"] = hashlib.sha256(rendered.encode()).hexdigest()
    return metadata


def build_frame_text_payload(observation, *, coord_mode=None, include_segmentation=False, include_pose=False):
    metadata = dict(observation.metadata or {})
    payload = {
        "frame_id": f"step_{int(observation.step_index or 0)}",
        "temporal_tag": str(metadata.get("temporal_tag") or "t"),
        "role": str(metadata.get("role") or "current"),
    }
    if metadata.get("previous_action") is not None:
        payload["previous_action"] = metadata["previous_action"]
    if str(coord_mode or "").strip().lower() != "normalized_1000" and isinstance(metadata.get("image_size"), dict):
        payload["image_size"] = dict(metadata["image_size"])
    return payload


def build_agent_observation_text(observation, *, coord_mode=None, include_tail=True, multimodal=True,
                                 include_depth=False, include_segmentation=False, include_pose=False):
    parts = [json.dumps(build_frame_text_payload(observation, coord_mode=coord_mode), separators=(",", ":"))]
    if include_tail:
        parts.append(f"FAKE-VIGIL TAIL multimodal={bool(multimodal)}")
    return "\n\n".join(parts)
