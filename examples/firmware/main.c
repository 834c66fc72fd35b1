/*
 * A spec's closed-loop scenario on an emulated Cortex-M4F (by default the paper's two-link arm of
 * section 4): the generated single-precision PD+ controller closes the loop at the spec's rate
 * around the generated plant, which the target itself integrates by classical RK4 with the
 * torque held over each period (zero-order hold), saturated by the generated <name>_saturate
 * when the spec has torque limits. This is the arithmetic of pdcodegen's desktop loop (src/pdcodegen/simulate/csim/closed_loop_rk4.c)
 * in float, so the host can compare the two runs sample by sample.
 *
 * Output, over semihosting, one record a line (parsed by run_on_target.py):
 *   scenario robot=.. rate_hz=.. t_final=.. steps=.. print_every=.. q0=a,b,.. dq0=a,b,..
 *   calibration instructions=N ticks=T empty_measurements=M empty_ticks=U
 *                                             SysTick ticks taken by N known instructions and
 *                                             by M measurements of nothing (their overhead)
 *   begin <law>
 *   s <t> <q1> .. <qn> <e1> .. <en>           every print_every steps, e = q - q_d
 *   final <law> e=<|e1|>,..                   at t = t_final
 *   peak <law> e=<max|e1|>,..                 over every step
 *   cost <law> periods=.. trajectory_ticks=.. law_ticks=.. plant_calls=.. plant_ticks=..
 *   end <law>                                 (nonlinear too when the spec has its gains)
 *   done
 * Part of pdcodegen's firmware example (not generated); the robot's code is generated into
 * build/<robot>/gen/<robot>, and scenario.h (written by scenario.py from the spec) names it and
 * holds the spec's simulation settings.
 */
#include <stdint.h>

#include "measure.h"
#include "scenario.h"
#include "text.h"

#define NX (2 * NDOF)
#define LINE_CHARS (64 + (2 * NDOF * 24)) /* a sample: t, q and e, each at most 22 characters */

#define PDC_CAT2(a, b) a##_##b
#define PDC_CAT(a, b) PDC_CAT2(a, b)
#define PDC_FN(f) PDC_CAT(ROBOT, f) /* PDC_FN(gravity) is <robot>_gravity */

/* A robot with run-time parameters takes them first: the spec's values here. */
#if ROBOT_HAS_RUNTIME_PARAMETERS
#define PDC_P &PDC_FN(default_params),
#else
#define PDC_P
#endif

#define EMPTY_MEASUREMENTS 20000u

struct controller {
    const char *name;
    int nonlinear;
    const float *kp;
    const float *kv;
    const float *alpha;
    const float *beta;
};

/* SysTick ticks spent in each generated function, summed over a run. */
struct cost {
    uint32_t periods;
    uint32_t plant_calls;
    uint64_t trajectory_ticks;
    uint64_t law_ticks;
    uint64_t plant_ticks;
};

/* What a control-loop interrupt does each period: read the state, compute the torque. */
static void control(const struct controller *c, float t, const float x[NX], float e[NDOF],
                    float tau[NDOF], struct cost *cost)
{
    float q_d[NDOF];
    float dq_d[NDOF];
    float ddq_d[NDOF];
    int i;
    uint32_t start = measure_start();
    PDC_FN(desired_trajectory)(PDC_P t, q_d, dq_d, ddq_d);
    cost->trajectory_ticks += measure_ticks_since(start);
    start = measure_start();
    if (c->nonlinear != 0) {
        PDC_FN(pdplus_nonlinear)(PDC_P x, &x[NDOF], q_d, dq_d, ddq_d, c->kp, c->kv, c->alpha,
                                 c->beta, tau);
    } else {
        PDC_FN(pdplus_linear)(PDC_P x, &x[NDOF], q_d, dq_d, ddq_d, c->kp, c->kv, tau);
    }
    cost->law_ticks += measure_ticks_since(start);
#if ROBOT_HAS_TORQUE_LIMITS
    PDC_FN(saturate)(PDC_P tau); /* as the desktop loop: the drives receive at most the limits */
#endif
    cost->periods++;
    for (i = 0; i < NDOF; ++i) {
        e[i] = x[i] - q_d[i];
    }
}

/* dx/dt of the plant under the held torque. */
static void plant(const float x[NX], const float tau[NDOF], float dx[NX], struct cost *cost)
{
    int i;
    const uint32_t start = measure_start();
    PDC_FN(forward_dynamics)(PDC_P x, &x[NDOF], tau, &dx[NDOF]);
    cost->plant_ticks += measure_ticks_since(start);
    cost->plant_calls++;
    for (i = 0; i < NDOF; ++i) {
        dx[i] = x[NDOF + i];
    }
}

