"""The one table of the FMU's public variables (docs/model.md §5).

Every consumer reads this table: the slave registers exactly these variables, the exporter
writes their units, ranges and descriptions into modelDescription.xml, and the model-file
loader validates parameter values against the same ranges. Each variable names the slot it
occupies in one of the core's three flat arrays (parameters, inputs, outputs), so the
numerical core indexes plain float64 arrays and never sees a name.

Pure standard library: importable without numba or numpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"

RPM = 2.0 * math.pi / 60.0
DEG = math.pi / 180.0
# rad/s: 19,099 rpm, a mesh frequency of 17.5 kHz at 55 teeth (ten times the first mesh
# natural frequency). The bound is there to catch an rpm value typed as rad/s (3000 "rpm"
# given as 3000 rad/s is 28,648 rpm).
W_START_MAX = 2000.0
START_SPAN = 1e-2      # m: a given start deflection (start_state = 2), 200 times the backlash
START_RATE = 1e2       # m/s
# m: five times the largest measured transmission errors of gears of this size (20 um) and
# twice the baseline's half backlash (docs/model.md §2.9); beyond it the teeth no longer
# have the geometry the model describes
STE_MAX = 1e-4


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable and where the core keeps its value."""

    name: str                      # FMU name, structured: "k_mean[1]"
    type: str                      # "Real" | "Integer" | "Boolean"
    causality: str                 # parameter | input | output
    variability: str               # fixed | discrete | continuous
    slot: int                      # index into the core array of its causality
    description: str
    unit: Optional[str] = None     # a key of UNITS, None for dimensionless
    display_unit: Optional[str] = None
    start: Optional[float] = None  # parameters and inputs only
    min: Optional[float] = None
    max: Optional[float] = None
    depends_on: Tuple[str, ...] = ()  # inputs with direct feedthrough (outputs only)

    def check(self, value) -> None:
        """Raise ValueError naming this variable if `value` is not allowed."""
        if self.type == "Boolean":
            if not isinstance(value, (bool, int)) or value not in (0, 1, True, False):
                raise ValueError(f"{self.name}: expected a Boolean, got {value!r}")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{self.name}: expected a number, got {value!r}")
        if self.type == "Integer" and int(value) != value:
            raise ValueError(f"{self.name}: expected an integer, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: expected a finite number, got {value!r}")
        lo = -math.inf if self.min is None else self.min
        hi = math.inf if self.max is None else self.max
        if not lo <= value <= hi:
            unit = f" {self.unit}" if self.unit else ""
            hint = ""
            if self.unit == "rad/s":     # the usual slip: a speed in rpm typed as rad/s
                hint = (f" (the unit is rad/s; if {value!r} was meant in rpm, give "
                        f"{value * RPM:.6g} rad/s)")
            raise ValueError(f"{self.name} = {value!r}{unit} is out of range: allowed "
                             f"[{lo:g}, {hi:g}]{unit}{hint}")


