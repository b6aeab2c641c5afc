/*
 * DC motor with a cart drive (FMI 3.0 and 2.0 co-simulation): the model; fmus/common/ makes it an FMU
 * (fmu.h).
 *
 * An armature-controlled DC motor turns a belt pulley through a gear; the belt pulls the cart.
 * Inputs: the armature voltage V [V] and the cart velocity v [m/s]; outputs: the force on the
 * cart F [N] and the armature current i [A]. With gear ratio N (motor turns per pulley turn)
 * and pulley radius r [m], the motor turns at omega = N v / r [rad/s] and
 *
 *   L di/dt = V - R i - k_e omega             (armature circuit)
 *   F       = (N / r) (k_t i - b omega)       (motor torque less viscous loss, at the belt)
 *
 * with resistance R > 0, inductance L >= 0, torque constant k_t, back-EMF constant k_e and
 * viscous loss b (all >= 0). Rotor and pulley inertia are not modelled (lump their reflected
 * mass (N / r)^2 J into the cart's mass). The static gain is F / V = k_t N / (r R) at standstill.
 *
 * Integration: with the inputs held over a communication step h (zero-order hold), the current
 * is the exact solution i(t + h) = i_ss + (i(t) - i_ss) exp(-R h / L), i_ss = (V - k_e omega) / R.
 * With L = 0 the current is algebraic, i = i_ss, and both outputs follow the inputs at once
 * (direct feedthrough); with L > 0 the force still depends directly on the velocity (the
 * viscous term). An ideal force actuator is L = 0, k_e = 0, b = 0 and k_t N / (r R) = 1 N/V.
 */
#include <math.h>

#include "fmu.h"

/* ---- variables (value references must match modelDescription.xml) ----------------------- */

typedef enum {
    VR_TIME,
    VR_VOLTAGE,
    VR_VELOCITY,
    VR_FORCE,
    VR_CURRENT,
    VR_RESISTANCE,
    VR_INDUCTANCE,
    VR_TORQUE_CONSTANT,
    VR_BACK_EMF_CONSTANT,
    VR_GEAR_RATIO,
    VR_PULLEY_RADIUS,
    VR_VISCOUS_LOSS,
    VR_CURRENT0,
    N_VR
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_VOLTAGE] = {"voltage", INPUT, 0.0, ANY},
    [VR_VELOCITY] = {"velocity", INPUT, 0.0, ANY},
    [VR_FORCE] = {"force", OUTPUT, 0.0, ANY},
    [VR_CURRENT] = {"current", OUTPUT, 0.0, ANY},
    [VR_RESISTANCE] = {"resistance", TUNABLE, 1.0, POSITIVE},
    [VR_INDUCTANCE] = {"inductance", TUNABLE, 0.001, NON_NEGATIVE},
    [VR_TORQUE_CONSTANT] = {"torque_constant", TUNABLE, 0.02, NON_NEGATIVE},
    [VR_BACK_EMF_CONSTANT] = {"back_emf_constant", TUNABLE, 0.02, NON_NEGATIVE},
    [VR_GEAR_RATIO] = {"gear_ratio", TUNABLE, 5.0, POSITIVE},
    [VR_PULLEY_RADIUS] = {"pulley_radius", TUNABLE, 0.1, POSITIVE},
    [VR_VISCOUS_LOSS] = {"viscous_loss", TUNABLE, 0.0001, NON_NEGATIVE},
    [VR_CURRENT0] = {"current0", FIXED, 0.0, ANY},
};

/* ---- the motor --------------------------------------------------------------------------- */

static double motor_speed(const double *v) {
    return v[VR_GEAR_RATIO] * v[VR_VELOCITY] / v[VR_PULLEY_RADIUS];
}

static double steady_current(const double *v) {
    return (v[VR_VOLTAGE] - v[VR_BACK_EMF_CONSTANT] * motor_speed(v)) / v[VR_RESISTANCE];
}

/* The armature current now: the state, or with L = 0 the algebraic current of the inputs. */
static double current(const double *v) {
    return v[VR_INDUCTANCE] > 0.0 ? v[VR_CURRENT] : steady_current(v);
}

static double force(const double *v) {
    return v[VR_GEAR_RATIO] / v[VR_PULLEY_RADIUS] *
           (v[VR_TORQUE_CONSTANT] * current(v) - v[VR_VISCOUS_LOSS] * motor_speed(v));
}

/* Exit from initialization: the current from its start value. */
static void initialize(double *v) { v[VR_CURRENT] = v[VR_CURRENT0]; }

/* The outputs from the inputs as they are now (direct feedthrough). */
static void evaluate(double *v) {
    v[VR_FORCE] = force(v);
    v[VR_CURRENT] = current(v);
}

/* value[VR_CURRENT] is the current state (used when L > 0); value[VR_FORCE] is not kept up to
 * date: outputs are computed when read (evaluate). */
static Status step(const Instance *inst, double *v, double t, double h) {
    const double target = steady_current(v);
    double i = target;
    if (v[VR_INDUCTANCE] > 0.0) {
        /* i + (i_ss - i)(1 - exp(-R h / L)), with expm1 for small R h / L */
        i = v[VR_CURRENT] -
            (target - v[VR_CURRENT]) * expm1(-v[VR_RESISTANCE] * h / v[VR_INDUCTANCE]);
    }
    if (!isfinite(i)) {
        log_error(inst, "non-finite current at t = %.17g (voltage %g, velocity %g)", t + h,
                  v[VR_VOLTAGE], v[VR_VELOCITY]);
        return STATUS_ERROR;
    }
    v[VR_CURRENT] = i;
    return STATUS_OK;
}

const Model MODEL = {
    .name = "DCMotor",
    .instantiation_token = "{6a0f1d3e-93c4-4b8e-a51d-2f7c9e04b6d8}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = NULL,
    .initialize = initialize,
    .evaluate = evaluate,
    .step = step,
};
