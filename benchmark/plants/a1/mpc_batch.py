"""The stance MPC's QPs of many robots at once, bit for bit each robot's own.

:func:`mpc_problems` builds :meth:`StanceMPC.problem
<benchmark.plants.a1.stance_mpc.StanceMPC.problem>` for robots whose solves fall on the
same tick (every MPC interval, on every robot of a batch), with NumPy over a leading
robot axis: the robots with as many stance-foot variables are one stack. Every entry is
made by the operations the per-robot build makes, in its order: the elementwise ones
alike, and each matrix product as one product per robot of a stack (NumPy's ``matmul``
of stacked operands multiplies each pair of matrices as it multiplies one pair; checked
by ``tests/test_a1_tick_batch.py`` on the resulting trajectories). The QPs are then
solved robot by robot (their active sets differ).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from benchmark.plants.a1.stance_mpc import MPCInputs, MPCProblem, StanceMPC, yaw_rotation


def mpc_problems(mpcs: Sequence[StanceMPC], inputs: Sequence[MPCInputs]) -> list[MPCProblem]:
    """The QP of each robot's MPC ``mpcs[i]`` from its ``inputs[i]``; the robots' MPCs
    share a mass, an inertia and settings (one plant's robots), else each is built by
    its own MPC."""
    first = mpcs[0]
    if any(
        m.mass != first.mass
        or m.settings != first.settings
        or not np.array_equal(m.inertia_inv, first.inertia_inv)
        for m in mpcs
    ):
        return [m.problem(x) for m, x in zip(mpcs, inputs, strict=True)]
    pairs = [np.argwhere(x.contact) for x in inputs]
    problems: list[MPCProblem | None] = [None] * len(inputs)
    for size in sorted({len(p) for p in pairs}):
        rows = [i for i, p in enumerate(pairs) if len(p) == size]
        stacked = _stacked_problems(
            first, [inputs[i] for i in rows], np.array([pairs[i] for i in rows])
        )
        for i, (H, c) in zip(rows, stacked, strict=True):
            G, h = mpcs[i].constraints(len(c))
            problems[i] = (H, c, G, h, pairs[i])
    return problems


def _stacked_problems(
    mpc: StanceMPC, inputs: Sequence[MPCInputs], pairs: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(H, c)`` of the robots ``inputs`` of ``J`` variable blocks each (``pairs``
    ``(g, J, 2)``), as :meth:`StanceMPC.problem` builds them."""
    g, j = pairs.shape[:2]
    dt, m = mpc.settings.interval, mpc.mass
    state = np.array([x.state for x in inputs])
    reference = np.array([x.reference for x in inputs])
    rotation = np.array([x.rotation for x in inputs])
    feet = np.array([x.feet for x in inputs])
    robot = np.arange(g)[:, None]
    com = np.concatenate([state[:, None, 3:6], reference[:, :-1, 3:6]], axis=1)
    relative = feet[robot, pairs[..., 0], pairs[..., 1]] - com[robot, pairs[..., 0]]
    inertia_inv = rotation @ mpc.inertia_inv @ rotation.mT
    skew = np.zeros((g, j, 3, 3))
    skew[..., 0, 1], skew[..., 0, 2] = -relative[..., 2], relative[..., 1]
    skew[..., 1, 0], skew[..., 1, 2] = relative[..., 2], -relative[..., 0]
    skew[..., 2, 0], skew[..., 2, 1] = -relative[..., 1], relative[..., 0]
    moment = inertia_inv[:, None] @ skew  # (g, J, 3, 3): M_j
    yaw = np.array([yaw_rotation(x.state[2]) for x in inputs])
    turned = yaw.mT[:, None] @ moment  # T_j
    lag = mpc.lag[:, pairs[..., 0]].transpose(1, 0, 2)  # (g, N, J)
    acts = lag > 0
    c1 = dt * acts
    c2 = dt * dt * (lag - 0.5) * acts
    w_angle, w_position, w_rate, w_velocity = mpc.group_weights
    s1, s2 = c1.mT @ c1, c2.mT @ c2
    turned_row = turned.transpose(0, 2, 1, 3).reshape(g, 3, 3 * j)
    moment_row = moment.transpose(0, 2, 1, 3).reshape(g, 3, 3 * j)
    angular = s2[:, :, None, :, None] * (turned_row.mT @ (w_angle[:, None] * turned_row)).reshape(
        g, j, 3, j, 3
    )
    angular += s1[:, :, None, :, None] * (moment_row.mT @ (w_rate[:, None] * moment_row)).reshape(
        g, j, 3, j, 3
    )
    diagonal = np.arange(3)
    angular[:, :, diagonal, :, diagonal] += (
        w_position[:, None, None, None] * s2 + w_velocity[:, None, None, None] * s1
    ) / m**2
    H = angular.reshape(g, 3 * j, 3 * j)
    every = np.arange(3 * j)
    H[:, every, every] += mpc.settings.force_weight
    error = np.array([mpc.free_response(x.state) for x in inputs]) - reference
    c = np.einsum("gjrc,gjr->gjc", turned, c2.mT @ (w_angle * error[:, :, 0:3]))
    c += c2.mT @ (w_position * error[:, :, 3:6]) / m
    c += np.einsum("gjrc,gjr->gjc", moment, c1.mT @ (w_rate * error[:, :, 6:9]))
    c += c1.mT @ (w_velocity * error[:, :, 9:12]) / m
    return list(zip(H, c.reshape(g, 3 * j), strict=True))
