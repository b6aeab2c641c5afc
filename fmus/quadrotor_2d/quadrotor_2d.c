/*
 * Planar quadrotor FMU (FMI 3.0 and 2.0 co-simulation) in a horizontal wind: the model;
 * fmus/common/ makes it an FMU (fmu.h).
 *
 * Model: the planar (2-D) quadrotor of safe-control-gym (utiasDSL/safe-control-gym,
 * safe_control_gym/envs/gym_pybullet_drones/quadrotor.py, QuadType.TWO_D; Yuan et al.,
 * "safe-control-gym", IEEE RA-L 7(4), 2022): a rigid body in the vertical y-z plane, pitched
 * by phi, lifted by two thrusts T_1, T_2 (each the pair of an X-frame Crazyflie's four
 * rotors on one side, T_1 at +y and T_2 at -y, a lever arm of L / sqrt(2) about the pitch
 * axis). Its payload m_p is a
 * point mass at the centre of gravity, so it adds to the mass, not to the inertia. The wind
 * w blows along y; the air resists the drone's motion relative to it with a linear drag
 * k_d (the drag of gym-pybullet-drones, -drag_coeff_xy * (sum of rotor speeds) * velocity,
 * with the rotor speeds held at hover), horizontally only. With M = m + m_p:
 *
 *   T_i = clamp(hover_thrust + u_i, 0, max_thrust)      i = 1, 2
 *   d y / dt      = v_y
 *   d v_y / dt    = ((T_1 + T_2) sin(phi) + k_d (w - v_y)) / M
 *   d z / dt      = v_z
 *   d v_z / dt    = (T_1 + T_2) cos(phi) / M - g
 *   d phi / dt    = q
 *   d q / dt      = L (T_2 - T_1) / (sqrt(2) I_yy)
 *
 * States: y, z [m] (the position from the hover point; there is no ground: the plant's
 * failure box ends an episode first), v_y, v_z [m/s], pitch phi [rad] (positive tilts the
 * thrust towards +y) and pitch rate q [rad/s]. Inputs: u_1, u_2 [N], the thrust commands
 * relative to the trim hover_thrust (safe-control-gym's normalised action is likewise
 * centred on the hover thrust), and the wind velocity w [m/s]. Each rotor's thrust is
 * non-negative and at most max_thrust. hover_thrust is a parameter, the nominal m g / 2:
 * a payload does not change it, so a controller must find the extra thrust itself.
 *
 * Parameters and their sources (defaults): the Crazyflie 2.x of safe-control-gym's
 * cf2x.urdf (safe_control_gym/envs/gym_pybullet_drones/assets/cf2x.urdf, read from the
 * stored repository): mass m = 0.027 kg, arm length L = 0.0397 m, pitch inertia
 * I_yy = 1.4e-5 kg m^2, thrust-to-weight ratio 2.25, so max_thrust = 2.25 m g / 2 =
 * 0.29798 N per side; hover_thrust = m g / 2 = 0.132435 N; drag k_d = 5.6e-3 N s/m:
 * drag_coeff_xy = 9.1785e-7 kg/rad times the four rotors' hover speed 4 x 1516 rad/s, the
 * speed at which kf = 3.16e-10 N/rpm^2 gives m g / 4 per rotor; payload m_p = 0 kg;
 * gravity g = 9.81 m/s^2; solver_step 0.001 s (20 RK4 substeps per 20 ms control period).
 * Every parameter must be finite, and > 0 or >= 0 as its bound says (fmu.c refuses others);
 * the plant file (benchmark/plants/quadrotor_2d/plant.yaml) declares the ranges a scenario
 * may set.
 *
 * Integration: fixed-step RK4; a step of h from t (fmi3DoStep, fmi2DoStep) takes
 * n = ceil(h / solver_step - 1e-9) equal substeps of h / n, so it ends exactly at t + h.
 * Inputs are held constant over the step (zero-order hold). A step that produces a
 * non-finite state fails (an error status) and leaves the state at the start of the step.
 */
#include <math.h>

#include "fmu.h"

/* ---- variables (value references must match modelDescription.xml) ------------------------ */

