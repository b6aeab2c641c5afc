/*
 * Cart-pole FMU (FMI 3.0 co-simulation): the model; fmus/common/ makes it an FMU (fmu.h).
 *
 * Dynamics: Barto/Florian cart-pole with the 4/3 factor, cart friction force
 * -friction_cart * x_dot and pole friction torque term -friction_pole * theta_dot / (m_p l_half),
 * l_half = length_pole / 2, theta = 0 upright (not wrapped):
 *
 *   M          = m_c + m_p
 *   temp       = (u + m_p l_half theta_dot^2 sin(theta) - friction_cart x_dot) / M
 *   theta_ddot = (g sin(theta) - cos(theta) temp - friction_pole theta_dot / (m_p l_half))
 *                / (l_half (4/3 - m_p cos^2(theta) / M))
 *   x_ddot     = temp - m_p l_half theta_ddot cos(theta) / M
 *   x_ddot += dist_x_acc,  theta_ddot += dist_theta_acc
 *
 * Integration (parameter integrator): 0, the default, is fixed-step RK4: fmi3DoStep(t, h) takes
 * n = ceil(h / solver_step - 1e-9) equal substeps of h / n, so it ends exactly at t + h.
 * 1 is one explicit Euler step of h, s += h * f(s), the integrator of the authors' code
 * (METHOD §8), for reproducing their runs; solver_step is then unused. Inputs are held
 * constant over the step (zero-order hold). A step that produces a non-finite state fails
 * (fmi3Error) and leaves the state at the start of the step.
 */
#include <math.h>

#include "fmu.h"

/* ---- variables (value references must match modelDescription.xml) ------------------------ */

typedef enum {
    VR_TIME = 0,
    VR_FORCE = 1,
    VR_DIST_X_ACC = 2,
    VR_DIST_THETA_ACC = 3,
    VR_X = 4,
    VR_X_DOT = 5,
    VR_THETA = 6,
    VR_THETA_DOT = 7,
    VR_MASS_CART = 8,
    VR_MASS_POLE = 9,
    VR_LENGTH_POLE = 10,
    VR_FRICTION_CART = 11,
    VR_FRICTION_POLE = 12,
    VR_GRAVITY = 13,
    VR_SOLVER_STEP = 14,
    VR_X0 = 15,
    VR_X_DOT0 = 16,
    VR_THETA0 = 17,
    VR_THETA_DOT0 = 18,
    VR_INTEGRATOR = 19,
    N_VR = 20
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_FORCE] = {"force", INPUT, 0.0, ANY},
    [VR_DIST_X_ACC] = {"dist_x_acc", INPUT, 0.0, ANY},
    [VR_DIST_THETA_ACC] = {"dist_theta_acc", INPUT, 0.0, ANY},
    [VR_X] = {"x", OUTPUT, 0.0, ANY},
    [VR_X_DOT] = {"x_dot", OUTPUT, 0.0, ANY},
    [VR_THETA] = {"theta", OUTPUT, 0.0, ANY},
    [VR_THETA_DOT] = {"theta_dot", OUTPUT, 0.0, ANY},
    [VR_MASS_CART] = {"mass_cart", TUNABLE, 0.94, POSITIVE},
    [VR_MASS_POLE] = {"mass_pole", TUNABLE, 0.23, POSITIVE},
    [VR_LENGTH_POLE] = {"length_pole", TUNABLE, 0.64, POSITIVE},
    [VR_FRICTION_CART] = {"friction_cart", TUNABLE, 5.0, NON_NEGATIVE},
    [VR_FRICTION_POLE] = {"friction_pole", TUNABLE, 0.0011, NON_NEGATIVE},
    [VR_GRAVITY] = {"gravity", TUNABLE, 9.8, ANY},
    [VR_SOLVER_STEP] = {"solver_step", TUNABLE, 1.0 / 300.0, POSITIVE},
    [VR_X0] = {"x0", FIXED, 0.0, ANY},
    [VR_X_DOT0] = {"x_dot0", FIXED, 0.0, ANY},
    [VR_THETA0] = {"theta0", FIXED, 0.0, ANY},
    [VR_THETA_DOT0] = {"theta_dot0", FIXED, 0.0, ANY},
    [VR_INTEGRATOR] = {"integrator", TUNABLE, 0.0, ANY},
};

