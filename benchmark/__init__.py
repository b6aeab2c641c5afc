"""phydrl-bench: a benchmark harness for physics-regulated deep reinforcement learning.

Importing the package registers its Gymnasium environments (``phydrl_bench/CartPole-v0``).
"""

from benchmark.env import register_envs

register_envs()

__version__ = "0.1.0"
