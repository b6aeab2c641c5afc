/*
 * The instance of a model (fmu.h): modes, checked access to the values, the step and the
 * FMU state, independent of the FMI version.
 */
#include "fmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const MODE_NAMES[] = {"instantiated", "initialization", "step", "terminated"};

void log_error(const Instance *inst, const char *format, ...) {
    char message[512];
    va_list args;
    if (inst == NULL || inst->log == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    inst->log(inst, message);
}

long substep_count(const Instance *inst, double solver_step, double h) {
    const double substeps = ceil(h / solver_step - 1e-9);
    if (substeps > MAX_SUBSTEPS) {
        log_error(inst, "solver_step = %g needs %g substeps for step %g (limit %g)", solver_step,
                  substeps, h, MAX_SUBSTEPS);
        return 0;
    }
    return substeps < 1.0 ? 1 : (long)substeps;
}

Status check_finite_states(const Instance *inst, int first, int n_states, const double *s,
                           double t, double t_left) {
    int finite = 1;
    for (int i = 0; i < n_states; i++) finite = finite && isfinite(s[i]);
    if (finite) return STATUS_OK;
    char states[400] = "";
    size_t used = 0;
    for (int i = 0; i < n_states && used < sizeof states; i++)
        used += (size_t)snprintf(states + used, sizeof states - used, "%s%s = %g",
                                 i ? ", " : "", MODEL.variables[first + i].name, s[i]);
    log_error(inst, "non-finite state at t = %.17g: %s; state left at t = %.17g", t, states,
              t_left);
    return STATUS_ERROR;
}

/* Whether inst is in mode; if not, log that function is not allowed now. */
static int in_mode(const Instance *inst, Mode mode, const char *function) {
    if (inst->s->mode == mode) return 1;
    log_error(inst, "%s is only allowed in %s mode (the instance is in %s mode)", function,
              MODE_NAMES[mode], MODE_NAMES[inst->s->mode]);
    return 0;
}

/* STATUS_OK if every input and parameter of v is finite and inside its bound and the model's
 * own check passes; else log and STATUS_ERROR. */
static Status check_values(const Instance *inst, const double *v) {
    for (int vr = 0; vr < MODEL.n_variables; vr++) {
        const Variable *var = &MODEL.variables[vr];
        if (var->role == INDEPENDENT || var->role == OUTPUT) continue;
        const char *kind = var->role == INPUT ? "input" : "parameter";
        if (!isfinite(v[vr])) {
            log_error(inst, "%s %s = %g is not finite", kind, var->name, v[vr]);
            return STATUS_ERROR;
        }
        if ((var->bound == POSITIVE && !(v[vr] > 0.0)) ||
            (var->bound == NON_NEGATIVE && !(v[vr] >= 0.0))) {
            log_error(inst, "%s %s = %g must be %s 0", kind, var->name, v[vr],
                      var->bound == POSITIVE ? ">" : ">=");
            return STATUS_ERROR;
        }
    }
    return MODEL.check == NULL ? STATUS_OK : MODEL.check(inst, v);
}

static void set_start_values(Instance *inst) {
    for (int vr = 0; vr < MODEL.n_variables; vr++) inst->s->value[vr] = MODEL.variables[vr].start;
    inst->s->mode = MODE_INSTANTIATED;
}

size_t snapshot_size(void) {
    return offsetof(Snapshot, value) + (size_t)MODEL.n_variables * sizeof(double);
}

Instance *instance_new(const char *name, const char *token, LogFunction log, void *environment,
                       Callback logger) {
    Instance probe = {.log = log, .environment = environment, .logger = logger};
    if (token == NULL || strcmp(token, MODEL.instantiation_token) != 0) {
        log_error(&probe, "instantiation token %s does not match %s", token ? token : "(null)",
                  MODEL.instantiation_token);
        return NULL;
    }
    const char *given = name ? name : MODEL.name;
    Instance *inst = calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    inst->s = malloc(snapshot_size());
    inst->scratch = malloc((size_t)MODEL.n_variables * sizeof(double));
    inst->name = malloc(strlen(given) + 1);
    if (inst->s == NULL || inst->scratch == NULL || inst->name == NULL) {
        instance_free(inst);
        return NULL;
    }
    strcpy(inst->name, given);
    inst->log = log;
    inst->environment = environment;
    inst->logger = logger;
    set_start_values(inst);
    return inst;
}

void instance_free(Instance *inst) {
    if (inst == NULL) return;
    free(inst->s);
    free(inst->scratch);
    free(inst->name);
    free(inst);
}

void instance_reset(Instance *inst) { set_start_values(inst); }

Status instance_enter_initialization(Instance *inst, const char *function, double start_time) {
    if (!in_mode(inst, MODE_INSTANTIATED, function)) return STATUS_ERROR;
    if (!isfinite(start_time)) {
        log_error(inst, "startTime = %g is not finite", start_time);
        return STATUS_ERROR;
    }
    inst->s->value[MODEL.time] = start_time;
    inst->s->mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *inst, const char *function) {
    if (!in_mode(inst, MODE_INITIALIZATION, function)) return STATUS_ERROR;
    if (check_values(inst, inst->s->value) != STATUS_OK) return STATUS_ERROR;
    MODEL.initialize(inst->s->value);
    inst->s->mode = MODE_STEP;
    return STATUS_OK;
}

Status instance_terminate(Instance *inst, const char *function) {
    if (!in_mode(inst, MODE_STEP, function)) return STATUS_ERROR;
    inst->s->mode = MODE_TERMINATED;
    return STATUS_OK;
}

static Status check_references(const Instance *inst, const char *function,
                               const unsigned int vr[], size_t nvr, size_t n_values) {
    if (n_values != nvr) {
        log_error(inst, "%s: nValues = %zu differs from nValueReferences = %zu", function,
                  n_values, nvr);
        return STATUS_ERROR;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= (unsigned int)MODEL.n_variables) {
            log_error(inst, "%s: unknown value reference %u", function, vr[i]);
            return STATUS_ERROR;
        }
    }
    return STATUS_OK;
}

