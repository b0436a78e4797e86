"""FAKE ``vigil.agent.types``: ``AgentObservation`` with the real fields."""

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class AgentObservation:
    episode_id: str
    step_index: int
    instruction: str
    text: str = ""
    image_path: str | None = None
    metadata: dict[str, Any] | None = None
