/* The start state of docs/model.md §4: equilibrium.py in C, for the native FMU.
 *
 * The given start (start_state = 2) is the Python one's operations, bit for bit. The two
 * equilibria (start_state 0 and 1) solve the same bordered 7 x 7 systems K u = Q (u_b2 = 0)
 * with the same active-set iteration for the flanks, but by Gaussian elimination with
 * partial pivoting written here, where the Python core calls numpy (OpenBLAS's dgesv and
 * dgemv, with their own blocking and fused multiply-adds): the start deflections agree to
 * the last bits, not in them (tests/fmu_src/native/test_native_start.py), and so do the runs
 * that start there, within the integrator's tolerance. With a static transmission error
 * (docs/model.md §2.9) the meshes' deflections are d = delta - e, e at the start phases. */
#include <math.h>
#include <string.h>

#include "core_start.h"

#define N_SYS (N_DOF + 1)
#define ACTIVE_SET_ITERATIONS 16
#define PHASE_TOL 1e-14
#define PHASE_ITERATIONS 50

static const int MESH_HALVES[4][2] = {{A1, B1}, {A2, B2}, {B1, C1}, {B2, C2}};
static const int TWIST_HALVES[3][2] = {{A1, A2}, {B1, B2}, {C1, C2}};

/* delta_mesh = N u: N[i][x] = cos(beta) on mesh i's two halves */
static void mesh_deltas(const double *C, const double *u, double *delta)
{
    for (int i = 0; i < N_MESH; i++)
        delta[i] = C[C_COSB] * u[MESH_HALVES[i][0]] + C[C_COSB] * u[MESH_HALVES[i][1]];
}

/* K = N^T diag(k in contact) N + T^T diag(k_u) T */
static void stiffness(const double *C, const int64_t *modes, const double *k_mesh,
                      double K[N_DOF][N_DOF])
{
    memset(K, 0, sizeof(double) * N_DOF * N_DOF);
    double cb = C[C_COSB];
    for (int i = 0; i < N_MESH; i++) {
        double k = k_mesh[i] * (modes[i] != 0 ? 1.0 : 0.0);
        int x = MESH_HALVES[i][0], y = MESH_HALVES[i][1];
        K[x][x] += cb * k * cb;
        K[x][y] += cb * k * cb;
        K[y][x] += cb * k * cb;
        K[y][y] += cb * k * cb;
    }
    for (int j = 0; j < N_TWIST; j++) {
        double k = C[C_KU + j];
        int x = TWIST_HALVES[j][0], y = TWIST_HALVES[j][1];
        K[x][x] += k;
        K[x][y] -= k;
        K[y][x] -= k;
        K[y][y] += k;
    }
}

/* K u = rhs with u_b2 = 0 (one row and column more carry the constraint), by elimination
 * with partial pivoting; 0 if the system is singular (a gear held by no mesh). */
static int solve_constrained(double K[N_DOF][N_DOF], const double *rhs, double *u)
{
    double A[N_SYS][N_SYS], b[N_SYS];
    memset(A, 0, sizeof A);
    for (int i = 0; i < N_DOF; i++) {
        for (int j = 0; j < N_DOF; j++)
            A[i][j] = K[i][j];
        b[i] = rhs[i];
    }
    A[N_DOF][B2] = A[B2][N_DOF] = 1.0;
    b[N_DOF] = 0.0;
    for (int j = 0; j < N_SYS; j++) {
        int p = j;
        for (int i = j + 1; i < N_SYS; i++)
            if (fabs(A[i][j]) > fabs(A[p][j]))
                p = i;
        if (A[p][j] == 0.0)
            return 0;
        if (p != j) {
            for (int k = 0; k < N_SYS; k++) {
                double t = A[j][k];
                A[j][k] = A[p][k];
                A[p][k] = t;
            }
            double t = b[j];
            b[j] = b[p];
            b[p] = t;
        }
        for (int i = j + 1; i < N_SYS; i++) {
            double f = A[i][j] / A[j][j];
            for (int k = j; k < N_SYS; k++)
                A[i][k] -= f * A[j][k];
            b[i] -= f * b[j];
        }
    }
    double x[N_SYS];
    for (int i = N_SYS - 1; i >= 0; i--) {
        double total = b[i];
        for (int k = i + 1; k < N_SYS; k++)
            total -= A[i][k] * x[k];
        x[i] = total / A[i][i];
    }
    if (!(isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]) &&
          isfinite(x[4]) && isfinite(x[5])))
        return 0;
    memcpy(u, x, sizeof(double) * N_DOF);
    return 1;
}

static int has_error(const double *C) { return C[C_N_STE] > 0.0; }

