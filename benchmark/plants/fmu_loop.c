/* One control period of many FMU instances in one call: the loop of
 * benchmark.plants.batched.FMUPlantBatch.step, in C (benchmark/plants/fmu_loop.py builds it).
 *
 * For each row j, instance i = rows[j] (j where rows is NULL): write its inputs (the action
 * actions + j * m clipped to [action_low, action_high], then, where disturbances is not
 * NULL, the disturbances + j * d), set them, doStep from t = clock[i] * h over h, count the
 * step (clock[i] += 1), get its state into states + i * n_out, and check that it is finite.
 * The calls and their order are FMUPlant.step's. codes[j] is 0, or (stage << 8) | status
 * for the call that failed (stage 1 set, 2 doStep, 3 get; status >= 2, Discard or worse),
 * (TERMINATE << 8) | status for an FMI 3.0 doStep below Error that set terminateSimulation,
 * (EARLY_RETURN << 8) | status for one below Discard that set earlyReturn, NO_INSTANCE << 8
 * for an instance of address 0, or NONFINITE << 8 for a state that is not finite; the
 * row's later calls are then not made. To that, bit WARNED + stage - 1 is added for each
 * call that returned Warning (status 1: done, its result used). Returns the number of rows
 * with a code (failed or warned). */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define WARNING 1
#define FAILED 2
#define ERROR 3
#define NO_INSTANCE 4
#define NONFINITE 5
#define TERMINATE 6
#define EARLY_RETURN 7
#define WARNED 16

typedef int (*set3_f)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*get3_f)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*do3_f)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*set2_f)(void *, const uint32_t *, size_t, const double *);
typedef int (*get2_f)(void *, const uint32_t *, size_t, double *);
typedef int (*do2_f)(void *, double, double, int);

/* A batch's arrays and the model's functions, fixed for its life. */
typedef struct {
    void *const *instances; /* (N,): each instance's address, 0 while it has none */
    int64_t *clock;         /* (N,): steps since each instance's reset */
    double h;               /* the control period, s */
    void *set, *do_step, *get;
    const uint32_t *in_vr;  /* (n_in,): the actions' then the disturbances' references */
    size_t n_in, m;         /* inputs, of which actions */
    double *inputs;         /* (N, n_in) */
    const double *action_low, *action_high; /* (m,) */
    const uint32_t *out_vr; /* (n_out,) */
    size_t n_out;
    double *states;         /* (N, n_out) */
    int32_t *codes;         /* (N,) outputs, entry j for row j */
    int32_t fmi3;
} fmu_batch_t;

static void write_inputs(const fmu_batch_t *b, double *in, const double *action,
                         const double *disturbance)
{
    for (size_t a = 0; a < b->m; a++) {
        double v = action[a], low = b->action_low[a], high = b->action_high[a];
        in[a] = v < low ? low : v > high ? high : v;
    }
    if (disturbance)
        for (size_t d = 0; d < b->n_in - b->m; d++) in[b->m + d] = disturbance[d];
}

static int32_t advance(const fmu_batch_t *b, int64_t i)
{
    void *c = b->instances[i];
    double *in = b->inputs + i * b->n_in, *out = b->states + i * b->n_out;
    double t = (double)b->clock[i] * b->h;
    int status;
    int32_t warned = 0; /* the WARNED bits */
    if (c == NULL) return NO_INSTANCE << 8;
    if (b->fmi3) {
        bool event = false, terminate = false, early = false;
        double last = t;
        if ((status = ((set3_f)b->set)(c, b->in_vr, b->n_in, in, b->n_in)) >= FAILED)
            return (1 << 8) | status;
        warned |= (status == WARNING) << WARNED;
        status = ((do3_f)b->do_step)(c, t, b->h, false, &event, &terminate, &early, &last);
        if (status >= ERROR) return warned | (2 << 8) | status;
        if (terminate) return warned | (TERMINATE << 8) | status;
        if (status >= FAILED) return warned | (2 << 8) | status;
        if (early) return warned | (EARLY_RETURN << 8) | status;
        warned |= (status == WARNING) << (WARNED + 1);
        b->clock[i] += 1;
        if ((status = ((get3_f)b->get)(c, b->out_vr, b->n_out, out, b->n_out)) >= FAILED)
            return warned | (3 << 8) | status;
        warned |= (status == WARNING) << (WARNED + 2);
    } else {
        if ((status = ((set2_f)b->set)(c, b->in_vr, b->n_in, in)) >= FAILED)
            return (1 << 8) | status;
        warned |= (status == WARNING) << WARNED;
        if ((status = ((do2_f)b->do_step)(c, t, b->h, 0)) >= FAILED)
            return warned | (2 << 8) | status;
        warned |= (status == WARNING) << (WARNED + 1);
        b->clock[i] += 1;
        if ((status = ((get2_f)b->get)(c, b->out_vr, b->n_out, out)) >= FAILED)
            return warned | (3 << 8) | status;
        warned |= (status == WARNING) << (WARNED + 2);
    }
    for (size_t s = 0; s < b->n_out; s++)
        if (!isfinite(out[s])) return warned | NONFINITE << 8;
    return warned;
}

int64_t step_batch(const fmu_batch_t *b, int64_t k, const int64_t *rows, const double *actions,
                   const double *disturbances)
{
    int64_t failed = 0;
    const size_t d = b->n_in - b->m;
    for (int64_t j = 0; j < k; j++) {
        int64_t i = rows ? rows[j] : j;
        write_inputs(b, b->inputs + i * b->n_in, actions + j * b->m,
                     disturbances ? disturbances + j * d : NULL);
        int32_t code = advance(b, i);
        b->codes[j] = code;
        failed += code != 0;
    }
    return failed;
}
