"""Index layout of the core's flat float64 arrays.

Numba freezes module globals as compile-time constants, so kernels index with these names at
no cost. The compiled cache is keyed by the content hash of the whole core package (see
core_loader), so a change here can never meet a stale compiled kernel.

Arrays:
  P  parameters, one slot per FMU parameter (variables.py order)
  U  inputs: tau_in, tau_load1, tau_load2, f_mesh, stats_reset
  C  constants derived from P once at initialization (masses, damping, ...)
  S  the whole integrator state: time, y, contact modes, phases, statistics, counters.
     Copying S is a complete FMU state, which makes get/set and serialization exact.
"""
from .variables import slot

# ---- generalized coordinates: u = [a1, a2, b1, b2, c1, c2] (base-circle displacement) ----
A1, A2, B1, B2, C1, C2 = 0, 1, 2, 3, 4, 5
N_DOF = 6           # gear halves = coordinates u; v_x is y[N_DOF + x]
N_Y = 12            # y = [u(6), v(6)]
N_MESH = 4          # meshes 1..4 (contact states, forces, stiffnesses)
N_TWIST = 3         # torsional couplings a1-a2, b1-b2, c1-c2
N_REL = 7           # delta_1..4 (meshes), delta_5..7 (twists)
N_HARM = 5          # stiffness harmonics kappa_j, psi_j
N_MODE = 6          # power-flow modes 0..5

# ---- inputs ----
U_TAU_IN = slot("tau_in")
U_TAU_L1 = slot("tau_load1")
U_TAU_L2 = slot("tau_load2")
U_F_MESH = slot("f_mesh")
U_RESET = slot("stats_reset")

# ---- parameters used directly ----
P_Z_B = slot("z_b")
P_BETA = slot("beta")
P_R_A, P_R_B, P_R_C = slot("r_a"), slot("r_b"), slot("r_c")
P_J = tuple(slot(f"J_{h}") for h in ("a1", "a2", "b1", "b2", "c1", "c2"))
P_K_MEAN = tuple(slot(f"k_mean[{i}]") for i in range(1, 5))
P_KAPPA = tuple(slot(f"kappa[{j}]") for j in range(1, 6))
P_PSI = tuple(slot(f"psi[{j}]") for j in range(1, 6))
P_PHI0 = tuple(slot(f"phi0[{i}]") for i in range(1, 5))
P_K_TWIST = tuple(slot(f"k_twist[{j}]") for j in range(1, 4))
P_B = tuple(slot(f"b[{i}]") for i in range(1, 5))
P_ZETA_MESH = slot("zeta_mesh")
P_ZETA_TWIST = slot("zeta_twist")
P_SOURCE = slot("mesh_phase_source")
P_W_START = slot("w_in_start")
P_RTOL = slot("rtol")
P_ATOL = slot("atol")
P_START_STATE = slot("start_state")   # used at initialization only (model.py)
P_START_MESH = tuple(slot(f"start_mesh[{i}]") for i in range(1, 5))
P_START_TWIST = slot("start_twist")
P_START_MESH_RATE = tuple(slot(f"start_mesh_rate[{i}]") for i in range(1, 5))
P_START_TWIST_RATE = slot("start_twist_rate")
P_START_PHASE = slot("start_phase")
P_Z_A, P_Z_C = slot("z_a"), slot("z_c")
P_STE = tuple(slot(f"ste[{j}]") for j in range(1, 6))
P_STE_PHASE = tuple(slot(f"ste_phase[{j}]") for j in range(1, 6))

# ---- derived constants C ----
C_MASS = 0                  # 6 equivalent masses J/r^2
C_COSB = 6
C_K = 7                     # 4 mean mesh stiffnesses
C_CM = 11                   # 4 mesh damping coefficients
C_KU = 15                   # 3 coupling stiffnesses
C_CU = 18                   # 3 coupling damping coefficients
C_B = 21                    # 4 half backlashes
C_KAPPA = 25                # 5
C_PSI = 30                  # 5
C_PHI0 = 35                 # 4
C_RA, C_RB, C_RC = 39, 40, 41
C_ZB = 42
C_SOURCE = 43               # 0 prescribed, 1 rotation
C_PITCH = 44                # base pitch of the pinion 2*pi*r_b/z_b: the rebase quantum
C_RTOL = 45
C_ATOL = 46
C_ATOL_V = 47
C_N_HARM = 48               # harmonics up to the last nonzero kappa
C_W_N = 49                  # omega_n = sqrt(k_mean1/m_e1)
C_INV_MASS = 50             # 6: 1/m, the right-hand side multiplies
C_COS_PSI = 56              # 5: cos(psi_j), sin(psi_j) and cos/sin(phi0_i) let the
C_SIN_PSI = 61              # 5  harmonics come from one sine and cosine per pinion half
C_COS_PHI0 = 66             # 4  (angle addition and the Chebyshev recurrence)
C_SIN_PHI0 = 70             # 4
C_INV_RA, C_INV_RB, C_INV_RC = 74, 75, 76   # 1/r: hot loops multiply, never divide
C_ENERGY_BOOKKEEPING = 77   # 1: also integrate the damping loss and the stiffness work
C_VARIATIONAL = 78          # 1: also integrate the variational equations (variational.py)
C_STE = 79                  # 5: transmission error amplitudes (docs/model.md §2.9)
C_STE_PHASE = 84            # 5: their phases
C_COS_STE = 89              # 5: cos and sin of the phases (the harmonics by the recurrence,
C_SIN_STE = 94              # 5  as the stiffness's)
C_N_STE = 99                # harmonics up to the last nonzero amplitude; 0: no error, and no
                            # operation of it is performed (the model without it, bit for bit)