/* e_i(phi_i) and its first and second phase derivatives: equilibrium._error_at_phase. */
static void start_errors(const double *C, const double *phase, double *e, double *de,
                         double *d2e)
{
    for (int i = 0; i < N_MESH; i++) {
        double value = 0.0, slope = 0.0, curvature = 0.0;
        for (int j = 0; j < N_HARM; j++) {
            double arg = phase[i] * (double)(j + 1) + C[C_STE_PHASE + j];
            double amplitude = C[C_STE + j];
            value += amplitude * cos(arg);
            slope -= (double)(j + 1) * amplitude * sin(arg);
            curvature -= (double)(j + 1) * (double)(j + 1) * amplitude * cos(arg);
        }
        e[i] = value;
        de[i] = slope;
        d2e[i] = curvature;
    }
}

/* Static deflections u (u_b2 = 0) and flanks under the start torques with mesh stiffnesses
 * k_mesh and the meshes' transmission errors `error` (NULL: none): equilibrium._equilibrium
 * (d'Alembert in an accelerating train, the active set). */
static int equilibrium(const double *C, const double *U, const double *k_mesh,
                       const double *error, double *u, int64_t *modes)
{
    double Q[N_DOF] = {0};
    Q[A1] = U[U_TAU_L1] / C[C_RA];
    Q[B2] = U[U_TAU_IN] / C[C_RB];
    Q[C1] = U[U_TAU_L2] / C[C_RC];
    double nQ = 0.0, nMn = 0.0;
    for (int x = 0; x < N_DOF; x++) {
        nQ += RIGID_MODE[x] * Q[x];
        nMn += RIGID_MODE[x] * C[C_MASS + x] * RIGID_MODE[x];
    }
    double accel = nQ / nMn, Q_rel[N_DOF];
    for (int x = 0; x < N_DOF; x++)
        Q_rel[x] = Q[x] - accel * (C[C_MASS + x] * RIGID_MODE[x]);
    for (int i = 0; i < N_MESH; i++)
        modes[i] = U[U_TAU_IN] < 0 ? -1 : 1;
    for (int it = 0; it < ACTIVE_SET_ITERATIONS; it++) {
        double K[N_DOF][N_DOF], rhs[N_DOF];
        stiffness(C, modes, k_mesh, K);
        memcpy(rhs, Q_rel, sizeof rhs);
        for (int i = 0; i < N_MESH; i++) {
            double shift = (double)modes[i] * C[C_B + i];
            if (error)
                shift += error[i];
            double f = k_mesh[i] * (modes[i] != 0 ? 1.0 : 0.0) * shift;
            rhs[MESH_HALVES[i][0]] += C[C_COSB] * f;
            rhs[MESH_HALVES[i][1]] += C[C_COSB] * f;
        }
        if (!solve_constrained(K, rhs, u))
            return 0;
        double delta[N_MESH];
        mesh_deltas(C, u, delta);
        if (error)
            for (int i = 0; i < N_MESH; i++)
                delta[i] = delta[i] - error[i];
        int same = 1;
        int64_t consistent[N_MESH];
        for (int i = 0; i < N_MESH; i++) {
            double b = C[C_B + i];
            consistent[i] = delta[i] > b ? 1 : (delta[i] < -b ? -1 : 0);
            int touching = modes[i] != 0 &&
                           fabs(fabs(delta[i]) - b) <= 1e-12 * py_max(b, 1e-9);
            if (touching)
                consistent[i] = modes[i];
            same = same && consistent[i] == modes[i];
        }
        if (same)
            break;
        memcpy(modes, consistent, sizeof consistent);
    }
    return 1;
}

static void start_phases(const double *C, const double *u, double *phase);
static void stiffness_at_phase(const double *C, const double *phase, double *k,
                               double *dk_dphi);

/* u, modes and the start phases: equilibrium() with the mean stiffness (modulated = 0) or
 * the stiffness at the start phases, and the transmission error there; in rotation mode the
 * phases depend on the deflections they produce: the fixed point of
 * equilibrium._equilibrium_at_start_phases. 0: no equilibrium, or no convergence. */
static int equilibrium_at_start_phases(const double *C, const double *U, int modulated,
                                       double *u, int64_t *modes, double *phase)
{
    double zero[N_DOF] = {0}, k[N_MESH], dk[N_MESH], e[N_MESH], de[N_MESH], d2e[N_MESH];
    int with_error = has_error(C);
    start_phases(C, zero, phase);
    for (int it = 0; it < PHASE_ITERATIONS; it++) {
        if (modulated)
            stiffness_at_phase(C, phase, k, dk);
        else
            memcpy(k, C + C_K, sizeof k);
        if (with_error)
            start_errors(C, phase, e, de, d2e);
        if (!equilibrium(C, U, k, with_error ? e : NULL, u, modes))
            return 0;
        double fresh[N_MESH], change = 0.0;
        start_phases(C, u, fresh);
        for (int i = 0; i < N_MESH; i++) {
            change = py_max(change, fabs(fresh[i] - phase[i]));
            phase[i] = fresh[i];
        }
        if (change <= PHASE_TOL)
            return 1;
    }
    return 0;
}

