/* Times pdcodegen's generated kernels against the Pinocchio-on-CasADi peer's, side by side.
 *
 *   casadi_peer_timing REPEATS CALLS
 *
 * A glue unit written by bench/bench_casadi_peer.py per robot defines
 *
 *   const int bench_ndof;
 *   const int bench_kernels;                      (KERNELS below, in this order)
 *   const bench_kernel bench_generated[], bench_peer[];
 *
 * each entry a thin wrapper f(in, out) around <name>_<kernel> or the CasADi-generated
 * peer_<kernel> (its work arrays static in the glue), so both sides are called the same way.
 * The inputs of a kernel are taken from one table of STATES random states, 8 vectors each
 * (q, dq, tau, q_d, dq_d, ddq_d, kp, kv: angles, rates and torques in [-3, 3], gains in [1, 100]).
 *
 * First every kernel's outputs are compared on the whole table (largest norm-wise relative
 * difference max_k |a - b|_inf / |b|_inf): line "check KERNEL D". Then each repeat times every
 * kernel's two sides back to back, the order alternating, on the process CPU-time clock
 * (CLOCK_PROCESS_CPUTIME_ID: time the process was not scheduled is not counted): line
 * "time KERNEL REPEAT generated_ns peer_ns". Every output feeds a checksum, so no call is dead.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void (*bench_kernel)(const double *const *in, double *out);
extern const int bench_ndof;
extern const int bench_kernels;
extern const bench_kernel bench_generated[];
extern const bench_kernel bench_peer[];

#define STATES 1024
#define VECTORS 8 /* q, dq, tau, q_d, dq_d, ddq_d, kp, kv */
#define MAX_INPUTS 7

struct kernel_info {
    const char *name;
    int matrix; /* output n x n, else n */
    int inputs;
    int which[MAX_INPUTS]; /* indices into the state's VECTORS */
};

static const struct kernel_info KERNELS[] = {
    {"mass_matrix", 1, 1, {0}},
    {"coriolis_matrix", 1, 2, {0, 1}},
    {"gravity", 0, 1, {0}},
    {"forward_dynamics", 0, 3, {0, 1, 2}},
    {"pdplus_linear", 0, 7, {0, 1, 3, 4, 5, 6, 7}},
};

static double *table;

static double cpu_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static void inputs_of(int kernel, long state, const double **in)
{
    const int n = bench_ndof;
    const double *x = table + (size_t)(state % STATES) * VECTORS * n;
    int j;
    for (j = 0; j < KERNELS[kernel].inputs; ++j)
        in[j] = x + KERNELS[kernel].which[j] * n;
}

static double run(bench_kernel f, int kernel, long calls, double *out, int size, double *checksum)
{
    const double *in[MAX_INPUTS];
    double sum = 0.0, start;
    long i;
    int j;
    start = cpu_ns();
    for (i = 0; i < calls; ++i) {
        inputs_of(kernel, i, in);
        f(in, out);
        for (j = 0; j < size; ++j)
            sum += out[j];
    }
    *checksum += sum;
    return (cpu_ns() - start) / (double)calls;
}

int main(int argc, char **argv)
{
    const int n = bench_ndof;
    const int repeats = argc > 1 ? atoi(argv[1]) : 11;
    const long calls = argc > 2 ? atol(argv[2]) : 20000;
    double *a = malloc(sizeof(double) * (size_t)n * (size_t)n);
    double *b = malloc(sizeof(double) * (size_t)n * (size_t)n);
    double checksum = 0.0;
    unsigned long seed = 12345;
    long k;
    int kernel, r;

    if ((int)(sizeof KERNELS / sizeof KERNELS[0]) != bench_kernels) {
        fprintf(stderr, "glue has %d kernels, the harness %d\n", bench_kernels,
                (int)(sizeof KERNELS / sizeof KERNELS[0]));
        return 2;
    }
    table = malloc(sizeof(double) * STATES * VECTORS * (size_t)n);
    if (!table || !a || !b)
        return 1;
    /* the LCG of bench/handwritten/bench_driver.c */
    for (k = 0; k < (long)STATES * VECTORS * n; ++k) {
        const int vector = (int)((k / n) % VECTORS);
        double u;
        seed = seed * 6364136223846793005UL + 1442695040888963407UL;
        u = (double)(seed >> 11) / 9007199254740992.0;
        table[k] = vector >= 6 ? 1.0 + 99.0 * u : 6.0 * u - 3.0;
    }
    for (kernel = 0; kernel < bench_kernels; ++kernel) {
        const int size = KERNELS[kernel].matrix ? n * n : n;
        double worst = 0.0;
        for (k = 0; k < STATES; ++k) {
            const double *in[MAX_INPUTS];
            double diff = 0.0, scale = 0.0;
            int j;
            inputs_of(kernel, k, in);
            bench_generated[kernel](in, a);
            bench_peer[kernel](in, b);
            for (j = 0; j < size; ++j) {
                diff = fmax(diff, fabs(a[j] - b[j]));
                scale = fmax(scale, fabs(b[j]));
            }
            /* NaN anywhere is a failure, not a small difference */
            diff = diff == diff ? (scale > 0.0 ? diff / scale : diff) : INFINITY;
            worst = fmax(worst, diff);
        }
        printf("check %s %.3e\n", KERNELS[kernel].name, worst);
    }
    for (kernel = 0; kernel < bench_kernels; ++kernel) { /* warm-up */
        const int size = KERNELS[kernel].matrix ? n * n : n;
        run(bench_generated[kernel], kernel, calls / 4, a, size, &checksum);
        run(bench_peer[kernel], kernel, calls / 4, b, size, &checksum);
    }
    for (r = 0; r < repeats; ++r)
        for (kernel = 0; kernel < bench_kernels; ++kernel) {
            const int size = KERNELS[kernel].matrix ? n * n : n;
            double g, p;
            if ((r + kernel) % 2 == 0) {
                g = run(bench_generated[kernel], kernel, calls, a, size, &checksum);
                p = run(bench_peer[kernel], kernel, calls, b, size, &checksum);
            } else {
                p = run(bench_peer[kernel], kernel, calls, b, size, &checksum);
                g = run(bench_generated[kernel], kernel, calls, a, size, &checksum);
            }
            printf("time %s %d %.3f %.3f\n", KERNELS[kernel].name, r, g, p);
        }
    fprintf(stderr, "checksum %g\n", checksum);
    free(table);
    free(a);
    free(b);
    return checksum == checksum ? 0 : 3;
}
