/* The task's arithmetic, compiled (benchmark/plants/task_kernel.py builds and binds it): the
 * one definition of an error against its set point and of where an error lies, which
 * benchmark.plants.task.TaskSpec calls, and the settling of a control step's rows that
 * benchmark.env.batched_env.PlantEnvBatch.step makes after its plant step.
 *
 * error_of: e = state - set_point; an angle state (wrap[s] != 0) is then wrapped into
 * [-pi, pi) as NumPy computes np.mod(e + pi, 2 pi) - pi (its remainder: fmod, moved by the
 * divisor where the signs differ, +0 for a zero remainder).
 * where: bit b (UNSAFE, FALLEN, OUT_OF_BOUNDS) set when an entry leaves box b's [low, high]
 * (the safety box, the failure box, the declared bounds); NaN compares false, so it is
 * outside every box. No fused or extended-precision arithmetic: the same doubles as NumPy. */
#include <math.h>
#include <stdint.h>

#define PI 3.141592653589793
#define TWO_PI (2.0 * PI)
#define BOXES 3

/* settle's ending of a row (ended[j]) */
#define ENDED_NOT 0
#define ENDED_FAILED 1
#define ENDED_UNBOUNDED 2
#define ENDED_FALL 3

static double wrapped(double e)
{
    double mod = fmod(e + PI, TWO_PI);
    if (mod != 0.0) {
        if (mod < 0.0) mod += TWO_PI;
    } else {
        mod = 0.0;
    }
    return mod - PI;
}

static void error_of(int64_t n, const double *state, const double *set_point,
                     const uint8_t *wrap, double *error)
{
    for (int64_t s = 0; s < n; s++) {
        double e = state[s] - set_point[s];
        error[s] = wrap[s] ? wrapped(e) : e;
    }
}

static uint8_t where(int64_t n, const double *error, const double *low, const double *high,
                     int64_t box_stride)
{
    uint8_t flags = 0;
    for (int b = 0; b < BOXES; b++) {
        const double *lo = low + b * box_stride, *hi = high + b * box_stride;
        for (int64_t s = 0; s < n; s++) {
            if (!(error[s] >= lo[s] && error[s] <= hi[s])) {
                flags |= (uint8_t)(1 << b);
                break;
            }
        }
    }
    return flags;
}

/* errors (k, n) of states (k, n) against set points, row r at set_points + r * stride
 * (stride 0: one set point for all). */
void errors_of(int64_t k, int64_t n, const double *states, const double *set_points,
               int64_t stride, const uint8_t *wrap, double *errors)
{
    for (int64_t r = 0; r < k; r++)
        error_of(n, states + r * n, set_points + r * stride, wrap, errors + r * n);
}

/* flags (k,) of errors (k, n); box b of row r at low + b * box_stride + r * row_stride
 * (row_stride 0: the same boxes for all). */
void classify(int64_t k, int64_t n, const double *errors, const double *low,
              const double *high, int64_t row_stride, int64_t box_stride, uint8_t *flags)
{
    for (int64_t r = 0; r < k; r++)
        flags[r] = where(n, errors + r * n, low + r * row_stride, high + r * row_stride,
                         box_stride);
}

/* The error (n,) of one state against one set point, and its flags in the boxes (3, n):
 * an episode's start. */
uint8_t start(int64_t n, const double *state, const double *set_point, const uint8_t *wrap,
              const double *low, const double *high, double *error)
{
    error_of(n, state, set_point, wrap, error);
    return where(n, error, low, high, n);
}

/* A batch's arrays, fixed for its life: N slots of n states. */
typedef struct {
    int64_t n;
    const double *states;     /* (N, n): the plant batch's states after its step */
    const double *set_points; /* (N, n) */
    const uint8_t *wrap;      /* (n,) */
    double *errors;           /* (N, n): each slot's current error */
    const double *low;        /* (3, N, n): each slot's boxes, box-major */
    const double *high;
    int64_t box_stride;       /* N * n */
    int64_t *steps;           /* (N,): each slot's steps in its episode */
    int64_t episode_steps;
    int64_t terminate_on_violation;
    double *rewards;          /* (N,) outputs, entry j for row j */
    uint8_t *violations;
    uint8_t *terminated;
    uint8_t *truncated;
    uint8_t *ended;           /* ENDED_* */
} batch_t;

/* The rows (slot rows[j], or j where rows is NULL) after their plant step: the step
 * counted; the error of the new state, or, for a row whose plant step failed
 * (failed[j] != 0; failed NULL: none), the last error kept; its flags; a violation where
 * it is unsafe or failed; reward 1 - violation; the ending: the plant failure, else the
 * declared bounds left, else a fall; terminated where it ended (or, with
 * terminate_on_violation, violated). Returns the number of rows that ended. */
int64_t settle(const batch_t *c, int64_t k, const int64_t *rows, const uint8_t *failed)
{
    const int64_t n = c->n;
    int64_t ended = 0;
    for (int64_t j = 0; j < k; j++) {
        const int64_t i = rows ? rows[j] : j;
        const int64_t steps = ++c->steps[i];
        const int plant_failed = failed && failed[j];
        double *error = c->errors + i * n;
        if (!plant_failed) error_of(n, c->states + i * n, c->set_points + i * n, c->wrap, error);
        const uint8_t flags = where(n, error, c->low + i * n, c->high + i * n, c->box_stride);
        const int violation = plant_failed || (flags & 1);
        uint8_t end = ENDED_NOT;
        if (plant_failed) end = ENDED_FAILED;
        else if (flags & 4) end = ENDED_UNBOUNDED;
        else if (flags & 2) end = ENDED_FALL;
        c->truncated[j] = steps >= c->episode_steps;
        c->violations[j] = (uint8_t)violation;
        c->rewards[j] = 1.0 - (double)violation;
        c->terminated[j] = end != ENDED_NOT || (c->terminate_on_violation && violation);
        c->ended[j] = end;
        ended += end != ENDED_NOT;
    }
    return ended;
}
