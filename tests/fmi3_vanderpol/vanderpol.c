/*
 * Van der Pol oscillator with a force input (FMI 3.0 co-simulation), written the ways that
 * third-party FMUs are: a test plant for the harness's FMU checks (tests/vanderpol_fmus.py
 * builds it, tests/test_bad_fmus.py runs it).
 *
 *   x0' = x1
 *   x1' = mu (1 - x0^2) x1 - x0 + u
 *
 * Variants, chosen when compiling:
 *   (none)            parameters x0_start and x1_start set the states as initialisation
 *                     ends; fmi3DoStep(t, h) integrates by RK4 in SUBSTEPS equal substeps
 *                     of h and ends exactly at t + h.
 *   -DIGNORE_X1_START x1_start is stored but never applied: x1 starts at 0, whatever it is.
 *   -DFIXED_STEP=dt   fmi3DoStep(t, h) takes RK4 steps of dt seconds (the model
 *                     description's fixedInternalStepSize) as long as one ends by t + h
 *                     (within 1e-9 s): the FMU's own time is a multiple of dt, so where dt
 *                     does not divide h, some steps integrate less than h and others more.
 *   -DSTATE_START     no start parameters: x0 and x1 are set themselves (initial="exact")
 *                     before initialisation, as the FMI 3.0 standard allows.
 *
 * The FMU cannot save its state (canGetAndSetFMUState = false). Errors are logged through
 * the importer's logMessage callback and return fmi3Error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{8d6f0f43-0c35-4c8e-9d0e-3b9c1f2a7e55}"
#define SUBSTEPS 10

/* value references (the model description's) */
enum { VR_TIME, VR_X0, VR_X1, VR_U, VR_MU, VR_X0_START, VR_X1_START, N_VR };

static const fmi3Float64 START[N_VR] = {0.0, 2.0, 0.0, 0.0, 1.0, 2.0, 0.0};

typedef enum { INSTANTIATED, INITIALIZATION, STEP_MODE, TERMINATED } Mode;

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    Mode mode;
    fmi3Float64 values[N_VR];
} VanDerPol;

static void log_error(const VanDerPol *p, const char *format, ...) {
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (p->log_message != NULL) {
        p->log_message(p->environment, fmi3Error, "logStatusError", message);
    }
}

static void defaults(VanDerPol *p) {
    memcpy(p->values, START, sizeof START);
    p->mode = INSTANTIATED;
}

static void derivative(const fmi3Float64 *v, fmi3Float64 x0, fmi3Float64 x1, fmi3Float64 *d0,
                       fmi3Float64 *d1) {
    *d0 = x1;
    *d1 = v[VR_MU] * (1.0 - x0 * x0) * x1 - x0 + v[VR_U];
}

static void rk4(fmi3Float64 *v, fmi3Float64 dt) {
    fmi3Float64 x0 = v[VR_X0], x1 = v[VR_X1];
    fmi3Float64 a0, a1, b0, b1, c0, c1, d0, d1;
    derivative(v, x0, x1, &a0, &a1);
    derivative(v, x0 + 0.5 * dt * a0, x1 + 0.5 * dt * a1, &b0, &b1);
    derivative(v, x0 + 0.5 * dt * b0, x1 + 0.5 * dt * b1, &c0, &c1);
    derivative(v, x0 + dt * c0, x1 + dt * c1, &d0, &d1);
    v[VR_X0] = x0 + dt / 6.0 * (a0 + 2.0 * b0 + 2.0 * c0 + d0);
    v[VR_X1] = x1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1);
}

/* ---- instances, initialisation ---------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    if (eventModeUsed || instantiationToken == NULL || strcmp(instantiationToken, TOKEN) != 0) {
        return NULL;
    }
    VanDerPol *p = calloc(1, sizeof(VanDerPol));
    if (p == NULL) {
        return NULL;
    }
    p->environment = instanceEnvironment;
    p->log_message = logMessage;
    defaults(p);
    return p;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    VanDerPol *p = instance;
    if (p->mode != INSTANTIATED) {
        log_error(p, "fmi3EnterInitializationMode in mode %d", (int)p->mode);
        return fmi3Error;
    }
    p->values[VR_TIME] = startTime;
    p->mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    VanDerPol *p = instance;
    if (p->mode != INITIALIZATION) {
        log_error(p, "fmi3ExitInitializationMode in mode %d", (int)p->mode);
        return fmi3Error;
    }
#ifndef STATE_START
    p->values[VR_X0] = p->values[VR_X0_START];
#ifdef IGNORE_X1_START
    p->values[VR_X1] = 0.0;
#else
    p->values[VR_X1] = p->values[VR_X1_START];
#endif
#endif
    p->mode = STEP_MODE;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ((VanDerPol *)instance)->mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    defaults(instance);
    return fmi3OK;
}

/* ---- variables -------------------------------------------------------------------------- */

