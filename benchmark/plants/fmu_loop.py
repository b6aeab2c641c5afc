"""The compiled stepping loop of :class:`~benchmark.plants.batched.FMUPlantBatch`.

A batch step writes each instance's inputs (the action clipped to the actuator range,
then the disturbances) and makes three FMI calls per instance (set the inputs,
``doStep``, get the state), then checks the state's finiteness. Made from Python through
ctypes and NumPy, these cost more than the cart-pole FMU's own work; ``fmu_loop.c`` makes
the same calls, in the same order and with the same arguments as :meth:`FMUPlant.step
<benchmark.plants.fmu.FMUPlant.step>`, for all the stepping instances in one call. It is
compiled at first use (:func:`~benchmark.plants.c_library.load_library`).
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from benchmark.plants.c_library import load_library

SOURCE = Path(__file__).with_name("fmu_loop.c")
NO_INSTANCE, NONFINITE = 4, 5
"""The stages of a code (``code >> 8``) for an instance that has no FMU instance, and for
a state that is not finite."""
TERMINATE, EARLY_RETURN, WARNED = 6, 7, 16
"""The stages of a ``doStep`` that set ``terminateSimulation`` or ``earlyReturn``, and the
first bit of the calls that returned Warning (bit ``WARNED + stage − 1``)."""
STAGES = {1: "setting the inputs", 2: "doStep", 3: "reading the state"}
"""The call each failure stage names, as :meth:`FMUPlant.advance` does."""

_P, _N = ctypes.c_void_p, ctypes.c_size_t


class FMUBatchArrays(ctypes.Structure):
    """``fmu_loop.c``'s ``fmu_batch_t``: a batch's arrays (by address) and the model's
    functions and references, fixed for the batch's life."""

    _fields_ = [
        ("instances", _P),
        ("clock", _P),
        ("h", ctypes.c_double),
        ("set", _P),
        ("do_step", _P),
        ("get", _P),
        ("in_vr", _P),
        ("n_in", _N),
        ("m", _N),
        ("inputs", _P),
        ("action_low", _P),
        ("action_high", _P),
        ("out_vr", _P),
        ("n_out", _N),
        ("states", _P),
        ("codes", _P),
        ("fmi3", ctypes.c_int32),
    ]


@functools.cache
def compiled_loop():
    """``step_batch(arrays, k, rows, actions, disturbances)``, typed: steps the ``k`` rows
    (instances at the address ``rows``, ``(k,)`` int64, or None: ``0 .. k−1``) with the
    actions at ``actions`` (``(k, m)`` float64) and the disturbances at ``disturbances``
    (``(k, d)``, or None: kept); returns the number of rows that failed."""
    function = load_library(SOURCE).step_batch
    function.argtypes = (_P, ctypes.c_int64, _P, _P, _P)
    function.restype = ctypes.c_int64
    return function
