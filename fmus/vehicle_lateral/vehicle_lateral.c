/*
 * Vehicle lateral dynamics FMU (FMI 3.0 and 2.0 co-simulation) for lane keeping: the model;
 * fmus/common/ makes it an FMU (fmu.h).
 *
 * Model: the single-track (bicycle) model at constant longitudinal speed v_x, in the lane's
 * error coordinates of a straight lane (R. Rajamani, "Vehicle Dynamics and Control", 2nd ed.,
 * Springer 2012, §2.3 and §2.5), with the lateral tyre force of each axle saturating at
 * mu F_z by the brush model of E. Fiala (1954), in the form of H. B. Pacejka, "Tire and
 * Vehicle Dynamics", 3rd ed., Butterworth-Heinemann 2012, Ch. 3 (parabolic pressure, one
 * friction for adhesion and sliding). States: e_y, lateral offset of the
 * centre of gravity from the lane centre [m]; e_psi, heading error [rad]; v_y, lateral
 * velocity in the body frame [m/s]; r, yaw rate [rad/s]. Input: delta, the front road-wheel
 * steering angle [rad], and the disturbances d_y [m/s2] (a lateral acceleration: side wind,
 * road bank) and d_r [rad/s2] (a yaw acceleration):
 *
 *   alpha_f = delta - atan((v_y + l_f r) / v_x),   alpha_r = -atan((v_y - l_r r) / v_x)
 *   F_zf = m g l_r / (l_f + l_r),                   F_zr = m g l_f / (l_f + l_r)
 *   F_y(alpha; C, F_z) = C z - C^2 / (3 mu F_z) z |z| + C^3 / (27 mu^2 F_z^2) z^3,  z = tan alpha,
 *                        for |alpha| < atan(3 mu F_z / C); mu F_z sgn(alpha) beyond (sliding)
 *   F_yf = F_y(alpha_f; C_f, F_zf),                 F_yr = F_y(alpha_r; C_r, F_zr)
 *
 *   d e_y / dt   = v_x sin(e_psi) + v_y cos(e_psi)
 *   d e_psi / dt = r
 *   d v_y / dt   = (F_yf cos(delta) + F_yr) / m - v_x r + d_y
 *   d r / dt     = (l_f F_yf cos(delta) - l_r F_yr) / I_z + d_r
 *
 * C_f, C_r are axle cornering stiffnesses (both tyres of an axle). F_y is continuous with a
 * continuous slope at the sliding limit (there F_y = mu F_z and dF_y/dz = 0); for small slip,
 * F_y = C alpha, Rajamani's linear tyre, so the linearisation at rest is his error model (§2.5).
 *
 * Parameters and their sources (defaults):
 *   mass m = 1573 kg, yaw_inertia I_z = 2873 kg m^2, front_axle_distance l_f = 1.1 m,
 *   rear_axle_distance l_r = 1.58 m, cornering stiffnesses C_f = C_r = 2 x 80000 N/rad:
 *     the passenger sedan of Rajamani's lateral-control simulations (2012, Ch. 3), whose
 *     80000 N/rad is per tyre (his equations carry 2 C_alpha per axle);
 *   friction mu = 0.9: peak tyre-road friction on dry asphalt, J. Y. Wong, "Theory of
 *     Ground Vehicles", 4th ed., Wiley 2008, Table 1.3 (dry asphalt 0.8-0.9, wet asphalt
 *     0.5-0.7, packed snow 0.2, ice 0.1), the source of the A1's road frictions;
 *   speed v_x = 20 m/s (72 km/h, the lane_wet_road scenario's training speed); gravity
 *   g = 9.81 m/s^2; solver_step 0.005 s (10 RK4 substeps per 50 ms control period).
 * Every parameter must be finite and > 0 (fmu.c refuses others at initialisation); the plant
 * file (benchmark/plants/vehicle_lateral/plant.yaml) declares the ranges a scenario may set.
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
    VR_STEERING = 1,
    VR_DIST_LATERAL_ACC = 2,
    VR_DIST_YAW_ACC = 3,
    VR_LATERAL_OFFSET = 4,
    VR_HEADING_ERROR = 5,
    VR_LATERAL_VELOCITY = 6,
    VR_YAW_RATE = 7,
    VR_MASS = 8,
    VR_YAW_INERTIA = 9,
    VR_FRONT_AXLE_DISTANCE = 10,
    VR_REAR_AXLE_DISTANCE = 11,
    VR_FRONT_CORNERING_STIFFNESS = 12,
    VR_REAR_CORNERING_STIFFNESS = 13,
    VR_FRICTION = 14,
    VR_SPEED = 15,
    VR_GRAVITY = 16,
    VR_SOLVER_STEP = 17,
    VR_LATERAL_OFFSET0 = 18,
    VR_HEADING_ERROR0 = 19,
    VR_LATERAL_VELOCITY0 = 20,
    VR_YAW_RATE0 = 21,
    N_VR = 22
} ValueReference;

static const Variable VARIABLES[N_VR] = {
    [VR_TIME] = {"time", INDEPENDENT, 0.0, ANY},
    [VR_STEERING] = {"steering", INPUT, 0.0, ANY},
    [VR_DIST_LATERAL_ACC] = {"dist_lateral_acc", INPUT, 0.0, ANY},
    [VR_DIST_YAW_ACC] = {"dist_yaw_acc", INPUT, 0.0, ANY},
    [VR_LATERAL_OFFSET] = {"lateral_offset", OUTPUT, 0.0, ANY},
    [VR_HEADING_ERROR] = {"heading_error", OUTPUT, 0.0, ANY},
    [VR_LATERAL_VELOCITY] = {"lateral_velocity", OUTPUT, 0.0, ANY},
    [VR_YAW_RATE] = {"yaw_rate", OUTPUT, 0.0, ANY},
    [VR_MASS] = {"mass", TUNABLE, 1573.0, POSITIVE},
    [VR_YAW_INERTIA] = {"yaw_inertia", TUNABLE, 2873.0, POSITIVE},
    [VR_FRONT_AXLE_DISTANCE] = {"front_axle_distance", TUNABLE, 1.1, POSITIVE},
    [VR_REAR_AXLE_DISTANCE] = {"rear_axle_distance", TUNABLE, 1.58, POSITIVE},
    [VR_FRONT_CORNERING_STIFFNESS] = {"front_cornering_stiffness", TUNABLE, 160000.0, POSITIVE},
    [VR_REAR_CORNERING_STIFFNESS] = {"rear_cornering_stiffness", TUNABLE, 160000.0, POSITIVE},
    [VR_FRICTION] = {"friction", TUNABLE, 0.9, POSITIVE},
    [VR_SPEED] = {"speed", TUNABLE, 20.0, POSITIVE},
    [VR_GRAVITY] = {"gravity", TUNABLE, 9.81, POSITIVE},
    [VR_SOLVER_STEP] = {"solver_step", TUNABLE, 0.005, POSITIVE},
    [VR_LATERAL_OFFSET0] = {"lateral_offset0", FIXED, 0.0, ANY},
    [VR_HEADING_ERROR0] = {"heading_error0", FIXED, 0.0, ANY},
    [VR_LATERAL_VELOCITY0] = {"lateral_velocity0", FIXED, 0.0, ANY},
    [VR_YAW_RATE0] = {"yaw_rate0", FIXED, 0.0, ANY},
};

/* State vector order: e_y, e_psi, v_y, r (VR_LATERAL_OFFSET .., from VR_LATERAL_OFFSET0 ..). */
enum { N_STATES = 4 };

