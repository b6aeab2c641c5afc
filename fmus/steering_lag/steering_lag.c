/*
 * Steering actuator lag (FMI 3.0 and 2.0 co-simulation): the model; fmus/common/ makes it an
 * FMU (fmu.h).
 *
 * A first-order lag between the commanded and the actual front road-wheel angle, the usual
 * model of a steering actuator (an electric power-steering motor under position control):
 *
 *   tau d delta / dt = u - delta
 *
 * Input: the commanded angle u [rad]; output: the road-wheel angle delta [rad], a state (no
 * direct feedthrough: the output does not depend on the input at the same instant).
 * Parameters: time_constant tau = 0.1 s by default (> 0); delta0, the initial angle [rad].
 * The default is an assumption of the order of a power-steering actuator's bandwidth
 * (1 / (2 pi tau) = 1.6 Hz), not a measured value; a scenario sets its own.
 *
 * Integration: with the input held over a communication step h (zero-order hold), the exact
 * solution delta(t + h) = u + (delta(t) - u) exp(-h / tau), with expm1 for small h / tau.
 */
#include <math.h>

#include "fmu.h"

/* ---- variables (value references must match modelDescription.xml) ----------------------- */

typedef enum {
    VR_TIME,
    VR_COMMAND,
    VR_ANGLE,
    VR_TIME_CONSTANT,
    VR_ANGLE0,
    N_VR
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_COMMAND] = {"command", INPUT, 0.0, ANY},
    [VR_ANGLE] = {"angle", OUTPUT, 0.0, ANY},
    [VR_TIME_CONSTANT] = {"time_constant", TUNABLE, 0.1, POSITIVE},
    [VR_ANGLE0] = {"angle0", FIXED, 0.0, ANY},
};

/* Exit from initialization: the angle from its start value. */
static void initialize(double *v) { v[VR_ANGLE] = v[VR_ANGLE0]; }

static Status step(const Instance *inst, double *v, double t, double h) {
    /* delta + (u - delta)(1 - exp(-h / tau)) */
    const double angle =
        v[VR_ANGLE] - (v[VR_COMMAND] - v[VR_ANGLE]) * expm1(-h / v[VR_TIME_CONSTANT]);
    if (!isfinite(angle)) {
        log_error(inst, "non-finite angle at t = %.17g (command %g)", t + h, v[VR_COMMAND]);
        return STATUS_ERROR;
    }
    v[VR_ANGLE] = angle;
    return STATUS_OK;
}

const Model MODEL = {
    .name = "SteeringLag",
    .instantiation_token = "{3c9e58a1-7d24-4f0b-b6e2-91a4d07c5f13}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = NULL,
    .initialize = initialize,
    .evaluate = NULL,
    .step = step,
};