int static_state(const double *C, const double *U, double w_in_start, double *y,
                 int64_t *modes)
{
    double u[N_DOF], phase[N_MESH];
    if (has_error(C)) {
        if (!equilibrium_at_start_phases(C, U, 0, u, modes, phase))
            return 0;
    } else if (!equilibrium(C, U, C + C_K, NULL, u, modes)) {
        return 0;
    }
    for (int x = 0; x < N_DOF; x++) {
        y[x] = u[x];
        y[N_DOF + x] = -RIGID_MODE[x] * w_in_start * C[C_RB];
    }
    return 1;
}

static void stiffness_at_phase(const double *C, const double *phase, double *k,
                               double *dk_dphi)
{
    for (int i = 0; i < N_MESH; i++) {
        double sum = 0.0, slope = 0.0;
        for (int j = 0; j < N_HARM; j++) {
            double arg = phase[i] * (double)(j + 1) + C[C_PSI + j];
            sum += C[C_KAPPA + j] * cos(arg);
            slope += (double)(j + 1) * C[C_KAPPA + j] * sin(arg);
        }
        k[i] = C[C_K + i] * (1.0 + sum);
        dk_dphi[i] = -C[C_K + i] * slope;
    }
}

static void start_phases(const double *C, const double *u, double *phase)
{
    for (int i = 0; i < N_MESH; i++) {
        if (C[C_SOURCE] == 0.0)
            phase[i] = C[C_PHI0 + i];
        else
            phase[i] = C[C_ZB] / C[C_RB] * u[PINION_HALF[i]] + C[C_PHI0 + i];
    }
}

int quasi_static_state(const double *C, const double *U, double w_in_start, double f_mesh,
                       double *y, int64_t *modes)
{
    double phase[N_MESH], k[N_MESH], dk[N_MESH], u[N_DOF];
    if (!equilibrium_at_start_phases(C, U, 1, u, modes, phase))
        return 0;
    stiffness_at_phase(C, phase, k, dk);
    double rate = C[C_SOURCE] == 0.0 ? TWO_PI * f_mesh : C[C_ZB] * w_in_start;
    double delta[N_MESH], rhs[N_DOF] = {0}, u_rate[N_DOF], K[N_DOF][N_DOF];
    double e[N_MESH], de[N_MESH], d2e[N_MESH];
    int with_error = has_error(C);
    mesh_deltas(C, u, delta);
    if (with_error) {       /* K u' = -N^T diag(dk/dt) f + N^T diag(k) e' (in contact) */
        start_errors(C, phase, e, de, d2e);
        for (int i = 0; i < N_MESH; i++)
            delta[i] = delta[i] - e[i];
    }
    for (int i = 0; i < N_MESH; i++) {
        double touching = modes[i] != 0 ? 1.0 : 0.0;
        double f = modes[i] != 0 ? delta[i] - (double)modes[i] * C[C_B + i] : 0.0;
        double load = -(dk[i] * rate * touching * f);
        if (with_error)
            load += k[i] * touching * de[i] * rate;
        rhs[MESH_HALVES[i][0]] += C[C_COSB] * load;
        rhs[MESH_HALVES[i][1]] += C[C_COSB] * load;
    }
    stiffness(C, modes, k, K);
    if (!solve_constrained(K, rhs, u_rate))
        return 0;
    for (int x = 0; x < N_DOF; x++) {
        y[x] = u[x];
        y[N_DOF + x] = u_rate[x] - RIGID_MODE[x] * w_in_start * C[C_RB];
    }
    return 1;
}

/* (y, base phase) of given_state() with the meshes' relative displacements d and rates
 * d_rate: equilibrium._given_coordinates. */
static double given_coordinates(const double *C, const double *P, const double *d,
                                const double *d_rate, double *y)
{
    double cb = C[C_COSB];
    for (int o = 0; o < 2; o++) {
        int offset = o == 0 ? 0 : N_DOF;
        const double *mesh = o == 0 ? d : d_rate;
        double d6 = P[o == 0 ? P_START_TWIST : P_START_TWIST_RATE];
        y[offset + A1] = mesh[0] / cb - d6;
        y[offset + A2] = mesh[1] / cb;
        y[offset + B1] = d6;
        y[offset + B2] = 0.0;
        y[offset + C1] = mesh[2] / cb - d6;
        y[offset + C2] = mesh[3] / cb;
    }
    for (int x = 0; x < N_DOF; x++)
        y[N_DOF + x] -= RIGID_MODE[x] * P[P_W_START] * C[C_RB];
    double ph = fmod(P[P_START_PHASE], TWO_PI);      /* Python's % for x >= 0 */
    if (ph < 0.0)
        ph += TWO_PI;
    if (C[C_SOURCE] != 0.0) {
        for (int x = 0; x < N_DOF; x++)
            y[x] -= RIGID_MODE[x] * (ph * C[C_RB] / C[C_ZB]);
        ph = 0.0;
    }
    return ph;
}

