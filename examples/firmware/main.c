/*
 * The paper's two-link scenario (section 4) on an emulated Cortex-M4F: the generated
 * single-precision PD+ controller closes the loop at 1 kHz around the generated plant, which the
 * target itself integrates by classical RK4 with the torque held over each period (zero-order
 * hold). This is the arithmetic of pdcodegen's desktop loop (src/pdcodegen/csim/closed_loop_rk4.c)
 * in float, so the host can compare the two runs sample by sample.
 *
 * Output, over semihosting, one record a line (parsed by run_on_target.py):
 *   scenario rate_hz=.. t_final=.. steps=.. print_every=.. q0=a,b dq0=a,b
 *   calibration instructions=N ticks=T empty_measurements=M empty_ticks=U
 *                                             SysTick ticks taken by N known instructions and
 *                                             by M measurements of nothing (their overhead)
 *   begin <law>
 *   s <t> <q1> <q2> <e1> <e2>                 every print_every steps, e = q - q_d
 *   final <law> e=<|e1|>,<|e2|>               at t = t_final
 *   peak <law> e=<max|e1|>,<max|e2|>          over every step
 *   cost <law> periods=.. trajectory_ticks=.. law_ticks=.. plant_calls=.. plant_ticks=..
 *   end <law>
 * Part of pdcodegen's firmware example (not generated); the robot's code is build/gen/twolink.
 */
#include <stdint.h>

#include "semihosting.h"
#include "twolink.h"

#define NDOF TWOLINK_NDOF
#define NX (2 * NDOF)

/* The scenario of derive/twolink.yaml (simulation:); run_on_target.py checks they still agree. */
#define RATE_HZ 1000
#define T_FINAL_S 20
#define STEPS ((uint32_t)RATE_HZ * T_FINAL_S)
#define PRINT_EVERY 10 /* steps between printed samples: every 10 ms */
static const float q0[NDOF] = {0.0f, 0.0f};
static const float dq0[NDOF] = {0.0f, 0.0f};

/* SysTick, counting down at the core clock; under QEMU -icount the clock is instruction-driven. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu
#define CALIBRATION_LOOPS 100000u /* two instructions each */
#define EMPTY_MEASUREMENTS 20000u

struct controller {
    const char *name;
    int nonlinear;
    const float *kp, *kv, *alpha, *beta;
};

/* SysTick ticks spent in each generated function, summed over a run. */
struct cost {
    uint32_t periods, plant_calls;
    uint64_t trajectory_ticks, law_ticks, plant_ticks;
};

/*
 * Under -icount shift=0 one tick of the 25 MHz SysTick is 40 instructions, so one measurement
 * is coarse and, in a loop of fixed length, biased by the phase it keeps starting at. Spinning
 * 3k instructions first, k cycling through 1..40 (3 and 40 coprime), starts the measurements at
 * every phase of the tick equally often: summed ticks times 40 then count instructions.
 */
#define DITHER_PERIOD 40u
static uint32_t dither_phase;

static uint32_t start_measurement(void)
{
    register uint32_t spins __asm__("r0") = dither_phase + 1u;
    dither_phase = (dither_phase + 1u) % DITHER_PERIOD;
    __asm__ volatile("1: subs %0, %0, #1\n\tnop\n\tbne 1b" : "+r"(spins) : : "cc");
    return SYST_CVR;
}

static uint32_t ticks_since(uint32_t start)
{
    return (start - SYST_CVR) & SYST_MASK;
}

/* What a control-loop interrupt does each period: read the state, compute the torque. */
static void control(const struct controller *c, float t, const float x[NX], float e[NDOF],
                    float tau[NDOF], struct cost *cost)
{
    float q_d[NDOF], dq_d[NDOF], ddq_d[NDOF];
    int i;
    uint32_t start = start_measurement();
    twolink_desired_trajectory(t, q_d, dq_d, ddq_d);
    cost->trajectory_ticks += ticks_since(start);
    start = start_measurement();
    if (c->nonlinear) {
        twolink_pdplus_nonlinear(x, x + NDOF, q_d, dq_d, ddq_d, c->kp, c->kv, c->alpha, c->beta,
                                 tau);
    } else {
        twolink_pdplus_linear(x, x + NDOF, q_d, dq_d, ddq_d, c->kp, c->kv, tau);
    }
    cost->law_ticks += ticks_since(start);
    cost->periods++;
    for (i = 0; i < NDOF; ++i) {
        e[i] = x[i] - q_d[i];
    }
}

/* dx/dt of the plant under the held torque. */
static void plant(const float x[NX], const float tau[NDOF], float dx[NX], struct cost *cost)
{
    int i;
    const uint32_t start = start_measurement();
    twolink_forward_dynamics(x, x + NDOF, tau, dx + NDOF);
    cost->plant_ticks += ticks_since(start);
    cost->plant_calls++;
    for (i = 0; i < NDOF; ++i) {
        dx[i] = x[NDOF + i];
    }
}

static void axpy(float out[NX], const float x[NX], float h, const float k[NX])
{
    int i;
    for (i = 0; i < NX; ++i) {
        out[i] = x[i] + h * k[i];
    }
}

/* ---- Text output without printf: fixed-point decimals, exact to 5e-10. ---- */

static char *put_text(char *p, const char *text)
{
    while (*text != '\0') {
        *p++ = *text++;
    }
    return p;
}

static char *put_uint(char *p, uint64_t value)
{
    char digits[20];
    int n = 0;
    do {
        digits[n++] = (char)('0' + (int)(value % 10u));
        value /= 10u;
    } while (value != 0u);
    while (n > 0) {
        *p++ = digits[--n];
    }
    return p;
}

