/* Times a generated <name>_pdplus_linear against Pinocchio's exact PD+ torque, interleaved.
 *
 *   pdplus_bench MODEL.bin REPEATS CALLS
 *
 * MODEL.bin: the robot's pinocchio::Model, written by Python's Model.saveToBinary (so this file
 * holds no robot description). The generated law comes from a small C glue unit, compiled with
 * the generated code, that defines
 *
 *   const int pdplus_ndof;                  (the robot's <NAME>_NDOF)
 *   const pdplus_law pdplus_generated;      (= <name>_pdplus_linear)
 *
 * Times are on the process CPU-time clock, interleaved (the order rotating each repeat).
 *
 * Pinocchio's PD+ torque, tau = -kp (q - q_d) - kv (dq - dq_d) + M(q) ddq_d + C(q, dq) dq_d + g(q)
 * with the Christoffel-consistent C:
 *   - PDPLUS_HAVE_PASSIVITY_RNEA defined: pinocchio::passivityRNEA(model, data, q, dq, dq_d, ddq_d);
 *   - otherwise two RNEA passes. With Christoffel symbols, C(q, v) w = B(v, w) is a symmetric
 *     bilinear form and B(v, v) = h(v) = rnea(q, v, 0) - g(q), so by polarization
 *     C(q, v) w = h((v + w) / 2) - h((v - w) / 2) and
 *       M ddq_d + C(q, dq) dq_d + g = rnea(q, (dq + dq_d) / 2, ddq_d) - rnea_0(q, (dq - dq_d) / 2, 0)
 *     where rnea_0 runs on a copy of the model with zero gravity.
 * A third law, one plain RNEA pass rnea(q, dq, ddq_d) plus the same feedback, is timed as a
 * reference for the cost of one Pinocchio recursion (it is not the PD+ torque: C(q, dq) dq).
 *
 * All laws are called through the same non-inlined loop, over the same table of states (so none
 * is constant-folded), and every result feeds a checksum (so none is dead code). Output: a line
 * "method ..." then one line per repeat "generated_ns pinocchio_ns rnea_ns", then
 * "difference D", the largest normwise relative difference max_k |a - b|_inf / |b|_inf between
 * the generated and Pinocchio's PD+ torques over the table.
 */
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <vector>

#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"

extern "C" {
typedef void (*pdplus_law)(const double *, const double *, const double *, const double *,
                           const double *, const double *, const double *, double *);
extern const int pdplus_ndof;
extern const pdplus_law pdplus_generated;
}

namespace {

const int STATES = 1024;
const int ARGS = 7; /* q, dq, q_d, dq_d, ddq_d, kp, kv */

int ndof = 0;
std::vector<double> input; /* STATES x ARGS x ndof */

pinocchio::Model model, model0; /* model0: gravity zero */
pinocchio::Data *data = nullptr, *data0 = nullptr;
Eigen::VectorXd v_plus, v_minus, zero, neutral, config;

typedef Eigen::Map<const Eigen::VectorXd> In;

/* Pinocchio's configuration of one coordinate per joint: q itself (mapped, no copy), or, with
 * a joint of nq = 2 (a URDF continuous joint: cos, sin), integrated from the neutral one */
template <class Law> inline void at_configuration(const double *q, Law law)
{
    if (model.nq == model.nv) {
        law(In(q, ndof));
    } else {
        pinocchio::integrate(model, neutral, In(q, ndof), config);
        law(config);
    }
}

/* the process CPU-time clock: time the process was not scheduled (a shared machine) is not
 * counted */
double now_ns()
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

inline void feedback(const double *q, const double *dq, const double *q_d, const double *dq_d,
                     const double *kp, const double *kv, double *tau)
{
    for (int i = 0; i < ndof; ++i)
        tau[i] += -kp[i] * (q[i] - q_d[i]) - kv[i] * (dq[i] - dq_d[i]);
}

__attribute__((noinline)) void pinocchio_pdplus(const double *q, const double *dq,
                                                const double *q_d, const double *dq_d,
                                                const double *ddq_d, const double *kp,
                                                const double *kv, double *tau)
{
    const In V(dq, ndof), VR(dq_d, ndof), AR(ddq_d, ndof);
    at_configuration(q, [&](const auto &Q) {
#ifdef PDPLUS_HAVE_PASSIVITY_RNEA
        Eigen::Map<Eigen::VectorXd>(tau, ndof) =
            pinocchio::passivityRNEA(model, *data, Q, V, VR, AR);
#else
        v_plus.noalias() = 0.5 * (V + VR);
        v_minus.noalias() = 0.5 * (V - VR);
        const Eigen::VectorXd &t_plus = pinocchio::rnea(model, *data, Q, v_plus, AR);
        const Eigen::VectorXd &t_minus = pinocchio::rnea(model0, *data0, Q, v_minus, zero);
        Eigen::Map<Eigen::VectorXd>(tau, ndof).noalias() = t_plus - t_minus;
#endif
    });
    feedback(q, dq, q_d, dq_d, kp, kv, tau);
}

__attribute__((noinline)) void pinocchio_rnea_once(const double *q, const double *dq,
                                                   const double *q_d, const double *dq_d,
                                                   const double *ddq_d, const double *kp,
                                                   const double *kv, double *tau)
{
    const In V(dq, ndof), AR(ddq_d, ndof);
    at_configuration(q, [&](const auto &Q) {
        Eigen::Map<Eigen::VectorXd>(tau, ndof) = pinocchio::rnea(model, *data, Q, V, AR);
    });
    feedback(q, dq, q_d, dq_d, kp, kv, tau);
}

__attribute__((noinline)) double run(pdplus_law f, long calls, double *checksum)
{
    std::vector<double> tau(ndof);
    double sum = 0.0;
    const double start = now_ns();
    for (long i = 0; i < calls; ++i) {
        const double *x = &input[(size_t)(i % STATES) * ARGS * ndof];
        f(x, x + ndof, x + 2 * ndof, x + 3 * ndof, x + 4 * ndof, x + 5 * ndof, x + 6 * ndof,
          tau.data());
        for (int j = 0; j < ndof; ++j)
            sum += tau[j];
    }
    *checksum += sum;
    return (now_ns() - start) / (double)calls;
}

} // namespace

