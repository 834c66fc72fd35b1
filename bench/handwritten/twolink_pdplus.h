/* The hand-written baseline of bench/bench_codegen.py, same signature as twolink_pdplus_linear. */
#ifndef TWOLINK_PDPLUS_H
#define TWOLINK_PDPLUS_H

void handwritten_pdplus_linear(const double q[2], const double dq[2], const double q_d[2],
                               const double dq_d[2], const double ddq_d[2], const double kp[2],
                               const double kv[2], double tau[2]);

#endif