N_C = 100

# ---- state S ----
S_T = 0
S_Y = 1                     # 12
S_MODE = 13                 # 4 contact modes: 1 drive flank, 0 separated, -1 back flank
S_PHASE = 17                # prescribed mesh base phase, wrapped to [0, 2*pi)
S_PITCHES = 18              # rigid-body rebase: pinion pitches removed from u (see integrator)
S_H = 19                    # step size the controller proposes next (0: choose afresh)
S_ST_TIME = 20              # statistics window length
S_ST_REF = 21               # 7: delta at the window start, moments are taken about it
S_ST_D1 = 28                # 7: integral of (delta - ref)
S_ST_D2 = 35                # 7: integral of (delta - ref)^2
S_ST_FMAX = 42              # 4
S_ST_SEP = 46               # 4: time separated
S_ST_BACK = 50              # 4: time on the back flank
S_ST_IMP = 54               # 4: contact onsets
S_ST_MODE = 58              # 6: time per power-flow mode
S_ST_W_IN = 64              # input work
S_ST_W_OUT1 = 65
S_ST_W_OUT2 = 66
S_ST_TAU = 67               # integral of tau_in dt
S_ST_DAMP = 68              # work dissipated by damping
S_ST_PARAM = 69             # integral of 1/2 dk/dt f(delta)^2 (work of the varying stiffness)
S_N_STEPS = 70
S_N_REJECT = 71
S_N_EVENTS = 72
S_N_RHS = 73
S_PHI = 74                  # N_SENS x 12: the state's sensitivities, one row per column of the
                            # transition matrix (variational.py): 10 to the vibration state at
                            # the start, the last one to f_mesh at a fixed elapsed mesh phase
N_X = 10                    # the vibration state: delta_1..4, delta_6 and their rates
N_SENS = N_X + 1
S_ST_DMIN = S_PHI + N_SENS * N_Y   # 4: smallest delta_1..4 in the statistics window
S_ST_DMAX = S_ST_DMIN + 4   # 4: largest
S_ST_ERROR_WORK = S_ST_DMAX + 4   # integral of sum_i F_i de_i/dt: the work the transmission
                            # error's displacement takes out of the train (energy bookkeeping)
N_S = S_ST_ERROR_WORK + 1
STATE_VERSION = 5           # bump when this layout or the parameter table changes: serialized
                            # states carry it (2: start_state; 3: the start_* vibration state;
                            # 4: the variational equations and the window's extremes; 5: the
                            # transmission error)

# ---- outputs O (slots of variables.py; arrays are consecutive) ----
O_W_IN, O_W_OUT1, O_W_OUT2 = slot("w_in"), slot("w_out1"), slot("w_out2")
O_PHI_IN, O_PHI_OUT1, O_PHI_OUT2 = slot("phi_in"), slot("phi_out1"), slot("phi_out2")
O_F_MESH = slot("F_mesh[1]")
O_U = slot("u[1]")
O_V = slot("v[1]")
O_K_MESH = slot("k_mesh[1]")
O_CONTACT = slot("contact[1]")
O_MODE = slot("mode")
O_P_MESH = slot("P_mesh[1]")
O_P_IN, O_P_OUT1, O_P_OUT2 = slot("P_in"), slot("P_out1"), slot("P_out2")
O_STAT_TIME = slot("stat_time")
O_RMS_U = slot("rms_u[1]")
O_MEAN_U = slot("mean_u[1]")
O_F_MAX = slot("F_max[1]")
O_KD = slot("Kd[1]")
O_SEP = slot("sep_frac[1]")
O_BACK = slot("back_frac[1]")
O_IMPACTS = slot("impacts[1]")
O_MODE_FRAC = slot("mode_frac[0]")
O_P_MEAN_IN, O_P_MEAN_OUT1, O_P_MEAN_OUT2 = (slot("P_mean_in"), slot("P_mean_out1"),
                                            slot("P_mean_out2"))
O_MESH_FREQ = slot("mesh_freq")
O_MESH_PHASE = slot("mesh_phase[1]")
O_TRANSITION = slot("transition[1,1]")          # N_X x N_X, row by row
O_TRANSITION_F = slot("transition_f_mesh[1]")   # N_X
P_VARIATIONAL = slot("variational")
O_U_MIN = slot("u_min[1]")
O_U_MAX = slot("u_max[1]")
O_STE_MESH = slot("ste_mesh[1]")
