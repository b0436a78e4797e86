"""FAKE ``vigil.actions``: the registry's four skills as ``get_serialized_action_registry`` lists them."""


def get_serialized_action_registry():
    return [
        {"name": "navigate", "required_arguments": ["mode", "magnitude"], "arguments": []},
        {"name": "look", "required_arguments": ["direction", "magnitude"], "arguments": []},
        {"name": "interact_pixel", "required_arguments": ["intent"], "arguments": []},
        {"name": "report", "required_arguments": ["status", "summary"], "arguments": []},
    ]
