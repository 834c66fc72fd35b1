/* Times the generated twolink_pdplus_linear against the hand-written one, interleaved.
 *
 * Both live in their own translation units and are called through the same loop, over the same
 * table of states (so neither is constant-folded), and every result feeds a checksum the loop
 * must compute (so neither is dead code). Prints one line per repeat: "generated_ns hand_ns",
 * then the largest relative difference between the two results.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "twolink.h"
#include "twolink_pdplus.h"

#define STATES 1024

typedef void (*law)(const double *, const double *, const double *, const double *,
                    const double *, const double *, const double *, double *);

static double input[STATES][7][2];

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t); /* CPU time: waits on a busy machine do not count */
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static double run(law f, long calls, double *checksum)
{
    double tau[2];
    double sum = 0.0;
    long i;
    const double start = now_ns();
    for (i = 0; i < calls; ++i) {
        double (*x)[2] = input[i % STATES];
        f(x[0], x[1], x[2], x[3], x[4], x[5], x[6], tau);
        sum += tau[0] + tau[1];
    }
    *checksum += sum;
    return (now_ns() - start) / (double)calls;
}

int main(int argc, char **argv)
{
    const int repeats = argc > 1 ? atoi(argv[1]) : 21;
    const long calls = argc > 2 ? atol(argv[2]) : 2000000;
    double checksum = 0.0, worst = 0.0;
    int r, k, j;
    unsigned long seed = 12345;

    for (k = 0; k < STATES; ++k) {
        for (j = 0; j < 7; ++j) {
            /* a small LCG keeps the table reproducible; gains (j >= 5) stay positive */
            double u[2];
            int c;
            for (c = 0; c < 2; ++c) {
                seed = seed * 6364136223846793005UL + 1442695040888963407UL;
                u[c] = (double)(seed >> 11) / 9007199254740992.0;
                input[k][j][c] = j >= 5 ? 1.0 + 99.0 * u[c] : 6.0 * u[c] - 3.0;
            }
        }
    }
    for (k = 0; k < STATES; ++k) {
        double a[2], b[2];
        double (*x)[2] = input[k];
        twolink_pdplus_linear(x[0], x[1], x[2], x[3], x[4], x[5], x[6], a);
        handwritten_pdplus_linear(x[0], x[1], x[2], x[3], x[4], x[5], x[6], b);
        for (j = 0; j < 2; ++j) {
            const double d = fabs(a[j] - b[j]) / (fabs(b[j]) > 1.0 ? fabs(b[j]) : 1.0);
            worst = d > worst ? d : worst;
        }
    }
    run(twolink_pdplus_linear, calls / 4, &checksum); /* warm-up */
    run(handwritten_pdplus_linear, calls / 4, &checksum);
    for (r = 0; r < repeats; ++r) {
        /* alternate which goes first, so drift in clock speed hits both alike */
        double g, h;
        if (r % 2 == 0) {
            g = run(twolink_pdplus_linear, calls, &checksum);
            h = run(handwritten_pdplus_linear, calls, &checksum);
        } else {
            h = run(handwritten_pdplus_linear, calls, &checksum);
            g = run(twolink_pdplus_linear, calls, &checksum);
        }
        printf("%.3f %.3f\n", g, h);
    }
    printf("difference %.3e\n", worst);
    fprintf(stderr, "checksum %g\n", checksum);
    return 0;
}
