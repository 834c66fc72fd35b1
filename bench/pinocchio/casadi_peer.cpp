/* The Pinocchio-on-CasADi peer: Pinocchio's own algorithms run on casadi::SX and code-generated.
 *
 *   casadi_peer MODEL.bin OUTDIR
 *
 * MODEL.bin: the robot's pinocchio::Model (Python's Model.saveToBinary, so this file holds no
 * robot description). What a user of `pinocchio.casadi` + `casadi::Function::generate` gets, built
 * in C++ through pinocchio/autodiff/casadi.hpp (the `pin` wheel has no pinocchio.casadi):
 *
 *   peer_mass_matrix(q) -> M                  crba, its upper triangle mirrored
 *   peer_coriolis_matrix(q, dq) -> C          computeCoriolisMatrix (Christoffel-consistent)
 *   peer_gravity(q) -> G                      computeGeneralizedGravity
 *   peer_forward_dynamics(q, dq, tau) -> ddq  aba
 *   peer_pdplus_linear(q, dq, q_d, dq_d, ddq_d, kp, kv) -> tau
 *       -kp (q - q_d) - kv (dq - dq_d) + M ddq_d + C(q, dq) dq_d + G. Two forms of the
 *       feed-forward are built and the one with fewer CasADi instructions is generated (the
 *       strongest peer): two RNEA passes by polarization (C(q, v) w is symmetric bilinear in
 *       v, w with the Christoffel C, so M a + C(q, v) w + G = rnea(q, (v + w)/2, a)
 *       - rnea_0(q, (v - w)/2, 0), rnea_0 without gravity), or crba + computeCoriolisMatrix +
 *       computeGeneralizedGravity multiplied out.
 *
 * q is one coordinate per joint; a joint with nq = 2 (a URDF continuous joint) gets Pinocchio's
 * configuration by pinocchio::integrate from the neutral configuration, inside the graph.
 * Matrices are written transposed, so that CasADi's column-major output reads row-major like
 * pdcodegen's. Each Function goes to OUTDIR/peer.c and .h (casadi::CodeGenerator, casadi_real
 * double, with header) and OUTDIR/<name>.casadi (Function::save, for the operation counts).
 * Prints one line per kernel: "<name> <n_instructions> <sz_arg> <sz_res> <sz_iw> <sz_w>",
 * then "pdplus <form>".
 */
#include "pinocchio/autodiff/casadi.hpp" /* first: the Scalar traits for casadi::SX */

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"

#include <casadi/casadi.hpp>

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

namespace {

typedef casadi::SX SX;
typedef pinocchio::ModelTpl<SX> ADModel;
typedef ADModel::Data ADData;
typedef Eigen::Matrix<SX, Eigen::Dynamic, 1> ADVector;
typedef Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic> ADMatrix;

ADVector to_eigen(const SX &x)
{
    ADVector v(x.size1());
    for (casadi_int i = 0; i < x.size1(); ++i)
        v[i] = x(i);
    return v;
}

SX to_sx(const ADMatrix &m)
{
    SX out = SX::zeros(m.rows(), m.cols());
    for (Eigen::Index r = 0; r < m.rows(); ++r)
        for (Eigen::Index c = 0; c < m.cols(); ++c)
            out(r, c) = m(r, c);
    return out;
}

/* pdcodegen's row-major layout: CasADi stores column-major, so hand it the transpose */
SX row_major(const ADMatrix &m) { return to_sx(m).T(); }

} // namespace

int main(int argc, char **argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s MODEL.bin OUTDIR\n", argv[0]);
        return 2;
    }
    const std::string outdir = argv[2];
    pinocchio::Model model;
    try {
        model.loadFromBinary(argv[1]);
    } catch (const std::exception &e) {
        std::fprintf(stderr, "cannot load %s: %s\n", argv[1], e.what());
        return 2;
    }
    const int n = (int)model.nv;
    pinocchio::Model model0 = model;
    model0.gravity.setZero();
    const ADModel ad = model.cast<SX>(), ad0 = model0.cast<SX>();
    ADData data(ad), data0(ad0);

    const SX q = SX::sym("q", n), dq = SX::sym("dq", n), tau = SX::sym("tau", n);
    const SX q_d = SX::sym("q_d", n), dq_d = SX::sym("dq_d", n), ddq_d = SX::sym("ddq_d", n);
    const SX kp = SX::sym("kp", n), kv = SX::sym("kv", n);
    const ADVector config =
        model.nq == model.nv
            ? to_eigen(q)
            : ADVector(pinocchio::integrate(ad, pinocchio::neutral(ad), to_eigen(q)));
    const ADVector V = to_eigen(dq), T = to_eigen(tau), VR = to_eigen(dq_d), AR = to_eigen(ddq_d);

    pinocchio::crba(ad, data, config);
    ADMatrix M = data.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const ADMatrix C = pinocchio::computeCoriolisMatrix(ad, data, config, V);
    const ADVector G = pinocchio::computeGeneralizedGravity(ad, data, config);
    const ADVector ddq = pinocchio::aba(ad, data, config, V, T);

    const SX e = q - q_d, de = dq - dq_d;
    const SX feedback = -kp * e - kv * de;
    const ADVector vp = (V + VR) * SX(0.5), vm = (V - VR) * SX(0.5);
    const ADVector zero = ADVector::Constant(n, SX(0));
    const ADVector t_plus = pinocchio::rnea(ad, data, config, vp, AR);
    const ADVector t_minus = pinocchio::rnea(ad0, data0, config, vm, zero);
    const SX rnea_form = to_sx(t_plus - t_minus) + feedback;
    const SX matrix_form = to_sx(M * AR + C * VR + G) + feedback;
    const std::vector<std::string> pd_names = {"q", "dq", "q_d", "dq_d", "ddq_d", "kp", "kv"};
    const std::vector<SX> pd_inputs = {q, dq, q_d, dq_d, ddq_d, kp, kv};
    const casadi::Function pd_rnea("peer_pdplus_linear", pd_inputs, {rnea_form}, pd_names, {"tau"});
    const casadi::Function pd_matrix("peer_pdplus_linear", pd_inputs, {matrix_form}, pd_names,
                                     {"tau"});
    const bool rnea_wins = pd_rnea.n_instructions() <= pd_matrix.n_instructions();

    const std::vector<casadi::Function> functions = {
        casadi::Function("peer_mass_matrix", {q}, {row_major(M)}, {"q"}, {"M"}),
        casadi::Function("peer_coriolis_matrix", {q, dq}, {row_major(C)}, {"q", "dq"}, {"C"}),
        casadi::Function("peer_gravity", {q}, {to_sx(G)}, {"q"}, {"G"}),
        casadi::Function("peer_forward_dynamics", {q, dq, tau}, {to_sx(ddq)}, {"q", "dq", "tau"},
                         {"ddq"}),
        rnea_wins ? pd_rnea : pd_matrix,
    };
    casadi::Dict options;
    options["with_header"] = true;
    options["casadi_real"] = "double";
    casadi::CodeGenerator generator("peer.c", options);
    for (const casadi::Function &f : functions) {
        generator.add(f);
        f.save(outdir + "/" + f.name() + ".casadi");
        std::printf("%s %lld %lld %lld %lld %lld\n", f.name().c_str(),
                    (long long)f.n_instructions(), (long long)f.sz_arg(), (long long)f.sz_res(),
                    (long long)f.sz_iw(), (long long)f.sz_w());
    }
    generator.generate(outdir + "/");
    std::printf("pdplus %s\n", rnea_wins ? "two-rnea-passes" : "crba+coriolis+gravity");
    return 0;
}
