"""FAKE ``vigil.agent.types``: ``AgentObservation`` with the real fields."""

from dataclasses import dataclass
from typing import Any, Dict, Optional


@dataclass(frozen=True)
class AgentObservation:
    episode_id: str
    step_index: int
    instruction: str
    text: str = ""
    image_path: Optional[str] = None
    metadata: Optional[Dict[str, Any]] = None
