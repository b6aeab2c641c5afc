"""The Unitree A1 quadruped in MuJoCo with its model-based trot controller.

:class:`A1Plant` is the plant adapter (kind ``"a1"``); :func:`a1_plant_spec` builds its
default :class:`~benchmark.plant.PlantSpec`.
"""

from benchmark.a1.plant import A1Plant, a1_plant_spec

__all__ = ["A1Plant", "a1_plant_spec"]
