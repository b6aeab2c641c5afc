"""The task's arithmetic, compiled (``task_kernel.c``, built by
:func:`~benchmark.plants.c_library.load_library`): the one definition of an error
against its set point (:func:`errors_of`) and of where an error lies (:func:`classify`),
which :class:`~benchmark.plants.task.TaskSpec` calls, both at once for an episode's start
(:class:`Start`), and :class:`Settle`, the same two
on a batch's rows after a plant step with the step's outcomes (reward, violation,
ending), which :meth:`PlantEnvBatch.step <benchmark.env.batched_env.PlantEnvBatch.step>`
makes in one call. ``tests/test_task_kernel.py`` holds them equal to NumPy.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from benchmark.plants.c_library import load_library

SOURCE = Path(__file__).with_name("task_kernel.c")
UNSAFE, FALLEN, OUT_OF_BOUNDS = 1, 2, 4
"""The flag of each box that :func:`classify` sets (the safety box, the failure box, the
declared bounds)."""
ENDED_FAILED, ENDED_UNBOUNDED, ENDED_FALL = 1, 2, 3
"""How a row that :class:`Settle` ends ended (0: it did not): its plant step failed, its
state left the declared bounds, it fell."""

_P, _I, _A = ctypes.c_void_p, ctypes.c_int64, ctypes.POINTER(ctypes.c_ubyte)


@functools.cache
def _library() -> ctypes.CDLL:
    """The compiled kernel, its functions typed (``task_kernel.c``'s signatures; an array
    is passed as :func:`_memory`)."""
    library = load_library(SOURCE)
    library.errors_of.argtypes = (_I, _I, _A, _A, _I, _A, _A)
    library.classify.argtypes = (_I, _I, _A, _A, _A, _I, _I, _A)
    library.start.argtypes = (_I, _A, _A, _A, _A, _A, _A)
    library.start.restype = ctypes.c_uint8
    library.settle.argtypes = (_P, _I, _P, _P)
    library.settle.restype = _I
    for name in ("errors_of", "classify"):
        library[name].restype = None
    return library


def _memory(array: np.ndarray) -> ctypes.c_ubyte | None:
    """A C-contiguous array as a pointer argument: a ``c_ubyte`` over its first byte (which
    ctypes passes by reference; a tenth of the cost of ``array.ctypes``), a copy's for a
    read-only array, None (NULL) for an empty one."""
    if not array.size:
        return None
    if not array.flags.writeable:
        array = array.copy()
    return ctypes.c_ubyte.from_buffer(array)


def wrap_mask(n: int, wrapped: tuple[int, ...]) -> np.ndarray:
    """The kernel's form of the wrapped states: ``(n,)`` uint8, 1 at each index of
    ``wrapped``."""
    mask = np.zeros(n, dtype=np.uint8)
    mask[list(wrapped)] = 1
    return mask


def _rows(array: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``array`` broadcast to ``shape``, C-contiguous float64 (itself where it is)."""
    if array.shape != shape:
        array = np.broadcast_to(array, shape)
    return np.ascontiguousarray(array, dtype=np.float64)


