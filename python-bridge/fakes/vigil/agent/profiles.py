"""FAKE ``vigil.agent.profiles``: the one profile of the real registry, by its real name, its prompt policy in its
metadata as the real one keeps it."""

from dataclasses import dataclass, field, replace
from typing import Any, Dict

DEFAULT_PROFILE_NAME = "pure_rgb_dialogue_history_baseline"


@dataclass(frozen=True)
class AgentProfile:
    name: str
    metadata: Dict[str, Any] = field(default_factory=dict)


_PROFILES = {
    DEFAULT_PROFILE_NAME: AgentProfile(
        name=DEFAULT_PROFILE_NAME,
        metadata={
            "prompt_policy_name": "native_embodied_public_evidence_neutral_report",
            "prompt_policy_version": "2026-05-02-neutral-report",
            "conversation_history_turns": 20,
        },
    ),
}


def get_profile(name=None):
    key = (name or DEFAULT_PROFILE_NAME).strip()
    try:
        return _PROFILES[key]
    except KeyError as exc:
        raise KeyError(f"Unknown VIGIL profile {key!r}. Available profiles: {', '.join(sorted(_PROFILES))}") from exc


def _with_metadata(profile, metadata):
    return replace(profile, metadata=metadata)
