/*
 * Damped, driven linear oscillator (FMI 2.0 co-simulation), a test plant for the harness's
 * FMU adapter.
 *
 *   x' = v
 *   v' = (u - damping v - stiffness x) / mass + d
 *
 * u is a force [N]; d is an additive disturbance acceleration [m/s2] (the harness's
 * convention for disturbance inputs). fmi2DoStep(t, h) integrates by RK4 with SUBSTEPS equal
 * substeps of h / SUBSTEPS, inputs held constant, and ends exactly at t + h.
 *
 * fmi2ExitInitializationMode rejects a non-positive mass or a non-finite parameter (fmi2Error,
 * logged); a step that produces a non-finite state returns fmi2Error. The FMU cannot save
 * its state (canGetAndSetFMUstate = false): the FMU-state functions return fmi2Error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{5f3d8c2e-2b7a-4e61-9c0d-7a1e4b9f2c31}"
#define SUBSTEPS 20

/* value references (must match modelDescription.xml) */
enum { VR_X, VR_V, VR_U, VR_D, VR_MASS, VR_STIFFNESS, VR_DAMPING, VR_X0, VR_V0, N_VR };

static const fmi2Real START[N_VR] = {0.0, 0.0, 0.0, 0.0, 1.0, 4.0, 0.5, 0.0, 0.0};

typedef enum { INSTANTIATED, INITIALIZATION, STEP_MODE, TERMINATED, FAILED } Mode;

typedef struct {
    fmi2CallbackFunctions callbacks;
    char name[128];
    Mode mode;
    fmi2Real time;
    fmi2Real values[N_VR];
} Oscillator;

static void log_error(Oscillator *o, const char *format, ...) {
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (o->callbacks.logger != NULL) {
        o->callbacks.logger(o->callbacks.componentEnvironment, o->name, fmi2Error, "logStatusError",
                            message);
    }
}

static fmi2Status wrong_mode(Oscillator *o, const char *function) {
    log_error(o, "%s is not allowed in mode %d", function, (int)o->mode);
    return fmi2Error;
}

static void defaults(Oscillator *o) {
    memcpy(o->values, START, sizeof START);
    o->time = 0.0;
    o->mode = INSTANTIATED;
}

/* (x', v') at (x, v) for the current inputs and parameters */
static void derivative(const fmi2Real *p, fmi2Real x, fmi2Real v, fmi2Real *dx, fmi2Real *dv) {
    *dx = v;
    *dv = (p[VR_U] - p[VR_DAMPING] * v - p[VR_STIFFNESS] * x) / p[VR_MASS] + p[VR_D];
}

static void rk4(fmi2Real *p, fmi2Real dt) {
    fmi2Real x = p[VR_X], v = p[VR_V];
    fmi2Real k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    derivative(p, x, v, &k1x, &k1v);
    derivative(p, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, &k2x, &k2v);
    derivative(p, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, &k3x, &k3v);
    derivative(p, x + dt * k3x, v + dt * k3v, &k4x, &k4v);
    p[VR_X] = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    p[VR_V] = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
}

