/*
 * Quarter-car active suspension FMU (FMI 3.0 and 2.0 co-simulation): the model;
 * fmus/common/ makes it an FMU (fmu.h).
 *
 * Model: the two-mass quarter car (sprung mass m_s: a quarter of the body; unsprung mass
 * m_u: wheel, tyre, hub), linear suspension spring k_s and damper b_s between them, the
 * tyre a linear spring k_t and damper b_t to the road, and an actuator force u between the
 * masses (positive pushes the body up and the wheel down), saturated at +-force_limit.
 * Coordinates are deviations from the static equilibrium under gravity, so gravity
 * cancels. With z_s, z_u, z_r the body, wheel and road heights, the states are
 *
 *   x1 = z_s - z_u   suspension deflection (rattle space used) [m]
 *   x2 = dz_s/dt     sprung-mass velocity [m/s]
 *   x3 = z_u - z_r   tyre deflection [m]
 *   x4 = dz_u/dt     unsprung-mass velocity [m/s]
 *
 * and the inputs the force u [N] and the road's vertical velocity w = dz_r/dt [m/s] (the
 * road profile as a disturbance: an ISO 8608 road with waviness 2 has a white road
 * velocity, so a road is a sequence of w). With u_sat = clamp(u, -force_limit, force_limit):
 *
 *   dx1/dt = x2 - x4
 *   dx2/dt = (-k_s x1 - b_s (x2 - x4) + u_sat) / m_s
 *   dx3/dt = x4 - w
 *   dx4/dt = ( k_s x1 + b_s (x2 - x4) - k_t x3 - b_t (x4 - w) - u_sat) / m_u
 *
 * the standard state choice (e.g. Hrovat, "Survey of advanced suspension developments and
 * related optimal control applications", Automatica 33(10), 1997; Rajamani, "Vehicle
 * Dynamics and Control", 2nd ed., 2012, the chapters on automotive suspensions).
 *
 * Parameter defaults: m_s = 290 kg, m_u = 59 kg, k_s = 16812 N/m, b_s = 1000 N s/m,
 * k_t = 190000 N/m, the linear part of the quarter car of Lin and Kanellakopoulos,
 * "Nonlinear design of active suspensions", IEEE Control Systems Magazine 17(3), 1997
 * (body mode about 1.2 Hz, wheel hop about 9.4 Hz, typical of a passenger car). That set
 * neglects tyre damping: b_t = 0 by default (settable). force_limit = 2500 N is this
 * benchmark's choice, about the static corner load m_s g = 2845 N.
 *
 * Integration: fixed-step RK4; fmi3DoStep(t, h) takes n = ceil(h / solver_step - 1e-9)
 * equal substeps of h / n, so it ends exactly at t + h. Inputs are held constant over the
 * step (zero-order hold), so the exact solution is the matrix exponential of the linear
 * system; the default solver_step (2e-4 s, 50 substeps per 10 ms period) keeps RK4 within
 * about 2e-10 of it per period (tests/test_quarter_car_fmu.py). A step that produces a
 * non-finite state fails (fmi3Error) and leaves the state at the start of the step.
 */
#include <math.h>

#include "fmu.h"

/* ---- variables (value references must match modelDescription.xml) ------------------------ */

typedef enum {
    VR_TIME = 0,
    VR_FORCE = 1,
    VR_ROAD_VELOCITY = 2,
    VR_SUSPENSION_DEFLECTION = 3,
    VR_SPRUNG_VELOCITY = 4,
    VR_TYRE_DEFLECTION = 5,
    VR_UNSPRUNG_VELOCITY = 6,
    VR_SPRUNG_MASS = 7,
    VR_UNSPRUNG_MASS = 8,
    VR_SUSPENSION_STIFFNESS = 9,
    VR_SUSPENSION_DAMPING = 10,
    VR_TYRE_STIFFNESS = 11,
    VR_TYRE_DAMPING = 12,
    VR_FORCE_LIMIT = 13,
    VR_SOLVER_STEP = 14,
    VR_SUSPENSION_DEFLECTION0 = 15,
    VR_SPRUNG_VELOCITY0 = 16,
    VR_TYRE_DEFLECTION0 = 17,
    VR_UNSPRUNG_VELOCITY0 = 18,
    N_VR = 19
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_FORCE] = {"force", INPUT, 0.0, ANY},
    [VR_ROAD_VELOCITY] = {"road_velocity", INPUT, 0.0, ANY},
    [VR_SUSPENSION_DEFLECTION] = {"suspension_deflection", OUTPUT, 0.0, ANY},
    [VR_SPRUNG_VELOCITY] = {"sprung_velocity", OUTPUT, 0.0, ANY},
    [VR_TYRE_DEFLECTION] = {"tyre_deflection", OUTPUT, 0.0, ANY},
    [VR_UNSPRUNG_VELOCITY] = {"unsprung_velocity", OUTPUT, 0.0, ANY},
    [VR_SPRUNG_MASS] = {"sprung_mass", TUNABLE, 290.0, POSITIVE},
    [VR_UNSPRUNG_MASS] = {"unsprung_mass", TUNABLE, 59.0, POSITIVE},
    [VR_SUSPENSION_STIFFNESS] = {"suspension_stiffness", TUNABLE, 16812.0, NON_NEGATIVE},
    [VR_SUSPENSION_DAMPING] = {"suspension_damping", TUNABLE, 1000.0, NON_NEGATIVE},
    [VR_TYRE_STIFFNESS] = {"tyre_stiffness", TUNABLE, 190000.0, POSITIVE},
    [VR_TYRE_DAMPING] = {"tyre_damping", TUNABLE, 0.0, NON_NEGATIVE},
    [VR_FORCE_LIMIT] = {"force_limit", TUNABLE, 2500.0, NON_NEGATIVE},
    [VR_SOLVER_STEP] = {"solver_step", TUNABLE, 2e-4, POSITIVE},
    [VR_SUSPENSION_DEFLECTION0] = {"suspension_deflection0", FIXED, 0.0, ANY},
    [VR_SPRUNG_VELOCITY0] = {"sprung_velocity0", FIXED, 0.0, ANY},
    [VR_TYRE_DEFLECTION0] = {"tyre_deflection0", FIXED, 0.0, ANY},
    [VR_UNSPRUNG_VELOCITY0] = {"unsprung_velocity0", FIXED, 0.0, ANY},
};