static void axpy(float out[NX], const float x[NX], float h, const float k[NX])
{
    int i;
    for (i = 0; i < NX; ++i) {
        out[i] = x[i] + (h * k[i]);
    }
}

static void run(const struct controller *c)
{
    const float h = 1.0f / (float)RATE_HZ;
    float x[NX];
    float k1[NX];
    float k2[NX];
    float k3[NX];
    float k4[NX];
    float tmp[NX];
    float e[NDOF];
    float tau[NDOF];
    float peak[NDOF];
    struct cost cost = {0u, 0u, 0u, 0u, 0u};
    char line[LINE_CHARS];
    char *p;
    uint32_t step;
    int i;

    for (i = 0; i < NDOF; ++i) {
        x[i] = q0[i];
        x[NDOF + i] = dq0[i];
        peak[i] = 0.0f;
    }
    text_line(line, text_put(text_put(line, "begin "), c->name));
    for (step = 0u; step <= STEPS; ++step) {
        const float t = (float)step * h;
        control(c, t, x, e, tau, &cost);
        for (i = 0; i < NDOF; ++i) {
            const float magnitude = (e[i] < 0.0f) ? -e[i] : e[i];
            peak[i] = (magnitude > peak[i]) ? magnitude : peak[i];
        }
        if (((step % PRINT_EVERY) == 0u) || (step == STEPS)) {
            p = text_fixed(text_put(line, "s "), (double)t);
            for (i = 0; i < NDOF; ++i) {
                p = text_fixed(text_put(p, " "), (double)x[i]);
            }
            for (i = 0; i < NDOF; ++i) {
                p = text_fixed(text_put(p, " "), (double)e[i]);
            }
            text_line(line, p);
        }
        if (step == STEPS) {
            break;
        }
        plant(x, tau, k1, &cost);
        axpy(tmp, x, 0.5f * h, k1);
        plant(tmp, tau, k2, &cost);
        axpy(tmp, x, 0.5f * h, k2);
        plant(tmp, tau, k3, &cost);
        axpy(tmp, x, h, k3);
        plant(tmp, tau, k4, &cost);
        for (i = 0; i < NX; ++i) {
            x[i] += (h / 6.0f) * (k1[i] + (2.0f * k2[i]) + (2.0f * k3[i]) + k4[i]);
        }
    }
    for (i = 0; i < NDOF; ++i) {
        e[i] = (e[i] < 0.0f) ? -e[i] : e[i];
    }
    text_line(line, text_floats(text_put(text_put(line, "final "), c->name), " e=", e, NDOF));
    text_line(line, text_floats(text_put(text_put(line, "peak "), c->name), " e=", peak, NDOF));
    p = text_uint(text_put(text_put(text_put(line, "cost "), c->name), " periods="), cost.periods);
    p = text_uint(text_put(p, " trajectory_ticks="), cost.trajectory_ticks);
    p = text_uint(text_put(p, " law_ticks="), cost.law_ticks);
    p = text_uint(text_put(p, " plant_calls="), cost.plant_calls);
    p = text_uint(text_put(p, " plant_ticks="), cost.plant_ticks);
    text_line(line, p);
    text_line(line, text_put(text_put(line, "end "), c->name));
}

int main(void)
{
    static const struct controller linear = {
        "linear", 0, PDC_FN(linear_kp), PDC_FN(linear_kv), 0, 0,
    };
#if ROBOT_HAS_NONLINEAR_GAINS
    static const struct controller nonlinear = {
        "nonlinear",           1, PDC_FN(nonlinear_kp),    PDC_FN(nonlinear_kv),
        PDC_FN(nonlinear_alpha), PDC_FN(nonlinear_beta),
    };
#endif
    char line[LINE_CHARS];
    char *p;

    measure_init();
    p = text_put(text_put(line, "scenario robot="), ROBOT_NAME);
    p = text_uint(text_put(p, " rate_hz="), RATE_HZ);
    p = text_fixed(text_put(p, " t_final="), (double)T_FINAL_S);
    p = text_uint(text_put(p, " steps="), STEPS);
    p = text_uint(text_put(p, " print_every="), PRINT_EVERY);
    p = text_floats(p, " q0=", q0, NDOF);
    p = text_floats(p, " dq0=", dq0, NDOF);
    text_line(line, p);
    p = text_uint(text_put(line, "calibration instructions="), MEASURE_CALIBRATION_INSTRUCTIONS);
    p = text_uint(text_put(p, " ticks="), measure_calibrate());
    p = text_uint(text_put(p, " empty_measurements="), EMPTY_MEASUREMENTS);
    p = text_uint(text_put(p, " empty_ticks="), measure_nothing(EMPTY_MEASUREMENTS));
    text_line(line, p);

    run(&linear);
#if ROBOT_HAS_NONLINEAR_GAINS
    run(&nonlinear);
#endif
    text_line(line, text_put(line, "done"));
    return 0;
}