/* ---- inquiry, logging, instances ---------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        return NULL;
    }
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, GUID) != 0) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "wrong FMU type or GUID");
        }
        return NULL;
    }
    Oscillator *o = functions->allocateMemory(1, sizeof(Oscillator));
    if (o == NULL) {
        return NULL;
    }
    o->callbacks = *functions;
    snprintf(o->name, sizeof o->name, "%s", instanceName != NULL ? instanceName : "");
    defaults(o);
    return o;
}

void fmi2FreeInstance(fmi2Component c) {
    Oscillator *o = c;
    if (o != NULL) {
        o->callbacks.freeMemory(o);
    }
}

/* ---- initialisation, termination, reset --------------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    Oscillator *o = c;
    if (o->mode != INSTANTIATED) {
        return wrong_mode(o, "fmi2SetupExperiment");
    }
    o->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Oscillator *o = c;
    if (o->mode != INSTANTIATED) {
        return wrong_mode(o, "fmi2EnterInitializationMode");
    }
    o->mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Oscillator *o = c;
    fmi2Real *p = o->values;
    if (o->mode != INITIALIZATION) {
        return wrong_mode(o, "fmi2ExitInitializationMode");
    }
    for (int i = VR_MASS; i < N_VR; i++) {
        if (!isfinite(p[i])) {
            o->mode = FAILED;
            log_error(o, "parameter with value reference %d is not finite", i);
            return fmi2Error;
        }
    }
    if (!(p[VR_MASS] > 0.0)) {
        o->mode = FAILED;
        log_error(o, "mass = %g must be > 0", p[VR_MASS]);
        return fmi2Error;
    }
    p[VR_X] = p[VR_X0];
    p[VR_V] = p[VR_V0];
    o->mode = STEP_MODE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Oscillator *o = c;
    if (o->mode != STEP_MODE && o->mode != INITIALIZATION) {
        return wrong_mode(o, "fmi2Terminate");
    }
    o->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    defaults(c);
    return fmi2OK;
}

/* ---- variables ---------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Oscillator *o = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) {
            log_error(o, "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        fmi2ValueReference r = vr[i];
        if (o->mode == INSTANTIATED || o->mode == INITIALIZATION) {
            r = r == VR_X ? VR_X0 : r == VR_V ? VR_V0 : r; /* outputs before they are computed */
        }
        value[i] = o->values[r];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Oscillator *o = c;
    for (size_t i = 0; i < nvr; i++) {
        int is_input = vr[i] == VR_U || vr[i] == VR_D;
        int is_parameter = vr[i] >= VR_MASS && vr[i] < N_VR;
        int before_step = o->mode == INSTANTIATED || o->mode == INITIALIZATION;
        if (!(is_input || (is_parameter && before_step))) {
            log_error(o, "fmi2SetReal: value reference %u cannot be set in mode %d", vr[i],
                      (int)o->mode);
            return fmi2Error;
        }
        o->values[vr[i]] = value[i];
    }
    return fmi2OK;
}

static fmi2Status no_such_variable(fmi2Component c, const char *function, size_t nvr) {
    if (nvr == 0) {
        return fmi2OK;
    }
    log_error(c, "%s: the FMU has no variables of this type", function);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    return no_such_variable(c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    return no_such_variable(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    return no_such_variable(c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    return no_such_variable(c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    return no_such_variable(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    return no_such_variable(c, "fmi2SetString", nvr);
}

/* ---- capabilities this FMU does not have -------------------------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *function) {
    log_error(c, "%s is not supported by this FMU", function);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    return unsupported(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    return unsupported(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    return unsupported(c, "fmi2GetStringStatus");
}

/* ---- stepping ----------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Oscillator *o = c;
    fmi2Real *p = o->values;
    if (o->mode != STEP_MODE) {
        return wrong_mode(o, "fmi2DoStep");
    }
    if (fabs(currentCommunicationPoint - o->time) > 1e-9 * fmax(1.0, fabs(o->time))) {
        log_error(o, "fmi2DoStep at t = %.17g s, but the FMU is at t = %.17g s",
                  currentCommunicationPoint, o->time);
        return fmi2Error;
    }
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        log_error(o, "fmi2DoStep: step size %g must be finite and > 0", communicationStepSize);
        return fmi2Error;
    }
    for (int i = 0; i < SUBSTEPS; i++) {
        rk4(p, communicationStepSize / SUBSTEPS);
    }
    o->time = currentCommunicationPoint + communicationStepSize;
    if (!isfinite(p[VR_X]) || !isfinite(p[VR_V])) {
        o->mode = FAILED;
        log_error(o, "non-finite state at t = %g s", o->time);
        return fmi2Error;
    }
    return fmi2OK;
}
