"""The verdicts, the thresholds (each with its reason), a claim's record and the rule registry
(rule(): each claim's rule with its citation of the orbits, one table).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable, Mapping, Optional

from harness.protocol import DIRECTIONS


HOLDS, PARTLY, FAILS, UNMEASURED = "holds", "partly", "does not hold", "not measured"
VERDICTS = (HOLDS, PARTLY, FAILS, UNMEASURED)
N_MESH, N_U = 4, 7
MESH_DOFS, TWIST_DOFS, ALL_DOFS = (1, 2, 3, 4), (5, 6, 7), tuple(range(1, N_U + 1))
MODE_NAMES = ("0", "I", "II", "III", "IV", "V")
BRANCHES = DIRECTIONS                  # a sweep direction is the branch it reaches
STUDIES = ("backlash", "kappa", "twist", "helix", "torque",
           # the static transmission error's (docs/model.md §2.9; claims/ste.py)
           "ste", "torque_ste", "backlash_ste")


# A trend ("increases", "reduces") must move the amplitude by more than 5% from one case to
# the next: about a line width at full scale on the paper's frequency-response plots, so a
# smaller change is not what a reader of those figures sees; the integrator's error on these
# statistics is ~1e-6 relative (verify: periodic), far below.
TREND_EPS = 0.05
# "Dramatically reduces" (k_u, quadrupled from 5e7 to 2e8 N/m across the study): at least a
# factor 2, half of what a static twist proportional to 1/k_u would give.
DRAMATIC_FACTOR = 2.0
# "Relatively minor" effect on the meshes: the change of the mesh amplitude, in log ratio, is
# less than half the change of the torsional amplitude over the same study (the paper
# contrasts the two effects as different in size).
MINOR_FRACTION = 0.5
# "Equal" (Kd1 = Kd3, P_out1 = P_out2, P1 = P3): within 1e-3 relative. The FMU's peak forces
# are accurate to ~3e-4 relative at its default tolerances (verify: peak_force), the A/C
# imperfection phi0[3] = 1e-9 rad shifts them by ~1e-7; 1e-3 is three times the numerical
# error and far below any design-relevant imbalance. "Unequal" (P1 != P2, Kd2 > Kd1) is the
# complement: a difference beyond that tolerance.
EQUAL_TOL = 1e-3
# §3.2: "the dynamic load factors ... increase significantly, often by a factor of 2 or more".
KD_FACTOR = 2.0
# A power-flow mode "occurs" when its time share is >= 1e-3: one mesh period in a window of
# 1000 (the full protocol), longer than a single glancing contact at a flank boundary.
MODE_MIN_SHARE = 1e-3
# "Fluctuates wildly" (power of the four paths): the standard deviation of a path's power is at
# least half its mean, i.e. the swings are of the order of the power transmitted itself.
WILD_FLUCTUATION = 0.5
# "Large fluctuations" of input/output power: a standard deviation of at least 10% of the mean
# power (a swing a drivetrain downstream would feel as a torque ripple of that order).
LARGE_FLUCTUATION = 0.1
# "Predominantly chaotic", "highly irregular": most (more than half) of the separated points
# have no Poincaré period.
PREDOMINANT = 0.5
# Studies whose case with this value is the baseline model (the paper's Table 1).
BASELINE_CASES = (("torque", 100.0), ("kappa", 0.2), ("helix", 15.0), ("twist", 1e8))


# the model a verdict is for: the paper's, or (claims/ste.py) the one with a transmission error
PAPER_MODEL = "no STE (the paper's)"


class Missing(LookupError):
    """The results a rule needs are not there; the message says which."""


@dataclass
class Claim:
    id: str
    source: str                 # paper section / table
    claim: str                  # the paper's words, briefly
    method: str                 # how we measure it, one sentence
    measured: dict = field(default_factory=dict)
    verdict: str = UNMEASURED
    note: str = ""
    derived_from: tuple = ()
    model: str = PAPER_MODEL    # the model the verdict is for (claims/ste.py)
    decides: str = ""           # the numbers that decide the verdict, one line (the report's)

    def as_dict(self) -> dict:
        return {**asdict(self), "derived_from": list(self.derived_from)}


# ---- the rules ------------------------------------------------------------------------------

Rule = Callable[[Mapping], tuple[dict, str, str]]   # results -> (measured, verdict, note)
Decides = Callable[[Mapping], str]                  # measured -> the line that decides


@dataclass(frozen=True)
class Spec:
    """A claim's rule and, beside it, what it cites of the periodic orbits (cites.py): keys
    "orbits_*" added to its measured numbers; the verdict stays the rule's."""
    id: str
    source: str
    claim: str
    method: str
    rule: Rule
    decides: Decides
    cite: Optional[Callable[[Mapping], dict]] = None


SPECS: list[Spec] = []


def rule(id: str, source: str, claim: str, method: str, *, decides: Decides,
         cite: Optional[Callable[[Mapping], dict]] = None):
    """Register a claim's rule; `decides` writes, from the rule's measured numbers, the one
    line of the report's claims table that carries the figure deciding the verdict."""
    def add(func: Rule) -> Rule:
        SPECS.append(Spec(id, source, claim, method, func, decides, cite))
        return func
    return add


def combine(verdicts: Iterable[str]) -> str:
    """One verdict from parts: all hold -> holds; none holds or partly (and one is measured)
    -> does not hold; none measured -> not measured; anything else -> partly (including
    every measured part holding while another is not measured)."""
    vs = list(verdicts)
    if not vs or all(v == UNMEASURED for v in vs):
        return UNMEASURED
    if all(v == HOLDS for v in vs):
        return HOLDS
    if not any(v in (HOLDS, PARTLY) for v in vs):
        return FAILS
    return PARTLY
