"""The built-in house scenes rebuilt in MuJoCo: ``MujocoHouseEnv`` (see env.py)."""

from .env import MujocoHouseEnv

__all__ = ["MujocoHouseEnv"]
