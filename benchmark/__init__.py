"""phydrl-bench: a benchmark harness for physics-regulated deep reinforcement learning.

Importing the package loads nothing else. Its layers, each importing only those above:

* :mod:`benchmark.errors`, :mod:`benchmark.config_file`, :mod:`benchmark.catalog`: errors,
  configuration files and where they are found;
* :mod:`benchmark.plants`: the plant interface, FMU and MuJoCo adapters, plant files,
  linear models and one folder per bundled plant;
* :mod:`benchmark.safety`: the LMI safety design and the rewards built on it;
* :mod:`benchmark.env`: the Gymnasium environment and its variations (importing it
  registers ``phydrl_bench/CartPole-v0``);
* the agent plug-in API (:mod:`agents.api`) and the agents, in the ``agents`` package;
* :mod:`benchmark.report`: metrics, the results store, tables and plots;
* :mod:`benchmark.run`: scenarios, the runner and executors, training and evaluation;
* :mod:`benchmark.cli` (``python -m benchmark``) and :mod:`benchmark.perf` (``make perf``).
"""

__version__ = "0.2.0"
