"""Table 3 and the conclusions: records that combine the verdicts of the detailed claims they
name.
"""
from __future__ import annotations

from typing import Iterable

from .core import FAILS, HOLDS, PARTLY, UNMEASURED, combine


DERIVED: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("T3.backlash", "Table 3", "backlash b up: lower onset frequency, wider jump region, more "
     "severe impacts", ("T2.onset", "T2.width", "T2.impacts")),
    ("T3.kappa", "Table 3", "κ up: lower onset frequency, higher response amplitude",
     ("S2.2.onset", "S2.2.amplitude")),
    ("T3.twist", "Table 3", "k_u up: greatly reduced internal torsional vibration, minor effect "
     "on mesh nonlinearity", ("S2.3.torsional", "S2.3.mesh_minor")),
    ("T3.helix", "Table 3", "β up: increased mesh vibration, decreased torsional vibration",
     ("S2.4.mesh_up", "S2.4.twist_down")),
    ("T3.load", "Table 3", "τ_in up: increased overall amplitude, possible suppression or "
     "induction of severe impacts, double-sided impacting at high speed and load",
     ("S2.5.amplitude", "S2.5.suppress", "S2.5.double_sided")),
    ("C1", "Conclusion 1", "strong nonlinear behaviour (jumps, hysteresis, chaotic vibration) "
     "beyond a critical mesh frequency", ("S2.1.jump", "S2.1.chaos", "S3.2.chaotic")),
    ("C2", "Conclusion 2", "backlash dominates onset and severity; larger backlash promotes "
     "separation, severe impacting and more complex states",
     ("T2.onset", "T2.width", "T2.impacts", "T2.state", "T2.double_sided")),
    ("C3", "Conclusion 3", "κ lowers the speed threshold for nonlinear behaviour and raises "
     "vibration amplitudes", ("S2.2.onset", "S2.2.amplitude")),
    ("C4", "Conclusion 4", "the torsional stiffness between the halves controls internal "
     "vibration but has less direct impact on the mesh dynamics",
     ("S2.3.torsional", "S2.3.mesh_minor")),
    ("C5", "Conclusion 5", "the helix angle trades higher dynamic mesh forces for lower "
     "internal torsional oscillation", ("S2.4.mesh_up", "S2.4.twist_down")),
    ("C6", "Conclusion 6", "high load can suppress separation at lower speeds, raises overall "
     "vibration and, at high speed, leads to double-sided impacting",
     ("S2.5.suppress", "S2.5.amplitude", "S2.5.high_freq", "S2.5.double_sided")),
    ("C7", "Conclusion 7", "in the periodic regime power splits evenly to the two outputs, but "
     "the two meshes of the input pinion do not share the load equally",
     ("S3.1.periodic", "S3.1.P_out_equal", "S3.1.Kd_equal", "S3.1.Kd2_gt_Kd1",
      "S3.1.path_power")),
    ("C8", "Conclusion 8", "in the nonlinear regime Kd rises dramatically and the power flow "
     "switches chaotically between modes, with unsteady input/output power",
     ("S3.2.Kd_rise", "S3.2.time_variant", "T4.modes", "S3.2.chaotic", "S3.2.unsteady_power")),
)