static void initialize(double *v) {
    for (int i = 0; i < N_STATES; i++) v[VR_LATERAL_OFFSET + i] = v[VR_LATERAL_OFFSET0 + i];
}

/* ---- dynamics ---------------------------------------------------------------------------- */

/* Fiala's brush-model lateral force [N] of an axle at slip angle alpha [rad], cornering
 * stiffness c [N/rad] and peak force mu F_z = peak [N]. */
static double fiala_force(double alpha, double c, double peak) {
    if (fabs(alpha) >= atan(3.0 * peak / c)) return alpha > 0.0 ? peak : -peak;
    const double z = tan(alpha);
    return c * z - c * c / (3.0 * peak) * z * fabs(z) +
           c * c * c / (27.0 * peak * peak) * z * z * z;
}

/* ds = d/dt [e_y, e_psi, v_y, r] for state s, with parameters and inputs from v. */
static void derivatives(const double *v, const double s[N_STATES], double ds[N_STATES]) {
    const double m = v[VR_MASS], l_f = v[VR_FRONT_AXLE_DISTANCE], l_r = v[VR_REAR_AXLE_DISTANCE];
    const double v_x = v[VR_SPEED], delta = v[VR_STEERING];
    const double weight = m * v[VR_GRAVITY] * v[VR_FRICTION] / (l_f + l_r);
    const double e_psi = s[1], v_y = s[2], r = s[3];

    const double alpha_f = delta - atan((v_y + l_f * r) / v_x);
    const double alpha_r = -atan((v_y - l_r * r) / v_x);
    const double f_front =
        fiala_force(alpha_f, v[VR_FRONT_CORNERING_STIFFNESS], weight * l_r) * cos(delta);
    const double f_rear = fiala_force(alpha_r, v[VR_REAR_CORNERING_STIFFNESS], weight * l_f);

    ds[0] = v_x * sin(e_psi) + v_y * cos(e_psi);
    ds[1] = r;
    ds[2] = (f_front + f_rear) / m - v_x * r + v[VR_DIST_LATERAL_ACC];
    ds[3] = (l_f * f_front - l_r * f_rear) / v[VR_YAW_INERTIA] + v[VR_DIST_YAW_ACC];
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
    const long n = substep_count(inst, v[VR_SOLVER_STEP], h);
    if (n == 0) return STATUS_ERROR;
    const double dt = h / (double)n;

    double s[N_STATES];
    for (int i = 0; i < N_STATES; i++) s[i] = v[VR_LATERAL_OFFSET + i];
    for (long k = 0; k < n; k++) {
        rk4_step(v, s, dt);
        if (check_finite_states(inst, VR_LATERAL_OFFSET, N_STATES, s, t + (double)(k + 1) * dt,
                                t))
            return STATUS_ERROR;
    }
    for (int i = 0; i < N_STATES; i++) v[VR_LATERAL_OFFSET + i] = s[i];
    return STATUS_OK;
}

const Model MODEL = {
    .name = "VehicleLateral",
    .instantiation_token = "{6f1d2c7e-3b8a-4e52-9c41-0a7d5e93b2f8}",
    .n_variables = N_VR,
    .variables = VARIABLES,
    .time = VR_TIME,
    .check = NULL,
    .initialize = initialize,
    .evaluate = NULL,
    .step = step,
};
