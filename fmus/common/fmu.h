/*
 * The part every FMU in fmus/ shares: an instance of a model with only Float64 (FMI 2.0:
 * Real) scalar variables, stepped in co-simulation.
 *
 * A model (fmus/<model>/<model>.c) defines MODEL: its variable table (value reference =
 * index), its checks, its initial states and its step. This file's fmu.c keeps the
 * instance (the values, the mode, the error log), checks every call against the mode, the
 * value references and the values, and saves and restores the instance's state;
 * fmi3_cosimulation.c exposes it through the FMI 3.0 co-simulation API (and, for an FMI
 * 2.0 build, fmi2_cosimulation.c through FMI 2.0's).
 */
#ifndef FMUS_FMU_H
#define FMUS_FMU_H

#include <stddef.h>

typedef enum { STATUS_OK, STATUS_ERROR } Status;

/* Causality and variability of a variable: INDEPENDENT (time), INPUT, OUTPUT, TUNABLE
 * (parameter, settable in every mode but terminated) or FIXED (parameter, settable until
 * initialization ends). */
typedef enum { INDEPENDENT, INPUT, OUTPUT, TUNABLE, FIXED } Role;

/* Bound of an input or parameter, checked with its finiteness: ANY, NON_NEGATIVE (>= 0) or
 * POSITIVE (> 0). */
typedef enum { ANY, NON_NEGATIVE, POSITIVE } Bound;

typedef struct {
    const char *name;
    Role role;
    double start;
    Bound bound;
} Variable;

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED } Mode;

/* Everything an FMU state saves: the mode and every variable's value, time included. */
typedef struct {
    Mode mode;
    double value[];
} Snapshot;

typedef struct Instance Instance;

/* Passes one error message to the importer's logger (the FMI layer's). */
typedef void (*LogFunction)(const Instance *inst, const char *message);

/* The importer's logger, as the FMI layer received it (cast back to its type to call). */
typedef void (*Callback)(void);

struct Instance {
    Snapshot *s;           /* the values and mode now (MODEL.n_variables values) */
    double *scratch;       /* MODEL.n_variables values: what a get computes from */
    char *name;            /* the instance name */
    LogFunction log;       /* NULL: errors are not reported */
    void *environment;     /* the importer's environment, for log */
    Callback logger;       /* the importer's logger, for log; NULL: none */
};

typedef struct {
    const char *name;                /* model name in messages */
    const char *instantiation_token; /* FMI 3.0 instantiationToken, FMI 2.0 GUID */
    int n_variables;                 /* value references 0 .. n_variables - 1 */
    const Variable *variables;
    int time;                        /* value reference of the independent variable */
    /* Checks beyond finiteness and bounds, on the values v; logs and returns STATUS_ERROR
     * for a value the model cannot run with. NULL: none. */
    Status (*check)(const Instance *inst, const double *v);
    /* Sets the states of v from their initial-state parameters (in initialization mode and
     * as it ends). */
    void (*initialize)(double *v);
    /* Computes the outputs of v from the other values (direct feedthrough) before outputs
     * are read; v has passed the checks. NULL: the outputs are states, kept up to date. */
    void (*evaluate)(double *v);
    /* Advances the states of v from t to t + h (h > 0, v checked, the inputs held). On
     * STATUS_ERROR (logged), v is as it was. */
    Status (*step)(const Instance *inst, double *v, double t, double h);
} Model;

extern const Model MODEL;

/* Logs an error of inst (printf-like); inst may be a probe with only log and environment. */
void log_error(const Instance *inst, const char *format, ...);

/* The most substeps a step may take; a solver step that needs more is an error. */
#define MAX_SUBSTEPS 10000000.0

/* For a model's step: the number n of equal substeps h / n (s) that make a step of h (s)
 * with substeps of at most solver_step (s): ceil(h / solver_step - 1e-9), at least 1; 0,
 * with the error logged, where that is more than MAX_SUBSTEPS. */
long substep_count(const Instance *inst, double solver_step, double h);

/* For a model's step: STATUS_OK where the n_states states s (MODEL's variables from value
 * reference first on, in order) are finite; else logs them by name with the time t they
 * were reached at and the time t_left of the state kept, and returns STATUS_ERROR. */
Status check_finite_states(const Instance *inst, int first, int n_states, const double *s,
                           double t, double t_left);

Instance *instance_new(const char *name, const char *token, LogFunction log, void *environment,
                       Callback logger);
void instance_free(Instance *inst);
void instance_reset(Instance *inst);
Status instance_enter_initialization(Instance *inst, const char *function, double start_time);
Status instance_exit_initialization(Instance *inst, const char *function);
Status instance_terminate(Instance *inst, const char *function);
Status instance_get(Instance *inst, const char *function, const unsigned int vr[], size_t nvr,
                    double values[], size_t n_values);
Status instance_set(Instance *inst, const char *function, const unsigned int vr[], size_t nvr,
                    const double values[], size_t n_values);
Status instance_do_step(Instance *inst, const char *function, double t, double h);

size_t snapshot_size(void);
Status snapshot_get(Instance *inst, const char *function, void **state);
Status snapshot_set(Instance *inst, const char *function, const void *state);
void snapshot_free(void **state);
Status snapshot_serialize(Instance *inst, const char *function, const void *state, void *bytes,
                          size_t size);
Status snapshot_deserialize(Instance *inst, const char *function, const void *bytes, size_t size,
                            void **state);

#endif