/* The flank of a given start deflection d: separated only strictly inside the backlash, so
 * teeth given exactly touching start in contact (drive at d = b, also at b = 0, d = 0; back at
 * d = -b), not force-free through the hysteresis band. From the parameter itself, not the
 * deflection recomputed from the placed coordinates (equilibrium._given_flank). */
static int64_t given_flank(double d, double b)
{
    return d >= b ? 1 : (d <= -b ? -1 : 0);
}

void given_state(const double *C, const double *P, double f_mesh, double *y, int64_t *modes,
                 double *phase)
{
    double d[N_MESH], d_rate[N_MESH];
    for (int i = 0; i < N_MESH; i++) {
        d[i] = P[P_START_MESH[i]];
        d_rate[i] = P[P_START_MESH_RATE[i]];
    }
    *phase = given_coordinates(C, P, d, d_rate, y);
    if (has_error(C)) {
        /* the pinion halves' coordinates do not depend on the meshes': their phases, and so
         * e, come from the first placement */
        double pinion_phase[2], rate[2], mesh_phase[N_MESH];
        double e[N_MESH], de[N_MESH], d2e[N_MESH];
        for (int k = 0; k < 2; k++) {
            int x = k == 0 ? B1 : B2;
            pinion_phase[k] = C[C_SOURCE] == 0.0 ? *phase : C[C_ZB] / C[C_RB] * y[x];
            rate[k] = C[C_SOURCE] == 0.0 ? TWO_PI * f_mesh
                                         : C[C_ZB] / C[C_RB] * y[N_DOF + x];
        }
        for (int i = 0; i < N_MESH; i++)
            mesh_phase[i] = pinion_phase[i % 2] + C[C_PHI0 + i];
        start_errors(C, mesh_phase, e, de, d2e);
        for (int i = 0; i < N_MESH; i++) {
            d[i] = P[P_START_MESH[i]] + e[i];
            d_rate[i] = P[P_START_MESH_RATE[i]] + de[i] * rate[i % 2];
        }
        *phase = given_coordinates(C, P, d, d_rate, y);
    }
    for (int i = 0; i < N_MESH; i++)
        modes[i] = given_flank(P[P_START_MESH[i]], C[C_B + i]);
}

/* Rotation mode with a transmission error: delta_i = d_i + e_i(phi_i) and the phase of
 * meshes 1 and 3 moves with u_b1 = delta_6, so their gear halves' coordinates depend on
 * delta_6 and their rates on delta_6 and its rate: variational._error_start_terms. */
static void error_start_terms(const double *S, const double *C, const double *U, double *phi)
{
    int64_t s[N_MESH];
    double W[N_W * N_REL], w1, w2;
    forces_at_state(S, C, U, s, W);
    phase_rates(S + S_Y, C, U, &w1, &w2);
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    double inv_cb = 1.0 / C[C_COSB];
    static const int MESHES[2][2] = {{0, A1}, {2, C1}};
    for (int k = 0; k < 2; k++) {
        int i = MESHES[k][0], half = MESHES[k][1];
        phi[4 * N_Y + half] += inv_cb * W[IDX(W_ES, i, N_REL)] * teeth_per_radius;
        phi[4 * N_Y + N_DOF + half] += inv_cb * W[IDX(W_ESS, i, N_REL)] * teeth_per_radius
                                       * w1;
        phi[9 * N_Y + N_DOF + half] += inv_cb * W[IDX(W_ES, i, N_REL)] * teeth_per_radius;
    }
}

void start_sensitivities(double *S, const double *C, const double *U)
{
    double cb = C[C_COSB];
    double *phi = S + S_PHI;
    memset(phi, 0, sizeof(double) * N_SENS * N_Y);
    for (int o = 0; o < 2; o++) {
        int offset = o == 0 ? 0 : N_DOF, first = o == 0 ? 0 : 5;
        const int halves[4] = {A1, A2, C1, C2};
        for (int i = 0; i < 4; i++)
            phi[(first + i) * N_Y + offset + halves[i]] = 1.0 / cb;
        int twist = first + 4;
        phi[twist * N_Y + offset + B1] = 1.0;
        phi[twist * N_Y + offset + A1] = -1.0;
        phi[twist * N_Y + offset + C1] = -1.0;
    }
    if (C[C_N_STE] > 0.0 && C[C_SOURCE] != 0.0)
        error_start_terms(S, C, U, phi);
}
