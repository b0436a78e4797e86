"""praxis_sims: Python simulators for praxis, driven through the embedded interpreter of praxis-python.

- ``praxis_sims.mujoco_house.MujocoHouseEnv``: the built-in house scenes rebuilt in MuJoCo (real physics).
- ``praxis_sims.embodiedbench.EBAlfred`` / ``EBHabitat``: EmbodiedBench's own envs, run by skill id.
- ``praxis_sims.eb_export``: the splits file of EmbodiedBench's own episode order (``python -m``).
- ``praxis_sims.eb_protocol``, ``praxis_sims.vigil_protocol``: EmbodiedBench's planner text and VIGIL's prompt text,
  read from the user's installs.

The fake ``embodiedbench`` and ``vigil`` packages the tests use are in python-bridge/fakes, off the default path.

Every env follows the protocol in ``praxis_sims.protocol`` (documented in python-bridge/README.md).
"""
