"""The CoM PD law of the A1's controller (:mod:`benchmark.plants.a1.controller`'s module
docstring, step 1), and the controller's CoM errors and stance-MPC reference for ``k``
robots at once.

:func:`com_pd_errors`, :func:`roll_reference` and :func:`reference_states` take ``k``
robots' arrays over a leading axis and give each robot bit for bit what
:meth:`LocomotionController.com_errors
<benchmark.plants.a1.controller.LocomotionController.com_errors>` and
:meth:`~benchmark.plants.a1.controller.LocomotionController.mpc_reference` give it alone:
the same elementwise operations in the same order, and one matrix product per robot
(the vectorised tick, :mod:`benchmark.plants.a1.tick_batch`; the per-robot tick keeps its
scalar code, twice as fast for one robot).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from benchmark.plants.a1.stance_mpc import MPCSettings

COM_KP = np.array([0.1, 0.1, 100.0, 100.0, 100.0, 0.1])
COM_KD = np.array([40.0, 30.0, 10.0, 10.0, 10.0, 30.0])
ACCELERATION_LIMIT = 1.8 * np.array([10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
_LOWER_LIMIT = -ACCELERATION_LIMIT
NO_RESIDUAL = np.zeros(6)
COMMAND_RAMP = 1.0
"""The most the velocity target moves toward the command per second, m/s^2."""


def pd_acceleration(
    position_error: np.ndarray, velocity_error: np.ndarray, residual: np.ndarray
) -> np.ndarray:
    """The CoM PD's desired acceleration plus ``residual``, clipped: ``(6,)`` from the
    errors ``q* - q`` and ``dq* - dq`` (6 each: heading-frame x, y, z in m and m/s; roll,
    pitch, yaw in rad and body rates in rad/s)."""
    return np.minimum(
        np.maximum(COM_KP * position_error + COM_KD * velocity_error + residual, _LOWER_LIMIT),
        ACCELERATION_LIMIT,
    )


def com_pd_errors(
    state: Sequence,
    world_velocity: Sequence,
    reference_xy: Sequence,
    targets: tuple,
    yaw_terms: tuple,
) -> tuple[np.ndarray, np.ndarray]:
    """The CoM PD's errors ``q* - q`` and ``dq* - dq`` (``(6,)`` each, frames of
    :func:`pd_acceleration`) from the CoM ``state`` (12 entries), the trunk's world
    velocity (3), the x-y reference point (2), ``targets`` (the velocity target, m/s,
    and the desired height, m) and ``yaw_terms`` (the cosine, sine and wrapped value of
    the yaw): floats, or for ``k`` robots ``(k,)`` arrays, whose errors are ``(k, 6)``
    (bit for bit each robot's own)."""
    cos_yaw, sin_yaw, wrapped_yaw = yaw_terms
    velocity_target, desired_height = targets
    error_x = reference_xy[0] - state[0]
    error_y = reference_xy[1] - state[1]
    vx, vy, vz = world_velocity
    position = np.stack(
        [
            cos_yaw * error_x + sin_yaw * error_y,
            cos_yaw * error_y - sin_yaw * error_x,
            desired_height - state[2],
            -state[3],
            -state[4],
            -wrapped_yaw,
        ],
        axis=-1,
    )
    velocity = np.stack(
        [
            velocity_target - cos_yaw * vx - sin_yaw * vy,
            sin_yaw * vx - cos_yaw * vy,
            -vz,
            -state[9],
            -state[10],
            -state[11],
        ],
        axis=-1,
    )
    return position, velocity


def roll_reference(
    position_error: np.ndarray,
    velocity_error: np.ndarray,
    velocity_target: float | np.ndarray,
    velocity_command: float | np.ndarray,
    residual: np.ndarray,
    settings: MPCSettings,
) -> tuple[np.ndarray, np.ndarray]:
    """The CoM PD law from the errors ``(..., 6)`` (:func:`com_pd_errors`),
    plus ``residual`` ``(..., 6)`` over the first interval, rolled forward over the MPC's
    horizon as a double integrator per axis, the velocity target ``(...)`` (m/s) still
    ramping toward the command: the displacements of the CoM coordinates since now and
    the velocities (heading-frame vx, vy, vz and body rates), ``(..., N, 6)`` each."""
    dt, n = settings.interval, settings.horizon
    step = COMMAND_RAMP * dt
    shape = position_error.shape
    displacements = np.empty((*shape[:-1], n, 6))
    velocities = np.empty((*shape[:-1], n, 6))
    displacement = np.zeros(shape)
    target = np.zeros(shape)
    target[..., 0] = velocity_target
    velocity = target - velocity_error
    for k in range(n):
        a = pd_acceleration(
            position_error - displacement,
            target - velocity,
            residual if k == 0 else NO_RESIDUAL,
        )
        displacement += dt * velocity + 0.5 * dt * dt * a
        velocity += dt * a
        # the x reference point advances at the target velocity, which ramps on
        position_error[..., 0] += dt * target[..., 0]
        target[..., 0] += np.minimum(step, np.maximum(-step, velocity_command - target[..., 0]))
        displacements[..., k, :], velocities[..., k, :] = displacement, velocity
    return displacements, velocities


def reference_states(
    angles: np.ndarray,
    com: np.ndarray,
    rolled: tuple[np.ndarray, np.ndarray],
    heading: np.ndarray,
    rotation: np.ndarray,
) -> np.ndarray:
    """The MPC's reference ``x*_1 .. x*_N`` ``(..., N, 12)`` (Theta, p, w, v; world
    frame) from the trunk's roll, pitch, yaw ``(..., 3)`` and CoM ``(..., 3)`` now, the
    displacements and velocities of :func:`roll_reference`, the heading rotation
    ``(..., 2, 2)`` and the trunk's rotation ``(..., 3, 3)``."""
    displacements, velocities = rolled
    reference = np.empty((*velocities.shape[:-1], 12))
    reference[..., 0:3] = angles[..., None, :] + displacements[..., 3:6]
    reference[..., 3:5] = com[..., None, 0:2] + displacements[..., 0:2] @ heading.mT
    reference[..., 5] = com[..., None, 2] + displacements[..., 2]
    reference[..., 6:9] = velocities[..., 3:6] @ rotation.mT
    reference[..., 9:11] = velocities[..., 0:2] @ heading.mT
    reference[..., 11] = velocities[..., 2]
    return reference
