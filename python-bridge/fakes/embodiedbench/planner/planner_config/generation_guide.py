"""FAKE generation guides: the real ones' names and shape (the planner's four keys, or three without the visual
description; a plan of ``{action_id, action_name}``), with placeholder descriptions."""

_PLAN = {
    "type": "array",
    "description": "FAKE plan description.",
    "items": {
        "type": "object",
        "properties": {
            "action_id": {"type": "integer", "description": "FAKE id description."},
            "action_name": {"type": "string", "description": "FAKE name description."},
        },
        "required": ["action_id", "action_name"],
    },
}

vlm_generation_guide = {
    "type": "object",
    "properties": {
        "visual_state_description": {"type": "string", "description": "FAKE."},
        "reasoning_and_reflection": {"type": "string", "description": "FAKE."},
        "language_plan": {"type": "string", "description": "FAKE."},
        "executable_plan": _PLAN,
    },
    "required": ["visual_state_description", "reasoning_and_reflection", "language_plan", "executable_plan"],
}

llm_generation_guide = {
    "type": "object",
    "properties": {
        "reasoning_and_reflection": {"type": "string", "description": "FAKE."},
        "language_plan": {"type": "string", "description": "FAKE."},
        "executable_plan": _PLAN,
    },
    "required": ["reasoning_and_reflection", "language_plan", "executable_plan"],
}