typedef enum {
    VR_TIME = 0,
    VR_THRUST1_OFFSET = 1,
    VR_THRUST2_OFFSET = 2,
    VR_WIND_VELOCITY = 3,
    VR_POSITION_Y = 4,
    VR_VELOCITY_Y = 5,
    VR_POSITION_Z = 6,
    VR_VELOCITY_Z = 7,
    VR_PITCH = 8,
    VR_PITCH_RATE = 9,
    VR_MASS = 10,
    VR_PAYLOAD_MASS = 11,
    VR_ARM_LENGTH = 12,
    VR_PITCH_INERTIA = 13,
    VR_HOVER_THRUST = 14,
    VR_MAX_THRUST = 15,
    VR_DRAG_COEFFICIENT = 16,
    VR_GRAVITY = 17,
    VR_SOLVER_STEP = 18,
    VR_POSITION_Y0 = 19,
    VR_VELOCITY_Y0 = 20,
    VR_POSITION_Z0 = 21,
    VR_VELOCITY_Z0 = 22,
    VR_PITCH0 = 23,
    VR_PITCH_RATE0 = 24,
    N_VR = 25
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_THRUST1_OFFSET] = {"thrust1_offset", INPUT, 0.0, ANY},
    [VR_THRUST2_OFFSET] = {"thrust2_offset", INPUT, 0.0, ANY},
    [VR_WIND_VELOCITY] = {"wind_velocity", INPUT, 0.0, ANY},
    [VR_POSITION_Y] = {"position_y", OUTPUT, 0.0, ANY},
    [VR_VELOCITY_Y] = {"velocity_y", OUTPUT, 0.0, ANY},
    [VR_POSITION_Z] = {"position_z", OUTPUT, 0.0, ANY},
    [VR_VELOCITY_Z] = {"velocity_z", OUTPUT, 0.0, ANY},
    [VR_PITCH] = {"pitch", OUTPUT, 0.0, ANY},
    [VR_PITCH_RATE] = {"pitch_rate", OUTPUT, 0.0, ANY},
    [VR_MASS] = {"mass", TUNABLE, 0.027, POSITIVE},
    [VR_PAYLOAD_MASS] = {"payload_mass", TUNABLE, 0.0, NON_NEGATIVE},
    [VR_ARM_LENGTH] = {"arm_length", TUNABLE, 0.0397, POSITIVE},
    [VR_PITCH_INERTIA] = {"pitch_inertia", TUNABLE, 1.4e-5, POSITIVE},
    [VR_HOVER_THRUST] = {"hover_thrust", TUNABLE, 0.132435, NON_NEGATIVE},
    [VR_MAX_THRUST] = {"max_thrust", TUNABLE, 0.29798, NON_NEGATIVE},
    [VR_DRAG_COEFFICIENT] = {"drag_coefficient", TUNABLE, 5.6e-3, NON_NEGATIVE},
    [VR_GRAVITY] = {"gravity", TUNABLE, 9.81, NON_NEGATIVE},
    [VR_SOLVER_STEP] = {"solver_step", TUNABLE, 0.001, POSITIVE},
    [VR_POSITION_Y0] = {"position_y0", FIXED, 0.0, ANY},
    [VR_VELOCITY_Y0] = {"velocity_y0", FIXED, 0.0, ANY},
    [VR_POSITION_Z0] = {"position_z0", FIXED, 0.0, ANY},
    [VR_VELOCITY_Z0] = {"velocity_z0", FIXED, 0.0, ANY},
    [VR_PITCH0] = {"pitch0", FIXED, 0.0, ANY},
    [VR_PITCH_RATE0] = {"pitch_rate0", FIXED, 0.0, ANY},
};

/* State vector order: y, v_y, z, v_z, phi, q (VR_POSITION_Y .., from VR_POSITION_Y0 ..). */
enum { N_STATES = 6 };

static void initialize(double *v) {
    for (int i = 0; i < N_STATES; i++) v[VR_POSITION_Y + i] = v[VR_POSITION_Y0 + i];
}

/* ---- dynamics ---------------------------------------------------------------------------- */

/* The step's held inputs and parameters. */
typedef struct {
    double total_mass, thrust1, thrust2, lever_over_inertia, drag, wind, gravity;
} Held;

/* ds = d/dt [y, v_y, z, v_z, phi, q] for state s (the equations at the top of this file). */
static void derivatives(const Held *p, const double s[N_STATES], double ds[N_STATES]) {
    const double thrust = p->thrust1 + p->thrust2;
    ds[0] = s[1];
    ds[1] = (thrust * sin(s[4]) + p->drag * (p->wind - s[1])) / p->total_mass;
    ds[2] = s[3];
    ds[3] = thrust * cos(s[4]) / p->total_mass - p->gravity;
    ds[4] = s[5];
    ds[5] = p->lever_over_inertia * (p->thrust2 - p->thrust1);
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

/* A rotor's thrust [N]: the trim plus the command, kept in [0, max_thrust]. */
static double rotor_thrust(const double *v, double offset) {
    return fmin(fmax(v[VR_HOVER_THRUST] + offset, 0.0), v[VR_MAX_THRUST]);
}

/* Integrates v's states over [t, t + h] (see the top of this file); on a non-finite state,
 * logs and leaves v as it was. */
static Status step(const Instance *inst, double *v, double t, double h) {
    const long n = substep_count(inst, v[VR_SOLVER_STEP], h);
    if (n == 0) return STATUS_ERROR;
    const double dt = h / (double)n;
    const Held held = {
        .total_mass = v[VR_MASS] + v[VR_PAYLOAD_MASS],
        .thrust1 = rotor_thrust(v, v[VR_THRUST1_OFFSET]),
        .thrust2 = rotor_thrust(v, v[VR_THRUST2_OFFSET]),
        .lever_over_inertia = v[VR_ARM_LENGTH] / (sqrt(2.0) * v[VR_PITCH_INERTIA]),
        .drag = v[VR_DRAG_COEFFICIENT],
        .wind = v[VR_WIND_VELOCITY],
        .gravity = v[VR_GRAVITY],
    };

    double s[N_STATES];
    for (int i = 0; i < N_STATES; i++) s[i] = v[VR_POSITION_Y + i];
    for (long k = 0; k < n; k++) rk4_substep(&held, s, dt);
    if (check_finite_states(inst, VR_POSITION_Y, N_STATES, s, t + h, t))
        return STATUS_ERROR;
    for (int i = 0; i < N_STATES; i++) v[VR_POSITION_Y + i] = s[i];
    return STATUS_OK;
}

const Model MODEL = {
    .name = "Quadrotor2D",
    .instantiation_token = "{9c3e7a1d-52b4-4f08-8e6a-1d7b3c5f9e24}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = NULL,
    .initialize = initialize,
    .evaluate = NULL,
    .step = step,
};
