/*
 * What each public function of the generated code costs on the Cortex-M4F, in the precision it
 * was generated in (float or double): peak stack, including newlib's libm and libgcc's soft
 * double routines it calls, and mean instructions per call over STATES pseudo-random states.
 * Built by `make probe [SPEC=...]` for the spec's robot (scenario.h names it) and run by
 * size_report.py, once per precision.
 *
 * Output, over semihosting:
 *   probe precision=<float|double>
 *   calibration instructions=N ticks=T
 *   function <name> stack=<bytes> ticks=<ticks> calls=<calls>   "nothing" first: the overhead
 *   done
 * Part of pdcodegen's firmware example (not generated).
 */
#include <stdint.h>

#include "measure.h"
#include "scenario.h"
#include "text.h"

#define PDC_CAT2(a, b) a##_##b
#define PDC_CAT(a, b) PDC_CAT2(a, b)
#define PDC_FN(f) PDC_CAT(ROBOT, f) /* PDC_FN(gravity) is <robot>_gravity */

/* A robot with run-time parameters takes them first: the spec's values here. */
#if ROBOT_HAS_RUNTIME_PARAMETERS
#define PDC_P &PDC_FN(default_params),
#else
#define PDC_P
#endif

#if ROBOT_SINGLE_PRECISION
typedef float real;
#define PRECISION "float"
#else
typedef double real;
#define PRECISION "double"
#endif

#define STATES 50u
#define REPEATS 40u /* calls per state: one per phase of the measurement dither */
#define STACK_LIMIT 8192u

static struct {
    real t;
    real q[NDOF];
    real dq[NDOF];
    real q_d[NDOF];
    real dq_d[NDOF];
    real ddq_d[NDOF];
    real tau[NDOF];
} in;
static struct {
    real matrix[NDOF * NDOF];
    real vector[NDOF];
    real dq_d[NDOF];
    real ddq_d[NDOF];
} out;

/* States in [-3, 3) from a fixed linear congruential sequence: the same on every run. */
static void next_state(uint32_t *seed)
{
    real *fields[] = {in.q, in.dq, in.q_d, in.dq_d, in.ddq_d, in.tau};
    uint32_t f;
    int i;
    for (f = 0u; f < (sizeof(fields) / sizeof(fields[0])); ++f) {
        for (i = 0; i < NDOF; ++i) {
            *seed = (*seed * 1664525u) + 1013904223u;
            fields[f][i] = (real)(*seed >> 8) / (real)16777216.0 * (real)6.0 - (real)3.0;
        }
    }
    in.t = in.q[0] + (real)3.0;
}

static void nothing(void)
{
    __asm__ volatile("" ::: "memory");
}

static void mass_matrix(void)
{
    PDC_FN(mass_matrix)(PDC_P in.q, out.matrix);
}

static void coriolis_matrix(void)
{
    PDC_FN(coriolis_matrix)(PDC_P in.q, in.dq, out.matrix);
}

static void gravity(void)
{
    PDC_FN(gravity)(PDC_P in.q, out.vector);
}

static void forward_dynamics(void)
{
    PDC_FN(forward_dynamics)(PDC_P in.q, in.dq, in.tau, out.vector);
}

static void pdplus_linear(void)
{
    PDC_FN(pdplus_linear)(PDC_P in.q, in.dq, in.q_d, in.dq_d, in.ddq_d, PDC_FN(linear_kp),
                          PDC_FN(linear_kv), out.vector);
}

#if ROBOT_HAS_NONLINEAR_GAINS
static void pdplus_nonlinear(void)
{
    PDC_FN(pdplus_nonlinear)(PDC_P in.q, in.dq, in.q_d, in.dq_d, in.ddq_d, PDC_FN(nonlinear_kp),
                             PDC_FN(nonlinear_kv), PDC_FN(nonlinear_alpha),
                             PDC_FN(nonlinear_beta), out.vector);
}
#endif

/* computed torque and PD + gravity with the linear law's gains: a cost probe, not a loop */
static void computed_torque(void)
{
    PDC_FN(computed_torque)(PDC_P in.q, in.dq, in.q_d, in.dq_d, in.ddq_d, PDC_FN(linear_kp),
                            PDC_FN(linear_kv), out.vector);
}

static void pd_gravity(void)
{
    PDC_FN(pd_gravity)(PDC_P in.q, in.dq, in.q_d, PDC_FN(linear_kp), PDC_FN(linear_kv),
                       out.vector);
}

#if ROBOT_HAS_TORQUE_LIMITS
static void saturate(void)
{
    PDC_FN(saturate)(in.tau);
}
#endif

static void desired_trajectory(void)
{
    PDC_FN(desired_trajectory)(in.t, out.vector, out.dq_d, out.ddq_d);
}

struct probe {
    const char *name;
    void (*call)(void);
};

static void report(const struct probe *probe)
{
    char line[160];
    char *p;
    uint32_t seed = 12345u;
    uint32_t state;
    uint32_t repeat;
    uint32_t stack = 0u;
    uint64_t ticks = 0u;
    for (state = 0u; state < STATES; ++state) {
        next_state(&seed);
        const uint32_t used = measure_stack(probe->call, STACK_LIMIT);
        stack = (used > stack) ? used : stack;
        for (repeat = 0u; repeat < REPEATS; ++repeat) {
            const uint32_t start = measure_start();
            probe->call();
            ticks += measure_ticks_since(start);
        }
    }
    p = text_put(text_put(line, "function "), probe->name);
    p = text_uint(text_put(p, " stack="), stack);
    p = text_uint(text_put(p, " ticks="), ticks);
    p = text_uint(text_put(p, " calls="), (uint64_t)STATES * REPEATS);
    text_line(line, p);
}

int main(void)
{
    static const struct probe probes[] = {
        {"nothing", nothing},
        {ROBOT_NAME "_mass_matrix", mass_matrix},
        {ROBOT_NAME "_coriolis_matrix", coriolis_matrix},
        {ROBOT_NAME "_gravity", gravity},
        {ROBOT_NAME "_forward_dynamics", forward_dynamics},
        {ROBOT_NAME "_pdplus_linear", pdplus_linear},
#if ROBOT_HAS_NONLINEAR_GAINS
        {ROBOT_NAME "_pdplus_nonlinear", pdplus_nonlinear},
#endif
        {ROBOT_NAME "_computed_torque", computed_torque},
        {ROBOT_NAME "_pd_gravity", pd_gravity},
        {ROBOT_NAME "_desired_trajectory", desired_trajectory},
#if ROBOT_HAS_TORQUE_LIMITS
        {ROBOT_NAME "_saturate", saturate},
#endif
    };
    char line[160];
    char *p;
    uint32_t k;

    measure_init();
    text_line(line, text_put(line, "probe precision=" PRECISION));
    p = text_uint(text_put(line, "calibration instructions="), MEASURE_CALIBRATION_INSTRUCTIONS);
    p = text_uint(text_put(p, " ticks="), measure_calibrate());
    text_line(line, p);
    for (k = 0u; k < (sizeof(probes) / sizeof(probes[0])); ++k) {
        report(&probes[k]);
    }
    text_line(line, text_put(line, "done"));
    return 0;
}
