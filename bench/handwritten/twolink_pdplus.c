/* Hand-written linear PD+ law, eq. (5)/(27), for the paper's two-link arm (section 4): the
 * baseline the generated twolink_pdplus_linear is timed against in bench/bench_codegen.py.
 *
 * Written the way one would by hand from the Slotine-Li form of eq. (22)-(26), with the
 * payload angle delta_e kept (as the spec and the derivation do):
 *   M = [a1 + 2 a3 c2 + 2 a4 s2,  a2 + a3 c2 + a4 s2;  a2 + a3 c2 + a4 s2,  a2]
 *   C = h [dq2, dq1 + dq2; -dq1, 0],  h = a4 c2 - a3 s2
 *   G = [(m1 lc1 + me l1) g c1 + me lce g cos(q1 + q2 - delta_e);  me lce g cos(q1 + q2 - delta_e)]
 */
#include <math.h>

#include "twolink_pdplus.h"

/* section 4 parameters: kg, m, kg m^2, m/s^2; delta_e = 30 deg */
#define M1 1.0
#define L1 1.0
#define LC1 0.5
#define I1 0.12
#define ME 2.0
#define LCE 0.6
#define IE 0.25
#define GRAV 9.8
#define COS_DELTA_E 0.86602540378443865 /* cos 30 deg */
#define SIN_DELTA_E 0.5
#define DELTA_E 0.52359877559829887

#define A1 (I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1)
#define A2 (IE + ME * LCE * LCE)
#define A3 (ME * L1 * LCE * COS_DELTA_E)
#define A4 (ME * L1 * LCE * SIN_DELTA_E)

void handwritten_pdplus_linear(const double q[2], const double dq[2], const double q_d[2],
                               const double dq_d[2], const double ddq_d[2], const double kp[2],
                               const double kv[2], double tau[2])
{
    const double s2 = sin(q[1]);
    const double c2 = cos(q[1]);
    const double m11 = A1 + 2.0 * (A3 * c2 + A4 * s2);
    const double m12 = A2 + A3 * c2 + A4 * s2;
    const double h = A4 * c2 - A3 * s2;
    const double g2 = ME * LCE * GRAV * cos(q[0] + q[1] - DELTA_E);
    const double g1 = (M1 * LC1 + ME * L1) * GRAV * cos(q[0]) + g2;

    tau[0] = m11 * ddq_d[0] + m12 * ddq_d[1] + h * (dq[1] * dq_d[0] + (dq[0] + dq[1]) * dq_d[1])
             + g1 - kp[0] * (q[0] - q_d[0]) - kv[0] * (dq[0] - dq_d[0]);
    tau[1] = m12 * ddq_d[0] + A2 * ddq_d[1] - h * dq[0] * dq_d[0]
             + g2 - kp[1] * (q[1] - q_d[1]) - kv[1] * (dq[1] - dq_d[1]);
}