enum { INTEGRATOR_RK4 = 0, INTEGRATOR_EULER = 1 };

/* State vector order: x, x_dot, theta, theta_dot (VR_X .. VR_THETA_DOT, from VR_X0 .. at init). */
enum { N_STATES = 4 };

static Status check(const Instance *inst, const double *v) {
    if (v[VR_INTEGRATOR] != INTEGRATOR_RK4 && v[VR_INTEGRATOR] != INTEGRATOR_EULER) {
        log_error(inst, "parameter integrator = %g must be 0 (RK4) or 1 (explicit Euler)",
                  v[VR_INTEGRATOR]);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

static void initialize(double *v) {
    for (int i = 0; i < N_STATES; i++) v[VR_X + i] = v[VR_X0 + i];
}

/* ---- dynamics ---------------------------------------------------------------------------- */
/* ds = d/dt [x, x_dot, theta, theta_dot] for state s, with parameters and inputs from v. */
static void derivatives(const double *v, const double s[N_STATES], double ds[N_STATES]) {
    const double m_c = v[VR_MASS_CART], m_p = v[VR_MASS_POLE], g = v[VR_GRAVITY];
    const double l_half = 0.5 * v[VR_LENGTH_POLE];
    const double total_mass = m_c + m_p;
    const double x_dot = s[1], theta = s[2], theta_dot = s[3];
    const double sin_t = sin(theta), cos_t = cos(theta);

    const double temp = (v[VR_FORCE] + m_p * l_half * theta_dot * theta_dot * sin_t -
                         v[VR_FRICTION_CART] * x_dot) / total_mass;
    double theta_ddot =
        (g * sin_t - cos_t * temp - v[VR_FRICTION_POLE] * theta_dot / (m_p * l_half)) /
        (l_half * (4.0 / 3.0 - m_p * cos_t * cos_t / total_mass));
    double x_ddot = temp - m_p * l_half * theta_ddot * cos_t / total_mass;
    x_ddot += v[VR_DIST_X_ACC];
    theta_ddot += v[VR_DIST_THETA_ACC];

    ds[0] = x_dot;
    ds[1] = x_ddot;
    ds[2] = theta_dot;
    ds[3] = theta_ddot;
}

static void euler_step(const double *v, double s[N_STATES], double dt) {
    double ds[N_STATES];
    derivatives(v, s, ds);
    for (int i = 0; i < N_STATES; i++) s[i] += dt * ds[i];
}

static void rk4_step(const double *v, double s[N_STATES], double dt) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], tmp[N_STATES];
    derivatives(v, s, k1);
    for (int i = 0; i < N_STATES; i++) tmp[i] = s[i] + 0.5 * dt * k1[i];
    derivatives(v, tmp, k2);
    for (int i = 0; i < N_STATES; i++) tmp[i] = s[i] + 0.5 * dt * k2[i];
    derivatives(v, tmp, k3);
    for (int i = 0; i < N_STATES; i++) tmp[i] = s[i] + dt * k3[i];
    derivatives(v, tmp, k4);
    for (int i = 0; i < N_STATES; i++)
        s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* Integrates v's states over [t, t + h] (see the top of this file); on a non-finite state,
 * logs and leaves v as it was. */
static Status step(const Instance *inst, double *v, double t, double h) {
    const int euler = v[VR_INTEGRATOR] == INTEGRATOR_EULER;
    const long n = euler ? 1 : substep_count(inst, v[VR_SOLVER_STEP], h);
    if (n == 0) return STATUS_ERROR;
    const double dt = h / (double)n;

    double s[N_STATES];
    for (int i = 0; i < N_STATES; i++) s[i] = v[VR_X + i];
    for (long k = 0; k < n; k++) {
        if (euler)
            euler_step(v, s, dt);
        else
            rk4_step(v, s, dt);
        if (check_finite_states(inst, VR_X, N_STATES, s, t + (double)(k + 1) * dt, t))
            return STATUS_ERROR;
    }
    for (int i = 0; i < N_STATES; i++) v[VR_X + i] = s[i];
    return STATUS_OK;
}

const Model MODEL = {
    .name = "CartPole",
    .instantiation_token = "{bd42c2a0-a85f-4c7f-b878-737b9ac9944e}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = check,
    .initialize = initialize,
    .evaluate = NULL,
    .step = step,
};
