"""FAKE system prompts, with placeholder text: the real ones' names and their three ``{}`` slots (the last action
id, the action list, the examples), in the real ones' order."""

alfred_system_prompt = '''## FAKE EB-ALFRED rules (placeholder text).

## The available action id (0 ~ {}) and action names are: {}.

{}

## FAKE guidelines.
'''

habitat_system_prompt = '''## FAKE EB-Habitat rules (placeholder text).

## The available action id (0 ~ {}) and action names are: {}.

{}

## FAKE guidelines.
'''