int main(int argc, char **argv)
{
    if (argc != 4) {
        std::fprintf(stderr, "usage: %s MODEL.bin REPEATS CALLS\n", argv[0]);
        return 2;
    }
    const int repeats = std::atoi(argv[2]);
    const long calls = std::atol(argv[3]);
    try {
        model.loadFromBinary(argv[1]);
    } catch (const std::exception &e) {
        std::fprintf(stderr, "cannot load %s: %s\n", argv[1], e.what());
        return 2;
    }
    ndof = pdplus_ndof;
    if (model.nv != ndof) {
        std::fprintf(stderr, "model has nq = %d, nv = %d; the generated code has %d joints\n",
                     (int)model.nq, (int)model.nv, ndof);
        return 2;
    }
    model0 = model;
    model0.gravity.setZero();
    pinocchio::Data d(model), d0(model0);
    data = &d;
    data0 = &d0;
    v_plus.resize(ndof);
    v_minus.resize(ndof);
    zero = Eigen::VectorXd::Zero(ndof);
    neutral = pinocchio::neutral(model);
    config.resize(model.nq);

    /* a small LCG keeps the table reproducible (as bench/handwritten/bench_driver.c);
     * q, dq, q_d, dq_d, ddq_d in [-3, 3], the gains kp, kv in [1, 100] */
    input.resize((size_t)STATES * ARGS * ndof);
    unsigned long seed = 12345;
    for (int k = 0; k < STATES; ++k)
        for (int j = 0; j < ARGS; ++j)
            for (int c = 0; c < ndof; ++c) {
                seed = seed * 6364136223846793005UL + 1442695040888963407UL;
                const double u = (double)(seed >> 11) / 9007199254740992.0;
                input[((size_t)k * ARGS + j) * ndof + c] = j >= 5 ? 1.0 + 99.0 * u : 6.0 * u - 3.0;
            }

    double worst = 0.0;
    std::vector<double> a(ndof), b(ndof);
    for (int k = 0; k < STATES; ++k) {
        const double *x = &input[(size_t)k * ARGS * ndof];
        const double *arg[ARGS];
        for (int j = 0; j < ARGS; ++j)
            arg[j] = x + j * ndof;
        pdplus_generated(arg[0], arg[1], arg[2], arg[3], arg[4], arg[5], arg[6], a.data());
        pinocchio_pdplus(arg[0], arg[1], arg[2], arg[3], arg[4], arg[5], arg[6], b.data());
        double diff = 0.0, size = 0.0;
        for (int j = 0; j < ndof; ++j) {
            diff = std::max(diff, std::fabs(a[j] - b[j]));
            size = std::max(size, std::fabs(b[j]));
        }
        worst = std::max(worst, size > 0.0 ? diff / size : diff);
    }

#ifdef PDPLUS_HAVE_PASSIVITY_RNEA
    std::printf("method passivityRNEA\n");
#else
    std::printf("method two-rnea-passes\n");
#endif
    const pdplus_law laws[3] = {pdplus_generated, pinocchio_pdplus, pinocchio_rnea_once};
    double checksum = 0.0;
    for (int i = 0; i < 3; ++i)
        run(laws[i], calls / 4, &checksum); /* warm-up */
    for (int r = 0; r < repeats; ++r) {
        /* rotate which goes first, so drift in clock speed hits all alike */
        double ns[3];
        for (int i = 0; i < 3; ++i) {
            const int which = (r + i) % 3;
            ns[which] = run(laws[which], calls, &checksum);
        }
        std::printf("%.3f %.3f %.3f\n", ns[0], ns[1], ns[2]);
    }
    std::printf("difference %.3e\n", worst);
    std::fprintf(stderr, "checksum %g\n", checksum);
    return 0;
}
