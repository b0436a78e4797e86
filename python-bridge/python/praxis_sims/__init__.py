"""praxis_sims: Python simulators for praxis, driven through the embedded interpreter of praxis-python.

- ``praxis_sims.mujoco_house.MujocoHouseEnv``: the built-in house scenes rebuilt in MuJoCo (real physics).
- ``praxis_sims.ai2thor_adapter.Ai2ThorEnv``: the action language mapped onto AI2-THOR's ``Controller.step``.
- ``praxis_sims.fake_ai2thor.FakeController``: a fake AI2-THOR controller for tests (records calls, no Unity).
- ``praxis_sims.embodiedbench.EBAlfred`` / ``EBHabitat``: EmbodiedBench's own envs, run by skill id.
- ``praxis_sims.eb_export``: the splits file of EmbodiedBench's own episode order (``python -m``).

The fake ``embodiedbench`` package the tests use is in python-bridge/fakes, off the default path.

Every env follows the protocol in ``praxis_sims.protocol`` (documented in python-bridge/README.md).
"""