/* State vector order: the four outputs VR_SUSPENSION_DEFLECTION .. VR_UNSPRUNG_VELOCITY,
 * set from VR_SUSPENSION_DEFLECTION0 .. at initialization. */
enum { N_STATES = 4 };

static void initialize(double *v) {
    for (int i = 0; i < N_STATES; i++) v[VR_SUSPENSION_DEFLECTION + i] = v[VR_SUSPENSION_DEFLECTION0 + i];
}

/* ---- dynamics ---------------------------------------------------------------------------- */

/* The step's held inputs and parameters. */
typedef struct {
    double m_s, m_u, k_s, b_s, k_t, b_t, force, road_velocity;
} Held;

/* ds = d/dt [x1, x2, x3, x4] for state s (the equations at the top of this file). */
static void derivatives(const Held *p, const double s[N_STATES], double ds[N_STATES]) {
    const double relative_velocity = s[1] - s[3];
    const double suspension_force = p->k_s * s[0] + p->b_s * relative_velocity - p->force;
    const double tyre_force = p->k_t * s[2] + p->b_t * (s[3] - p->road_velocity);
    ds[0] = relative_velocity;
    ds[1] = -suspension_force / p->m_s;
    ds[2] = s[3] - p->road_velocity;
    ds[3] = (suspension_force - tyre_force) / p->m_u;
}

/* One classical RK4 substep of dt on s. */
static void rk4_substep(const Held *p, double s[N_STATES], double dt) {
    double k[4][N_STATES], stage[N_STATES];
    static const double advance[3] = {0.5, 0.5, 1.0};
    derivatives(p, s, k[0]);
    for (int j = 0; j < 3; j++) {
        for (int i = 0; i < N_STATES; i++) stage[i] = s[i] + advance[j] * dt * k[j][i];
        derivatives(p, stage, k[j + 1]);
    }
    for (int i = 0; i < N_STATES; i++)
        s[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
}

/* Integrates v's states over [t, t + h] (see the top of this file); on a non-finite state,
 * logs and leaves v as it was. */
static Status step(const Instance *inst, double *v, double t, double h) {
    const long n = substep_count(inst, v[VR_SOLVER_STEP], h);
    if (n == 0) return STATUS_ERROR;
    const double dt = h / (double)n;
    const double limit = v[VR_FORCE_LIMIT];
    const Held held = {
        .m_s = v[VR_SPRUNG_MASS],
        .m_u = v[VR_UNSPRUNG_MASS],
        .k_s = v[VR_SUSPENSION_STIFFNESS],
        .b_s = v[VR_SUSPENSION_DAMPING],
        .k_t = v[VR_TYRE_STIFFNESS],
        .b_t = v[VR_TYRE_DAMPING],
        .force = fmin(fmax(v[VR_FORCE], -limit), limit),
        .road_velocity = v[VR_ROAD_VELOCITY],
    };

    double s[N_STATES];
    for (int i = 0; i < N_STATES; i++) s[i] = v[VR_SUSPENSION_DEFLECTION + i];
    for (long k = 0; k < n; k++) rk4_substep(&held, s, dt);
    if (check_finite_states(inst, VR_SUSPENSION_DEFLECTION, N_STATES, s, t + h, t))
        return STATUS_ERROR;
    for (int i = 0; i < N_STATES; i++) v[VR_SUSPENSION_DEFLECTION + i] = s[i];
    return STATUS_OK;
}

const Model MODEL = {
    .name = "QuarterCar",
    .instantiation_token = "{5b0f4a8e-3c9d-4e61-9a27-8d1e6c2f7b40}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = NULL,
    .initialize = initialize,
    .evaluate = NULL,
    .step = step,
};