# Units (FMI 2 UnitDefinitions): name -> (SI base-unit exponents, display units {name: factor}).
# A display unit's factor converts a value in the unit to the display unit: display = value*factor.
UNITS = {
    "m": ({"m": 1}, {"mm": 1000.0}),
    "m/s": ({"m": 1, "s": -1}, {}),
    "rad": ({"rad": 1}, {"deg": 1.0 / DEG}),
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": 1.0 / RPM}),
    "s": ({"s": 1}, {}),
    "Hz": ({"s": -1}, {}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "N/m": ({"kg": 1, "s": -2}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "W": ({"kg": 1, "m": 2, "s": -3}, {}),
    "1/s": ({"s": -1}, {}),
    "m.s": ({"m": 1, "s": 1}, {}),
}

# the vibration state of docs/model.md §4.1 in its order (rows and columns of transition[i,j])
VIBRATION_STATE = (tuple((f"u[{i}]", "m") for i in (1, 2, 3, 4, 6))
                   + tuple((f"v[{i}]", "m/s") for i in (1, 2, 3, 4, 6)))
_RATIO_UNITS = {("m", "m"): None, ("m", "m/s"): "s", ("m/s", "m"): "1/s",
                ("m/s", "m/s"): None}
_PER_HZ_UNITS = {"m": "m.s", "m/s": "m"}

MESHES = (1, 2, 3, 4)
COUPLINGS = (1, 2, 3)
HARMONICS = (1, 2, 3, 4, 5)
RELATIVE = (1, 2, 3, 4, 5, 6, 7)       # delta_1..4 meshes, delta_5..7 twists
MODES = (0, 1, 2, 3, 4, 5)

_MESH_PAIR = {1: "a1-b1", 2: "a2-b2", 3: "b1-c1", 4: "b2-c2"}
_COUPLING_PAIR = {1: "a1-a2", 2: "b1-b2", 3: "c1-c2"}
_RELATIVE_WHAT = {**{i: f"mesh {i} ({_MESH_PAIR[i]}) along the line of action" for i in MESHES},
                  **{4 + j: f"twist {j} ({_COUPLING_PAIR[j]})" for j in COUPLINGS}}


class _Table:
    """The variable table as it is written: each add() takes the next slot of its causality."""

    def __init__(self):
        self.rows: list = []
        self.count = {PARAMETER: 0, INPUT: 0, OUTPUT: 0}

    def add(self, name, type_, causality, description, **kw):
        variability = kw.pop("variability", None)
        if variability is None:
            if causality == PARAMETER:
                variability = "fixed"
            else:
                variability = "continuous" if type_ == "Real" else "discrete"
        self.rows.append(Variable(name, type_, causality, variability, self.count[causality],
                                  description, **kw))
        self.count[causality] += 1

    def param(self, name, description, start, lo, hi, unit=None, type_="Real", **kw):
        self.add(name, type_, PARAMETER, description, unit=unit, start=start, min=lo, max=hi,
                 **kw)

    def out(self, name, description, unit=None, type_="Real", **kw):
        self.add(name, type_, OUTPUT, description, unit=unit, **kw)


def _build():
    """The table in its order (the order is the value references: sections appended later
    come last, so no earlier reference moves)."""
    t = _Table()
    for section in (_train_parameters, _start_parameters, _inputs, _outputs, _statistics,
                    _appended):
        section(t)
    return tuple(t.rows), dict(t.count)


def _train_parameters(t: _Table) -> None:
    # --- parameters (docs/model.md §3 baseline as start values) ---
    for g in "abc":
        t.param(f"z_{g}", f"number of teeth of gear {g}", 55, 5, 500, type_="Integer")
    t.param("beta", "helix angle", 15 * DEG, 0.0, 45 * DEG, unit="rad", display_unit="deg")
    for g in "abc":
        t.param(f"r_{g}", f"base radius of gear {g}", 0.1, 1e-3, 5.0, unit="m")
    for half in ("a1", "a2", "b1", "b2", "c1", "c2"):
        t.param(f"J_{half}", f"mass moment of inertia of gear half {half}", 0.09, 1e-6, 1e4,
                unit="kg.m2")
    for i in MESHES:
        t.param(f"k_mean[{i}]", f"mean mesh stiffness of mesh {i} ({_MESH_PAIR[i]})", 5e8, 1e5,
                1e11, unit="N/m")
    for j in HARMONICS:
        t.param(f"kappa[{j}]", f"stiffness variation coefficient of harmonic {j} of the mesh "
                "frequency (the sum over harmonics must stay below 1)", 0.2 if j == 1 else 0.0,
                0.0, 0.95)
    for j in HARMONICS:
        t.param(f"psi[{j}]", f"phase of stiffness harmonic {j}", 0.0, -2 * math.pi, 2 * math.pi,
                unit="rad", display_unit="deg")
    for i in MESHES:
        t.param(f"phi0[{i}]", f"initial mesh phase of mesh {i}", 0.0, -2 * math.pi, 2 * math.pi,
                unit="rad", display_unit="deg")
    for j in COUPLINGS:
        t.param(f"k_twist[{j}]", f"torsional stiffness of coupling {j} ({_COUPLING_PAIR[j]}), "
                "on the base circle", 1e8, 1e4, 1e12, unit="N/m")
    for i in MESHES:
        t.param(f"b[{i}]", f"half backlash of mesh {i} along the line of action", 5e-5, 0.0, 1e-3,
                unit="m")
    t.param("zeta_mesh", "mesh damping ratio", 0.02, 0.0, 1.0)
    t.param("zeta_twist", "damping ratio of the torsional couplings", 0.02, 0.0, 1.0)
    t.param("mesh_phase_source", "mesh phase: 0 = prescribed by the f_mesh input (the paper), "
            "1 = from the pinion's rotation (drivetrain co-simulation)", 1, 0, 1, type_="Integer")
    t.param("w_in_start", "initial speed of the input shaft, in rad/s (600 rpm = 62.83 rad/s)",
            600 * RPM, -W_START_MAX, W_START_MAX, unit="rad/s", display_unit="rpm")
    t.param("rtol", "relative tolerance of the adaptive integrator", 1e-8, 1e-13, 1e-3)
    t.param("atol", "absolute tolerance of the integrator on relative displacements (rates use "
            "atol times the first mesh natural frequency)", 1e-12, 1e-18, 1e-6, unit="m")


def _start_parameters(t: _Table) -> None:
    t.param("start_state", "start state: 0 = static equilibrium with the mean mesh stiffness, "
            "at rest relative to the rigid rotation (the paper's protocol, docs/model.md §4); "
            "1 = quasi-static: the equilibrium with each mesh's stiffness at its start phase and "
            "the deflection rates of that equilibrium as the phase advances (no start-up "
            "transient); 2 = given: the vibration state of the start_* parameters", 1, 0, 2,
            type_="Integer")
    # the 10-dimensional vibration state of docs/model.md §4.1 (start_state = 2): the five
    # independent relative coordinates (u[1..4] and u[6] of the outputs) and their rates
    for i in MESHES:
        t.param(f"start_mesh[{i}]", f"start_state = 2: relative displacement of mesh {i} at the "
                f"start, the output u[{i}]", 0.0, -START_SPAN, START_SPAN, unit="m")
    t.param("start_twist", "start_state = 2: twist of the pinion halves b1-b2 at the start, the "
            "output u[6]", 0.0, -START_SPAN, START_SPAN, unit="m")
    for i in MESHES:
        t.param(f"start_mesh_rate[{i}]", f"start_state = 2: rate of u[{i}] at the start, the "
                f"output v[{i}]", 0.0, -START_RATE, START_RATE, unit="m/s")
    t.param("start_twist_rate", "start_state = 2: rate of u[6] at the start, the output v[6]",
            0.0, -START_RATE, START_RATE, unit="m/s")
    t.param("start_phase", "start_state = 2: mesh phase of the pinion at the start (mesh i's "
            "stiffness phase is start_phase + phi0[i]; rotation mode: the rigid rotation is "
            "placed so that z_b*theta_b2 = start_phase)", 0.0, 0.0, 2 * math.pi, unit="rad",
            display_unit="deg")


def _inputs(t: _Table) -> None:
    # --- inputs ---
    t.add("tau_in", "Real", INPUT, "input torque on pinion half b2 (positive drives)",
          unit="N.m", start=100.0, min=-1e6, max=1e6)
    t.add("tau_load1", "Real", INPUT, "load torque on output shaft 1 at a1 (positive resists)",
          unit="N.m", start=50.0, min=-1e6, max=1e6)
    t.add("tau_load2", "Real", INPUT, "load torque on output shaft 2 at c1 (positive resists)",
          unit="N.m", start=50.0, min=-1e6, max=1e6)
    t.add("f_mesh", "Real", INPUT, "mesh frequency, used when mesh_phase_source = 0",
          unit="Hz", start=550.0, min=0.0, max=1e5)
    t.add("stats_reset", "Boolean", INPUT, "when true at the start of a step, the statistics "
          "restart there", start=False)


def _outputs(t: _Table) -> None:
    # --- outputs at communication points ---
    t.out("w_in", "speed of the input shaft (b2)", "rad/s", display_unit="rpm")
    t.out("w_out1", "speed of output shaft 1 (a1)", "rad/s", display_unit="rpm")
    t.out("w_out2", "speed of output shaft 2 (c1)", "rad/s", display_unit="rpm")
    t.out("phi_in", "angle of the input shaft (b2)", "rad", display_unit="deg")
    t.out("phi_out1", "angle of output shaft 1 (a1)", "rad", display_unit="deg")
    t.out("phi_out2", "angle of output shaft 2 (c1)", "rad", display_unit="deg")
    for i in MESHES:
        t.out(f"F_mesh[{i}]", f"normal force of mesh {i} ({_MESH_PAIR[i]}), elastic plus damping, "
              "at the communication point (its peaks between points: F_max with stats_reset)",
              "N")
    for i in RELATIVE:
        t.out(f"u[{i}]", f"relative displacement of {_RELATIVE_WHAT[i]}", "m")
    for i in RELATIVE:
        t.out(f"v[{i}]", f"rate of the relative displacement of {_RELATIVE_WHAT[i]}", "m/s")
    for i in MESHES:
        t.out(f"k_mesh[{i}]", f"instantaneous stiffness of mesh {i}", "N/m")
    for i in MESHES:
        t.out(f"contact[{i}]", f"contact state of mesh {i}: 1 drive flank, 0 separated, "
              "-1 back flank", type_="Integer")
    t.out("mode", "power-flow mode from the contact states: 0 none in contact, 1 one mesh, "
          "2 two meshes on one side, 3 one mesh on each side, 4 three, 5 all four",
          type_="Integer")
    for i in MESHES:
        t.out(f"P_mesh[{i}]", f"power through mesh {i}: tangential mesh force times the "
              "base-circle speed of its pinion half", "W")
    t.out("P_in", "input power tau_in*w_in", "W", depends_on=("tau_in",))
    t.out("P_out1", "output power tau_load1*w_out1", "W", depends_on=("tau_load1",))
    t.out("P_out2", "output power tau_load2*w_out2", "W", depends_on=("tau_load2",))


def _statistics(t: _Table) -> None:
    # --- statistics since the last reset, integrated over every internal step ---
    t.out("stat_time", "length of the statistics window", "s")
    for i in RELATIVE:
        t.out(f"rms_u[{i}]", f"RMS (mean included) of u[{i}] over the window", "m")
    for i in RELATIVE:
        t.out(f"mean_u[{i}]", f"mean of u[{i}] over the window", "m")
    for i in MESHES:
        t.out(f"F_max[{i}]", f"largest normal force of mesh {i} over the window", "N")
    for i in MESHES:
        t.out(f"Kd[{i}]", f"dynamic load factor of mesh {i}: F_max over the equal-share static "
              "force tau_in/(4 r_b cos(beta)), tau_in averaged over the window (the present "
              "tau_in while the window is empty)", depends_on=("tau_in",))
    for i in MESHES:
        t.out(f"sep_frac[{i}]", f"share of the window with mesh {i} separated (|u| <= b)")
    for i in MESHES:
        t.out(f"back_frac[{i}]", f"share of the window with mesh {i} on the back flank (u < -b)")
    for i in MESHES:
        t.out(f"impacts[{i}]", f"contact onsets of mesh {i} in the window", type_="Integer")
    for m in MODES:
        t.out(f"mode_frac[{m}]", f"share of the window spent in power-flow mode {m}")
    # an empty window (before the first step) reports the present instant: P_in, P_out1/2
    t.out("P_mean_in", "mean input power over the window", "W", depends_on=("tau_in",))
    t.out("P_mean_out1", "mean power of output shaft 1 over the window", "W",
          depends_on=("tau_load1",))
    t.out("P_mean_out2", "mean power of output shaft 2 over the window", "W",
          depends_on=("tau_load2",))


def _appended(t: _Table) -> None:
    # --- mesh frequency and phase (added after the public minimum of docs/model.md §5) ---
    t.out("mesh_freq", "mesh frequency now: the f_mesh input (mesh_phase_source = 0) or "
          "z_b times the speed of pinion half b2 over 2 pi (mesh_phase_source = 1)", "Hz",
          depends_on=("f_mesh",))
    for i in MESHES:
        t.out(f"mesh_phase[{i}]", f"mesh phase of mesh {i}, wrapped to [0, 2 pi): the phase of "
              "the stiffness k_mean*(1 + sum kappa_j cos(j*phase + psi_j))", "rad",
              display_unit="deg")

    # --- the variational equations (docs/model.md §5.6), appended: value references of the
    # variables above are unchanged ---
    t.param("variational", "integrate the variational equations with the state: the outputs "
            "transition[i,j] (the derivative of the vibration state now with respect to the "
            "one at initialization) and transition_f_mesh[i] (with respect to f_mesh, at the "
            "same elapsed mesh phase); off, they read 0", False, None, None, type_="Boolean")
    for r, (row, row_unit) in enumerate(VIBRATION_STATE, start=1):
        for c, (column, column_unit) in enumerate(VIBRATION_STATE, start=1):
            t.out(f"transition[{r},{c}]", f"d {row}(t) / d {column}(0): state transition "
                  "matrix of the vibration state (variational = true)",
                  _RATIO_UNITS[(row_unit, column_unit)])
    for r, (row, row_unit) in enumerate(VIBRATION_STATE, start=1):
        t.out(f"transition_f_mesh[{r}]", f"d {row}(t) / d f_mesh at the same elapsed mesh phase "
              "(mesh_phase_source = 0, variational = true)", _PER_HZ_UNITS[row_unit])
    # --- the window's extremes of the mesh deflections (docs/model.md §5.5) ---
    for i in MESHES:
        t.out(f"u_min[{i}]", f"smallest u[{i}] over the statistics window (u_min - b: the "
              "closest the drive flank came to opening)", "m")
    for i in MESHES:
        t.out(f"u_max[{i}]", f"largest u[{i}] over the statistics window", "m")
    _transmission_error(t)


def _transmission_error(t: _Table) -> None:
    # --- the static transmission error (docs/model.md §2.9), appended: with every ste[j] = 0
    # the model is the one without it ---
    for j in HARMONICS:
        t.param(f"ste[{j}]", f"amplitude of harmonic {j} of the static transmission error e_i "
                "= sum_j ste[j] cos(j*phase_i + ste_phase[j]), a displacement along the line "
                "of action shared by the four meshes (a negative amplitude is the phase "
                "ste_phase[j] + pi)", 0.0, 0.0, STE_MAX, unit="m")
    for j in HARMONICS:
        t.param(f"ste_phase[{j}]", f"phase of transmission error harmonic {j}", 0.0,
                -2 * math.pi, 2 * math.pi, unit="rad", display_unit="deg")
    for i in MESHES:
        t.out(f"ste_mesh[{i}]", f"static transmission error e_{i} of mesh {i} now: u[{i}] is "
              f"the relative displacement less it, u[{i}] + ste_mesh[{i}] the displacement "
              "itself", "m")


VARIABLES, _COUNT = _build()
N_PARAMETERS = _COUNT[PARAMETER]
N_INPUTS = _COUNT[INPUT]
N_OUTPUTS = _COUNT[OUTPUT]
BY_NAME = {v.name: v for v in VARIABLES}


def of(causality: str):
    return tuple(v for v in VARIABLES if v.causality == causality)


def slot(name: str) -> int:
    """Slot of a variable in its causality's array; KeyError names the unknown variable."""
    try:
        return BY_NAME[name].slot
    except KeyError:
        raise KeyError(f"no FMU variable named {name!r}") from None


# Meshing gears share one base pitch 2 pi r/z (involute geometry): r_a/z_a = r_b/z_b = r_c/z_c.
# The speed ratio comes from the base radii and the mesh phase from z_b, so a tooth count that
# disagreed with its radius would be silently ignored; it is refused instead. The tolerance
# admits radii rounded to 1e-6 relative (0.1 um on a 100 mm radius), no different ratio.
PITCH_RTOL = 1e-6


def base_pitch_mismatch(z_a, z_b, z_c, r_a, r_b, r_c) -> Optional[str]:
    """None if the three gears share one base pitch, else a message naming the values."""
    pinion = r_b / z_b
    for gear, z, radius in (("a", z_a, r_a), ("c", z_c, r_c)):
        if abs(radius / z - pinion) > PITCH_RTOL * pinion:
            return (f"z_{gear} = {z:g} teeth on r_{gear} = {radius:g} m does not mesh with the "
                    f"pinion (z_b = {z_b:g} on r_b = {r_b:g} m): meshing gears share one base "
                    f"pitch, r/z equal to {PITCH_RTOL:g} relative; give r_{gear} = "
                    f"{z * pinion:.9g} m or z_{gear} = {radius / pinion:.6g}")
    return None


def default_parameters() -> dict:
    return {v.name: v.start for v in of(PARAMETER)}


def default_inputs() -> dict:
    return {v.name: v.start for v in of(INPUT)}