static char *put_fixed(char *p, float value)
{
    double v = (double)value;
    uint64_t scaled;
    uint32_t fraction, unit;
    if (!(v > -1e9 && v < 1e9)) {
        return put_text(p, "nan");
    }
    if (v < 0.0) {
        *p++ = '-';
        v = -v;
    }
    scaled = (uint64_t)(v * 1e9 + 0.5);
    p = put_uint(p, scaled / 1000000000u);
    *p++ = '.';
    fraction = (uint32_t)(scaled % 1000000000u);
    for (unit = 100000000u; unit > 0u; unit /= 10u) {
        *p++ = (char)('0' + (int)(fraction / unit % 10u));
    }
    return p;
}

static char *put_vector(char *p, const char *key, const float v[NDOF])
{
    int i;
    p = put_text(p, key);
    for (i = 0; i < NDOF; ++i) {
        if (i > 0) {
            *p++ = ',';
        }
        p = put_fixed(p, v[i]);
    }
    return p;
}

static void put_line(char *line, char *end)
{
    *end++ = '\n';
    *end = '\0';
    semihosting_write(line);
}

/* ---- The closed loop. ---- */

static void run(const struct controller *c)
{
    const float h = 1.0f / (float)RATE_HZ;
    float x[NX], k1[NX], k2[NX], k3[NX], k4[NX], tmp[NX];
    float e[NDOF], tau[NDOF], peak[NDOF] = {0.0f, 0.0f};
    struct cost cost = {0u, 0u, 0u, 0u, 0u};
    char line[160], *p;
    uint32_t step;
    int i;

    for (i = 0; i < NDOF; ++i) {
        x[i] = q0[i];
        x[NDOF + i] = dq0[i];
    }
    p = put_text(put_text(line, "begin "), c->name);
    put_line(line, p);
    for (step = 0u; step <= STEPS; ++step) {
        const float t = (float)step * h;
        control(c, t, x, e, tau, &cost);
        for (i = 0; i < NDOF; ++i) {
            const float magnitude = e[i] < 0.0f ? -e[i] : e[i];
            peak[i] = magnitude > peak[i] ? magnitude : peak[i];
        }
        if (step % PRINT_EVERY == 0u || step == STEPS) {
            p = put_fixed(put_text(line, "s "), t);
            for (i = 0; i < NDOF; ++i) {
                p = put_fixed(put_text(p, " "), x[i]);
            }
            for (i = 0; i < NDOF; ++i) {
                p = put_fixed(put_text(p, " "), e[i]);
            }
            put_line(line, p);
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
            x[i] += h / 6.0f * (k1[i] + 2.0f * k2[i] + 2.0f * k3[i] + k4[i]);
        }
    }
    for (i = 0; i < NDOF; ++i) {
        e[i] = e[i] < 0.0f ? -e[i] : e[i];
    }
    p = put_vector(put_text(put_text(line, "final "), c->name), " e=", e);
    put_line(line, p);
    p = put_vector(put_text(put_text(line, "peak "), c->name), " e=", peak);
    put_line(line, p);
    p = put_uint(put_text(put_text(put_text(line, "cost "), c->name), " periods="), cost.periods);
    p = put_uint(put_text(p, " trajectory_ticks="), cost.trajectory_ticks);
    p = put_uint(put_text(p, " law_ticks="), cost.law_ticks);
    p = put_uint(put_text(p, " plant_calls="), cost.plant_calls);
    p = put_uint(put_text(p, " plant_ticks="), cost.plant_ticks);
    put_line(line, p);
    p = put_text(put_text(line, "end "), c->name);
    put_line(line, p);
}

/* SysTick ticks taken by 2 * CALIBRATION_LOOPS instructions: converts ticks to instructions. */
static uint32_t calibrate(void)
{
    register uint32_t loops __asm__("r0") = CALIBRATION_LOOPS;
    const uint32_t start = SYST_CVR;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(loops) : : "cc");
    return ticks_since(start);
}

/* Ticks of EMPTY_MEASUREMENTS measurements around nothing, the way struct cost is summed. */
static uint64_t measure_nothing(void)
{
    struct cost cost = {0u, 0u, 0u, 0u, 0u};
    uint32_t k;
    for (k = 0u; k < EMPTY_MEASUREMENTS; ++k) {
        const uint32_t start = start_measurement();
        __asm__ volatile("" ::: "memory");
        cost.law_ticks += ticks_since(start);
    }
    return cost.law_ticks;
}

int main(void)
{
    static const struct controller linear = {
        "linear", 0, twolink_linear_kp, twolink_linear_kv, 0, 0,
    };
    static const struct controller nonlinear = {
        "nonlinear",           1, twolink_nonlinear_kp,    twolink_nonlinear_kv,
        twolink_nonlinear_alpha, twolink_nonlinear_beta,
    };
    char line[160], *p;

    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u; /* enabled, core clock, no interrupt */

    p = put_uint(put_text(line, "scenario rate_hz="), RATE_HZ);
    p = put_uint(put_text(p, " t_final="), T_FINAL_S);
    p = put_uint(put_text(p, " steps="), STEPS);
    p = put_uint(put_text(p, " print_every="), PRINT_EVERY);
    p = put_vector(p, " q0=", q0);
    p = put_vector(p, " dq0=", dq0);
    put_line(line, p);
    p = put_uint(put_text(line, "calibration instructions="), 2u * CALIBRATION_LOOPS);
    p = put_uint(put_text(p, " ticks="), calibrate());
    p = put_uint(put_text(p, " empty_measurements="), EMPTY_MEASUREMENTS);
    p = put_uint(put_text(p, " empty_ticks="), measure_nothing());
    put_line(line, p);

    run(&linear);
    run(&nonlinear);
    semihosting_write("done\n");
    return 0;
}