def errors_of(states: np.ndarray, set_points: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    """``states − set_points`` (broadcast, ``(..., n)``, float64), each state with ``wrap``
    (:func:`wrap_mask`) wrapped into ``[−π, π)`` as ``np.mod(e + π, 2π) − π``: a new array."""
    states = np.ascontiguousarray(states, dtype=np.float64)
    set_points = np.ascontiguousarray(set_points, dtype=np.float64)
    shape, n = states.shape, set_points.shape[-1]
    if set_points.shape == shape[-1:]:
        stride = 0  # one set point for all
    else:
        shape = np.broadcast_shapes(shape, set_points.shape)
        states, set_points, stride = _rows(states, shape), _rows(set_points, shape), n
    errors = np.empty(shape)
    k = errors.size // n if n else 0
    _library().errors_of(
        k, n, _memory(states), _memory(set_points), stride, _memory(wrap), _memory(errors)
    )
    return errors


def classify(errors: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The flags (:data:`UNSAFE`, :data:`FALLEN`, :data:`OUT_OF_BOUNDS`) of errors
    ``(..., n)``, uint8 ``(...)``: the boxes ``low``, ``high`` are ``(3, n)`` (the same for
    every error) or ``(3, ..., n)`` (each error's own), box-major."""
    errors = np.ascontiguousarray(errors, dtype=np.float64)
    n = errors.shape[-1]
    k = errors.size // n if n else 0
    if low.shape == (3, n):
        row_stride, box_stride = 0, n
    else:
        row_stride, box_stride = n, k * n
    boxes = (3, n) if row_stride == 0 else (3, *errors.shape)
    low, high = _rows(low, boxes), _rows(high, boxes)
    flags = np.empty(errors.shape[:-1], dtype=np.uint8)
    _library().classify(
        k, n, _memory(errors), _memory(low), _memory(high), row_stride, box_stride, _memory(flags)
    )
    return flags


class Start:
    """The error of one state against a task's set point and its flags, in one call (an
    episode's start: ``task_kernel.c``'s ``start``), with the task's arrays bound once.

    Args:
        set_point: ``(n,)``.
        wrap: the wrapped states (:func:`wrap_mask`).
        boxes: the task's three boxes ``(low, high)``, each ``(3, n)``.
    """

    def __init__(
        self, set_point: np.ndarray, wrap: np.ndarray, boxes: tuple[np.ndarray, np.ndarray]
    ) -> None:
        self._arrays = [
            np.array(a, dtype=dtype)
            for a, dtype in zip(
                (set_point, wrap, *boxes),
                (np.float64, np.uint8, np.float64, np.float64),
                strict=True,
            )
        ]  # own copies, kept alive
        self._n = len(set_point)
        self._memory = [_memory(a) for a in self._arrays]
        self._start = _library().start

    def __reduce__(self) -> tuple:
        """Pickled as its arrays (a task sent to a worker), bound again where it lands."""
        set_point, wrap, low, high = self._arrays
        return Start, (set_point, wrap, (low, high))

    def __call__(self, state: np.ndarray) -> tuple[np.ndarray, int]:
        """The error ``(n,)`` of ``state`` ``(n,)`` (a new array) and its flags."""
        state = np.ascontiguousarray(state, dtype=np.float64)
        error = np.empty(self._n)
        flags = self._start(self._n, _memory(state), *self._memory, _memory(error))
        return error, flags


class _Batch(ctypes.Structure):
    """``task_kernel.c``'s ``batch_t``: the addresses of a batch's arrays."""

    _fields_ = [
        ("n", _I),
        ("states", _P),
        ("set_points", _P),
        ("wrap", _P),
        ("errors", _P),
        ("low", _P),
        ("high", _P),
        ("box_stride", _I),
        ("steps", _P),
        ("episode_steps", _I),
        ("terminate_on_violation", _I),
        ("rewards", _P),
        ("violations", _P),
        ("terminated", _P),
        ("truncated", _P),
        ("ended", _P),
    ]


def _address(array: np.ndarray, dtype: type, shape: tuple[int, ...]) -> int:
    """The address of ``array``, checked to be C-contiguous of ``dtype`` and ``shape``
    (the kernel reads and writes it in place for the batch's life)."""
    if array.dtype != dtype or array.shape != shape or not array.flags.c_contiguous:
        raise ValueError(f"a C-contiguous {np.dtype(dtype)} array {shape}, not {array.shape}")
    return array.ctypes.data


class Settle:
    """The settling of a batch's rows after its plant step (``task_kernel.c``'s
    ``settle``), over the batch's arrays, which it reads and writes in place: each must
    stay the same array for the batch's life.

    Args:
        states: the plant batch's states, ``(N, n)``.
        set_points, errors: each slot's set point and current error, ``(N, n)``.
        boxes: each slot's three boxes, box-major, ``(low, high)``, each ``(3, N, n)``.
        steps: each slot's steps in its episode, ``(N,)`` int64.
        wrap: the task's wrapped states (:func:`wrap_mask`).
        episode_steps: steps before truncation.
        terminate_on_violation: a violation ends the episode.

    Attributes:
        rewards, violations, terminated, truncated, ended: ``(N,)``, entry ``j`` for the
        ``j``-th row of the last call: 1 − violation; bool; bool; bool; how the row
        ended (:data:`ENDED_FAILED` ..., 0 where it did not).
    """

    def __init__(
        self,
        states: np.ndarray,
        set_points: np.ndarray,
        errors: np.ndarray,
        boxes: tuple[np.ndarray, np.ndarray],
        steps: np.ndarray,
        wrap: np.ndarray,
        episode_steps: int,
        terminate_on_violation: bool,
    ) -> None:
        size, n = errors.shape
        self.rewards = np.zeros(size)
        self.violations, self.terminated, self.truncated = np.zeros((3, size), dtype=bool)
        self.ended = np.zeros(size, dtype=np.uint8)
        rows, boxed = (size, n), (3, size, n)
        self._arrays = (states, set_points, errors, *boxes, steps, wrap)  # kept alive
        self._batch = _Batch(
            n,
            _address(states, np.float64, rows),
            _address(set_points, np.float64, rows),
            _address(wrap, np.uint8, (n,)),
            _address(errors, np.float64, rows),
            _address(boxes[0], np.float64, boxed),
            _address(boxes[1], np.float64, boxed),
            size * n,
            _address(steps, np.int64, (size,)),
            episode_steps,
            int(terminate_on_violation),
            self.rewards.ctypes.data,
            self.violations.ctypes.data,
            self.terminated.ctypes.data,
            self.truncated.ctypes.data,
            self.ended.ctypes.data,
        )
        self._reference = ctypes.byref(self._batch)
        self._settle = _library().settle

    def __call__(self, k: int, rows: int | None, failed: int | None) -> int:
        """Settle ``k`` rows: the slots at the address ``rows`` (``(k,)`` int64; None: the
        slots ``0 .. k−1``), with the rows whose plant step failed at the address
        ``failed`` (``(k,)`` bool; None: none). Returns how many rows ended."""
        return self._settle(self._reference, k, rows, failed)