static int known(VanDerPol *p, const char *function, fmi3ValueReference vr) {
#ifdef STATE_START
    int exists = vr < VR_X0_START;
#else
    int exists = vr < N_VR;
#endif
    if (!exists) {
        log_error(p, "%s: unknown value reference %u", function, vr);
    }
    return exists;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    VanDerPol *p = instance;
    for (size_t i = 0; i < nvr; i++) {
        if (!known(p, "fmi3GetFloat64", vr[i])) {
            return fmi3Error;
        }
        values[i] = p->values[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    VanDerPol *p = instance;
    int before_step = p->mode == INSTANTIATED || p->mode == INITIALIZATION;
    for (size_t i = 0; i < nvr; i++) {
        if (!known(p, "fmi3SetFloat64", vr[i])) {
            return fmi3Error;
        }
#ifdef STATE_START
        int settable_before = vr[i] == VR_MU || vr[i] == VR_X0 || vr[i] == VR_X1;
#else
        int settable_before = vr[i] >= VR_MU;
#endif
        if (!(vr[i] == VR_U || (settable_before && before_step))) {
            log_error(p, "fmi3SetFloat64: value reference %u cannot be set in mode %d", vr[i],
                      (int)p->mode);
            return fmi3Error;
        }
        p->values[vr[i]] = values[i];
    }
    return fmi3OK;
}

/* ---- stepping --------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    VanDerPol *p = instance;
    fmi3Float64 *v = p->values;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    if (p->mode != STEP_MODE || !(communicationStepSize > 0.0)) {
        log_error(p, "fmi3DoStep in mode %d with step %g", (int)p->mode, communicationStepSize);
        return fmi3Error;
    }
    if (!isfinite(v[VR_U])) {
        log_error(p, "input u = %g is not finite", v[VR_U]);
        return fmi3Error;
    }
#ifdef FIXED_STEP
    fmi3Float64 next = currentCommunicationPoint + communicationStepSize;
    while (v[VR_TIME] + FIXED_STEP <= next + 1e-9) {
        rk4(v, FIXED_STEP);
        v[VR_TIME] += FIXED_STEP;
    }
#else
    if (fabs(currentCommunicationPoint - v[VR_TIME]) > 1e-9 * fmax(1.0, fabs(v[VR_TIME]))) {
        log_error(p, "fmi3DoStep at t = %.17g s, but the FMU is at t = %.17g s",
                  currentCommunicationPoint, v[VR_TIME]);
        return fmi3Error;
    }
    for (int i = 0; i < SUBSTEPS; i++) {
        rk4(v, communicationStepSize / SUBSTEPS);
    }
    v[VR_TIME] = currentCommunicationPoint + communicationStepSize;
#endif
    *lastSuccessfulTime = v[VR_TIME];
    return fmi3OK;
}

/* ---- what this FMU does not provide ----------------------------------------------------- */

static fmi3Status refuse(fmi3Instance instance, const char *function, size_t n) {
    if (n == 0) {
        return fmi3OK;
    }
    log_error(instance, "%s is not provided by this FMU", function);
    return fmi3Error;
}

#define ACCESSOR(function, ...)                                                                 \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,       \
                        __VA_ARGS__) {                                                          \
        return refuse(instance, #function, nvr);                                                \
    }

#define CALL(function, ...)                                                                     \
    fmi3Status function(fmi3Instance instance, __VA_ARGS__) {                                   \
        return refuse(instance, #function, 1);                                                  \
    }

#define MODE_CALL(function)                                                                     \
    fmi3Status function(fmi3Instance instance) { return refuse(instance, #function, 1); }

ACCESSOR(fmi3GetFloat32, fmi3Float32 values[], size_t nValues)
ACCESSOR(fmi3GetInt8, fmi3Int8 values[], size_t nValues)
ACCESSOR(fmi3GetUInt8, fmi3UInt8 values[], size_t nValues)
ACCESSOR(fmi3GetInt16, fmi3Int16 values[], size_t nValues)
ACCESSOR(fmi3GetUInt16, fmi3UInt16 values[], size_t nValues)
ACCESSOR(fmi3GetInt32, fmi3Int32 values[], size_t nValues)
ACCESSOR(fmi3GetUInt32, fmi3UInt32 values[], size_t nValues)
ACCESSOR(fmi3GetInt64, fmi3Int64 values[], size_t nValues)
ACCESSOR(fmi3GetUInt64, fmi3UInt64 values[], size_t nValues)
ACCESSOR(fmi3GetBoolean, fmi3Boolean values[], size_t nValues)
ACCESSOR(fmi3GetString, fmi3String values[], size_t nValues)
ACCESSOR(fmi3GetBinary, size_t valueSizes[], fmi3Binary values[], size_t nValues)
ACCESSOR(fmi3GetClock, fmi3Clock values[])
ACCESSOR(fmi3SetFloat32, const fmi3Float32 values[], size_t nValues)
ACCESSOR(fmi3SetInt8, const fmi3Int8 values[], size_t nValues)
ACCESSOR(fmi3SetUInt8, const fmi3UInt8 values[], size_t nValues)
ACCESSOR(fmi3SetInt16, const fmi3Int16 values[], size_t nValues)
ACCESSOR(fmi3SetUInt16, const fmi3UInt16 values[], size_t nValues)
ACCESSOR(fmi3SetInt32, const fmi3Int32 values[], size_t nValues)
ACCESSOR(fmi3SetUInt32, const fmi3UInt32 values[], size_t nValues)
ACCESSOR(fmi3SetInt64, const fmi3Int64 values[], size_t nValues)
ACCESSOR(fmi3SetUInt64, const fmi3UInt64 values[], size_t nValues)
ACCESSOR(fmi3SetBoolean, const fmi3Boolean values[], size_t nValues)
ACCESSOR(fmi3SetString, const fmi3String values[], size_t nValues)
ACCESSOR(fmi3SetBinary, const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
ACCESSOR(fmi3SetClock, const fmi3Clock values[])
ACCESSOR(fmi3GetIntervalDecimal, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
ACCESSOR(fmi3GetIntervalFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
         fmi3IntervalQualifier qualifiers[])
ACCESSOR(fmi3GetShiftDecimal, fmi3Float64 shifts[])
ACCESSOR(fmi3GetShiftFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
ACCESSOR(fmi3SetIntervalDecimal, const fmi3Float64 intervals[])
ACCESSOR(fmi3SetIntervalFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
ACCESSOR(fmi3SetShiftDecimal, const fmi3Float64 shifts[])
ACCESSOR(fmi3SetShiftFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
ACCESSOR(fmi3GetOutputDerivatives, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)

CALL(fmi3GetNumberOfVariableDependencies, fmi3ValueReference valueReference,
     size_t *nDependencies)
CALL(fmi3GetVariableDependencies, fmi3ValueReference dependent,
     size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
     size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
     size_t nDependencies)
CALL(fmi3GetFMUState, fmi3FMUState *FMUState)
CALL(fmi3SetFMUState, fmi3FMUState FMUState)
CALL(fmi3FreeFMUState, fmi3FMUState *FMUState)
CALL(fmi3SerializedFMUStateSize, fmi3FMUState FMUState, size_t *size)
CALL(fmi3SerializeFMUState, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
CALL(fmi3DeserializeFMUState, const fmi3Byte serializedState[], size_t size,
     fmi3FMUState *FMUState)
CALL(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity)
CALL(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity)
CALL(fmi3ActivateModelPartition, fmi3ValueReference clockReference, fmi3Float64 activationTime)
CALL(fmi3UpdateDiscreteStates, fmi3Boolean *discreteStatesNeedUpdate,
     fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
     fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
     fmi3Float64 *nextEventTime)
CALL(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
     fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
CALL(fmi3SetTime, fmi3Float64 time)
CALL(fmi3SetContinuousStates, const fmi3Float64 continuousStates[], size_t nContinuousStates)
CALL(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[], size_t nContinuousStates)
CALL(fmi3GetEventIndicators, fmi3Float64 eventIndicators[], size_t nEventIndicators)
CALL(fmi3GetContinuousStates, fmi3Float64 continuousStates[], size_t nContinuousStates)
CALL(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t nContinuousStates)
CALL(fmi3GetNumberOfEventIndicators, size_t *nEventIndicators)
CALL(fmi3GetNumberOfContinuousStates, size_t *nContinuousStates)

MODE_CALL(fmi3EnterEventMode)
MODE_CALL(fmi3EnterStepMode)
MODE_CALL(fmi3EnterConfigurationMode)
MODE_CALL(fmi3ExitConfigurationMode)
MODE_CALL(fmi3EvaluateDiscreteStates)
MODE_CALL(fmi3EnterContinuousTimeMode)

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    return NULL;
}
