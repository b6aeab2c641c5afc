"""The lane-keeping vehicle behind a steering actuator lag: two FMUs
(``fmus/vehicle_lateral/``, ``fmus/steering_lag/``) coupled by the SSP system structure
``vehicle_steering_lag.ssd``.

Its linear model is the composite's own, by finite differences (``plant.yaml``). Its
networks get the generic features (:func:`~benchmark.plants.knowledge.generic_knowledge`):
the plant serves first as the second system of the SSP master's cross-check
(``tests/test_ssp_crosscheck.py``), and no scenario trains on it yet.
"""

from benchmark.plants.bundle import PlantBundle

BUNDLE = PlantBundle(name="vehicle_steering_lag")
