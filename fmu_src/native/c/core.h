/* The gear train's numerical core in C (docs/model.md §2, §5): the functions of
 * fmu_src/crossgear_core written again operation for operation, on the same flat double
 * arrays (P parameters, U inputs, C constants, S state, O outputs; core_tables.h, generated
 * from layout.py, gives their slots).
 *
 * Why the numbers are the same bits: numba compiles the Python core with IEEE arithmetic and
 * no contraction of a*b + c into a fused multiply-add (checked in its assembly), and its cos,
 * sin, pow are glibc's; this file is compiled with -ffp-contract=off and calls the same libm
 * functions, each expression written in the Python's order, each sum accumulated in the same
 * sequence. tests/fmu_src/native/test_native_core.py holds the two to bitwise equality.
 *
 * Arrays of the Python core that are 2-D are row-major here: W[N_W][N_REL], K[N_STAGES+1][N_Y],
 * Q[N_DENSE][N_Y], R[2][N_REL], G[3][N_MESH], coef[N_COEF][N_REL], KP[N_STAGES+1][n].
 */
#ifndef CROSSGEAR_CORE_H
#define CROSSGEAR_CORE_H

#include <stdint.h>

#include "core_tables.h"

#define IDX(row, col, width) ((row) * (width) + (col))

/* Python's max(a, b) and min(a, b) on floats: the first unless the second is strictly larger
 * (smaller), as numba's builtins on two floats. */
#ifndef CROSSGEAR_PY_MIN_MAX       /* core.h and model.h both define them */
#define CROSSGEAR_PY_MIN_MAX
static inline double py_max(double a, double b) { return b > a ? b : a; }
static inline double py_min(double a, double b) { return b < a ? b : a; }
#endif

/* The Windows build (mingw-w64, binaries/win64): its pow is libmingwex's, computed on the x87
 * unit, whose precision control rounds the intermediate products: to 64 bits in a mingw
 * program's main thread (its CRT's _fpreset), to 53 in every other thread Windows starts and
 * in an MSVC-built host. The step-size control calls pow, so an instance stepped in another
 * thread took other steps. Each pow runs at 64-bit precision (0.1 % of err^-0.2 a last bit
 * from glibc's, against 3.7 % at 53) and gives the caller back its control word. sin and cos
 * need nothing: fsin and fcos ignore precision control
 * (tests/fmu_src/native/test_native_win64.py). */
#if defined(__MINGW32__) && defined(__x86_64__)
#include <math.h>

static inline double x87_extended_pow(double x, double y) {
    unsigned short caller, extended;
    __asm__ volatile("fnstcw %0" : "=m"(caller) : : "memory");
    extended = (unsigned short)(caller | 0x0300);        /* precision control 11: 64 bits */
    __asm__ volatile("fldcw %0" : : "m"(extended) : "memory");
    double z = pow(x, y);
    __asm__ volatile("fldcw %0" : : "m"(caller) : "memory");
    return z;
}
#define pow(x, y) x87_extended_pow(x, y)
#endif

/* physics.c */
void relative(const double *y, const double *C, double *R);
void mesh_forces(const double *y, const int64_t *s, const double *C, double base_phase,
                 double w_phase, double *W);
void rhs(const double *y, const int64_t *s, const double *C, const double *U,
         double base_phase, double *K, int row, double *W);
int power_flow_mode(int64_t s1, int64_t s2, int64_t s3, int64_t s4);
double backlash(double delta, int64_t s, double b);
void phase_rates(const double *y, const double *C, const double *U, double *w1, double *w2);
void forces_at_state(const double *S, const double *C, const double *U, int64_t *s,
                     double *W);
double error_at_phase(const double *C, int i, double pinion_phase);
double prescribed_rate(const double *C, const double *U);

/* rk.c */
void rk_step(const double *y, const int64_t *s, const double *C, const double *U,
             double phase0, double w_phase, double h, double *K, double *y_new,
             double *y_stage, double *W);
double error_norm(const double *y, const double *y_new, const double *K, double h,
                  const double *C, double *e, double *R0, double *R1, double *RE);
void dense_coefficients(const double *K, double *Q);
void dense_eval(const double *y, const double *Q, double h, double theta, double *out);

/* events.c */
double hysteresis(const double *C, int i);
void error_samples(const double *y0, const double *Q, double h, const double *C, double phase0,
                   double w_phase, double *E);
void sample_deltas(const double *y0, const double *Q, double h, const double *C,
                   const double *E, double *G);
int may_leave(int64_t s_i, double b, double eps, double d0, double d_mid, double d1);
double mesh_event(const double *y0, const double *Q, double h, const double *C, int i,
                  int64_t s_i, double phase0, double w_phase, int64_t *new_state);

/* statistics.c */
void error_polynomial(const double *E, double h, double *P, double *V);
void reset_statistics(double *S, const double *C, const double *U);
void force_rates(const double *y, const double *K, int row, const int64_t *s, const double *C,
                 const double *U, const double *W, double *F_out, double *rate_out,
                 double *R, double *dy);
void accumulate(double *S, const double *C, const double *U, const double *y0,
                const double *Q, double h, const int64_t *s, int mode, const double *F0,
                const double *dF0, const double *F1, const double *dF1, const double *EP,
                const double *EV, double *coef, double *vcoef, double *buf, double *R,
                double *peak_theta);
double refined_peak(const double *C, const double *y0, const double *Q, double h,
                    const int64_t *s, double phase0, double w_phase, int i, double theta,
                    double *buf, double *W);
void energy_bookkeeping(double *S, const double *C, const double *U, const double *y0,
                        const double *Q, double h, const int64_t *s, double phase0,
                        double w_phase, const double *vcoef, double *buf, double *W);

/* variational.c */
void fill_transition(const double *S, const double *C, const double *W, double *O, int at,
                     int at_f);
double sensitivity_step(const double *y, const double *y_new, const double *K,
                        const int64_t *s, const double *C, const double *U, double phase0,
                        double w_phase, double h, const double *PH, double *PH_new,
                        double *KP, double *ys, double *Z, double *W, double *k_eff,
                        double *k_phase, double *c_phase, double *f_force);

/* integrator.c: the one entry point of a communication step */
int advance(double *S, const double *C, const double *U, double t_end);

/* outputs.c */
void fill_outputs(const double *S, const double *C, const double *U, double *O);

#endif
