"""The Gymnasium environment over a plant, and the variations of its control loop.

Importing this package registers ``phydrl_bench/CartPole-v0``, so that
``gymnasium.make("benchmark.env:phydrl_bench/CartPole-v0")`` works without an import.
"""

from benchmark.env.plant_env import PlantEnv, register_envs

register_envs()

__all__ = ["PlantEnv", "register_envs"]