Status instance_get(Instance *inst, const char *function, const unsigned int vr[], size_t nvr,
                    double values[], size_t n_values) {
    if (check_references(inst, function, vr, nvr, n_values) != STATUS_OK) return STATUS_ERROR;
    if (inst->s->mode == MODE_INSTANTIATED) {
        log_error(inst, "%s is not allowed before initialization mode", function);
        return STATUS_ERROR;
    }
    double *now = inst->scratch;
    memcpy(now, inst->s->value, (size_t)MODEL.n_variables * sizeof(double));
    if (inst->s->mode == MODE_INITIALIZATION) MODEL.initialize(now);
    int outputs = 0;
    for (size_t i = 0; i < nvr; i++) outputs |= MODEL.variables[vr[i]].role == OUTPUT;
    if (outputs && MODEL.evaluate != NULL) {
        if (check_values(inst, now) != STATUS_OK) return STATUS_ERROR;
        MODEL.evaluate(now);
    }
    for (size_t i = 0; i < nvr; i++) values[i] = now[vr[i]];
    return STATUS_OK;
}

static int settable(Role role, Mode mode) {
    switch (role) {
    case INPUT:
    case TUNABLE:
        return mode != MODE_TERMINATED;
    case FIXED:
        return mode == MODE_INSTANTIATED || mode == MODE_INITIALIZATION;
    default:
        return 0;
    }
}

Status instance_set(Instance *inst, const char *function, const unsigned int vr[], size_t nvr,
                    const double values[], size_t n_values) {
    if (check_references(inst, function, vr, nvr, n_values) != STATUS_OK) return STATUS_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (!settable(MODEL.variables[vr[i]].role, inst->s->mode)) {
            log_error(inst, "%s: variable %s cannot be set in %s mode", function,
                      MODEL.variables[vr[i]].name, MODE_NAMES[inst->s->mode]);
            return STATUS_ERROR;
        }
    }
    for (size_t i = 0; i < nvr; i++) inst->s->value[vr[i]] = values[i];
    return STATUS_OK;
}

Status instance_do_step(Instance *inst, const char *function, double t, double h) {
    double *v = inst->s->value;
    if (!in_mode(inst, MODE_STEP, function)) return STATUS_ERROR;
    if (!(h > 0.0) || !isfinite(h)) {
        log_error(inst, "communicationStepSize = %g must be finite and > 0", h);
        return STATUS_ERROR;
    }
    if (fabs(t - v[MODEL.time]) > 1e-9 * fmax(1.0, fabs(v[MODEL.time]))) {
        log_error(inst, "currentCommunicationPoint = %.17g differs from the FMU time %.17g", t,
                  v[MODEL.time]);
        return STATUS_ERROR;
    }
    if (check_values(inst, v) != STATUS_OK) return STATUS_ERROR;
    if (MODEL.step(inst, v, t, h) != STATUS_OK) return STATUS_ERROR;
    v[MODEL.time] = t + h;
    return STATUS_OK;
}

/* ---- FMU state ----------------------------------------------------------------------------- */

Status snapshot_get(Instance *inst, const char *function, void **state) {
    if (*state == NULL) *state = malloc(snapshot_size());
    if (*state == NULL) {
        log_error(inst, "%s: out of memory", function);
        return STATUS_ERROR;
    }
    memcpy(*state, inst->s, snapshot_size());
    return STATUS_OK;
}

Status snapshot_set(Instance *inst, const char *function, const void *state) {
    if (state == NULL) {
        log_error(inst, "%s: the FMU state is NULL", function);
        return STATUS_ERROR;
    }
    memcpy(inst->s, state, snapshot_size());
    return STATUS_OK;
}

void snapshot_free(void **state) {
    free(*state);
    *state = NULL;
}

Status snapshot_serialize(Instance *inst, const char *function, const void *state, void *bytes,
                          size_t size) {
    if (state == NULL || size < snapshot_size()) {
        log_error(inst, "%s: NULL state or buffer of %zu < %zu bytes", function, size,
                  snapshot_size());
        return STATUS_ERROR;
    }
    memcpy(bytes, state, snapshot_size());
    return STATUS_OK;
}

Status snapshot_deserialize(Instance *inst, const char *function, const void *bytes, size_t size,
                            void **state) {
    Mode mode;
    if (size != snapshot_size()) {
        log_error(inst, "%s: %zu bytes, expected %zu", function, size, snapshot_size());
        return STATUS_ERROR;
    }
    memcpy(&mode, bytes, sizeof mode);
    if (mode < MODE_INSTANTIATED || mode > MODE_TERMINATED) {
        log_error(inst, "%s: corrupt state (mode %d)", function, (int)mode);
        return STATUS_ERROR;
    }
    if (*state == NULL) *state = malloc(snapshot_size());
    if (*state == NULL) {
        log_error(inst, "%s: out of memory", function);
        return STATUS_ERROR;
    }
    memcpy(*state, bytes, snapshot_size());
    return STATUS_OK;
}
