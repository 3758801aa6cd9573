"""Pseudo-arclength continuation of the branches (the tracer): steps, reported grid points,
bifurcations located between points, branch switching at period doublings. The tracer grows
its branches as BranchTrace and its bifurcations in a list; orbits() (api.py) freezes them
into the OrbitsResult once every branch is traced.

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from harness import fmi
from harness.analysis import floquet

from .settings import CRITICAL_TOL, GRAZING_ZERO, JOIN_DISTANCE, N_X, OrbitError
from .results import Bifurcation, Branch, Origin, OrbitPoint
from .shooting import ShootingMap
from .newton import _Corrected, _z, correct, finish


@dataclass
class BranchTrace:
    """A branch while it is traced: its points so far and, once it ends, why; the tracer
    appends to it and frozen() is its Branch once the computation is done."""

    id: int
    period: int
    parameter: str
    origin: Optional[Origin] = None
    points: list[OrbitPoint] = field(default_factory=list)
    end: str = ""
    joined: Optional[int] = None

    def frozen(self) -> Branch:
        return Branch(self.id, self.period, self.parameter, tuple(self.points), self.origin,
                      self.end, self.joined)


OnOrbitPoint = Callable[[BranchTrace, OrbitPoint], None]   # (the branch so far, its new point)


class _Tracer:
    """Continuation of branches in one ShootingMap; collects branches (BranchTrace) and
    bifurcations (an index into `bifurcations` is how branches name them)."""

    def __init__(self, smap: ShootingMap, max_period: int,
                 progress: Optional[OnOrbitPoint] = None):
        self.smap, self.max_period = smap, max_period
        self.progress = progress
        self.par = smap.parameter
        self.s = smap.settings
        self.branches: list[BranchTrace] = []
        self.bifurcations: list[Bifurcation] = []
        self._vectors: dict[int, np.ndarray] = {}

    # -- one branch --
    def start(self, first: OrbitPoint) -> BranchTrace:
        """The period-1 branch (id 0) traced from its first orbit."""
        base = BranchTrace(0, 1, self.par.name)
        self.branches.append(base)
        return self.trace(base, first)

    def trace(self, branch: BranchTrace, first: OrbitPoint) -> BranchTrace:
        par, s = self.par, self.s
        branch.points.append(first)
        if self.progress:
            self.progress(branch, first)
        ds = math.inf                   # the first step: as long as the caps allow
        left_origin = branch.origin is None
        while len(branch.points) < s.max_points:
            a = branch.points[-1]
            b, found, ds = self._step(branch, a, ds)
            if b is None:
                branch.end = (f"the corrector failed at {par.name} = {a.lam:.6g} (step below "
                              "the smallest)")
                break
            self.bifurcations += [f for f in found if par.inside(f.lam)]
            if not par.inside(b.lam):
                branch.end = f"left the range at {par.name} = {b.lam:.6g}"
                break
            branch.points.append(b)
            if self.progress:
                self.progress(branch, b)
            if branch.origin is not None:
                near = self._near_parent(branch, b)
                origin = branch.origin
                reach = max(JOIN_DISTANCE, 4 * origin.step)
                if near.get(origin.bifurcation, math.inf) > 2 * reach:
                    left_origin = True
                collapsed = origin.kind != "period_doubling" or b.distinct < 2 * reach
                ends = [k for k, d in near.items() if d < reach and collapsed
                        and (left_origin or k != origin.bifurcation)]
                if ends:
                    branch.joined = ends[0]
                    bif = self.bifurcations[ends[0]]
                    branch.end = (f"joined branch {bif.branch} at its "
                                  f"{bif.kind.replace('_', ' ')} at {par.name} = {bif.lam:.6g}")
                    break
            if _stuck(branch.points, par.max_step):
                branch.end = (f"stuck at {par.name} = {b.lam:.6g}: the tangent turned back and "
                              "forth in a hundredth of a grid step (a branch point)")
                break
        else:
            branch.end = f"{s.max_points} points"
        return branch

    def _near_parent(self, branch: BranchTrace, b: OrbitPoint) -> dict[int, float]:
        """{index: distance} from b to each bifurcation of the parent branch that starts
        branches like this one (period doublings for a doubled branch, branch points for a
        branch of the same period), in max(|x - x_bif|, |lam - lam_bif| / scale); infinite
        unless x - x_bif points along the bifurcation's eigenvector (|cos| > 0.9): a branch
        that comes back to a bifurcation arrives along it (x_bif +- eps v), one that only
        passes by does not."""
        kind = branch.origin.kind
        out = {}
        for k, bif in enumerate(self.bifurcations):
            if bif.branch != branch.origin.branch or _switch_kind(bif) != kind:
                continue
            dx = b.x - bif.point.x
            distance = max(float(np.abs(dx).max()), abs(b.lam - bif.lam) / self.par.scale)
            v = self._eigenvector(k)
            norm = float(np.linalg.norm(dx))
            aligned = norm > 0 and abs(float(dx @ v)) > 0.9 * norm
            out[k] = distance if aligned or k == branch.origin.bifurcation else math.inf
        return out

    def _eigenvector(self, index: int) -> np.ndarray:
        """The unit eigenvector of the multiplier -1 (period doubling) or +1 (branch point)
        at bifurcation `index`."""
        if index not in self._vectors:
            bif = self.bifurcations[index]
            target = -1.0 if _switch_kind(bif) == "period_doubling" else 1.0
            w, v = np.linalg.eig(bif.point.monodromy)
            vec = np.real(v[:, int(np.argmin(np.abs(w - target)))])
            self._vectors[index] = vec / np.linalg.norm(vec)
        return self._vectors[index]

    def _reported(self, branch: BranchTrace, a: OrbitPoint) -> bool:
        """Whether the branch's next point is reported on the grid: always on the period-1
        branch (its every bifurcation is listed), and on a branch of a longer period where a
        sweep could settle on its orbits: stable ones, and unstable ones whose largest
        multiplier per mesh period is below settings.report_radius (a sweep lingers a grid
        step or two on an orbit that has just lost stability; analysis/floquet.py
        jump_explanations). Deep in an unstable stretch of such a branch, where no sweep
        point can settle, the steps are adaptive, up to report_steps grid steps, and land on
        no grid value."""
        if branch.period == 1 or a.stable:
            return True
        radius = float(np.abs(a.multipliers).max()) ** (1.0 / branch.period)
        return radius < self.s.report_radius

    def _step(self, branch: BranchTrace, a: OrbitPoint, ds: float,
              reported: Optional[bool] = None):
        """(next point, bifurcations between a and it, next arclength step): on a reported
        stretch (_reported) where the branch is a graph over the parameter, the next grid
        value if the step allows it; otherwise an arclength step of ds, halved until
        accepted. A long step off a reported stretch that lands on one is taken again as a
        reported step, so a stretch entered from deep in an unstable one starts on the grid."""
        par, s = self.par, self.s
        scale = par.scale
        za = _z(a, scale)
        t = a.tangent
        tx = float(np.abs(t[:N_X]).max())
        tl = float(t[N_X])
        if reported is None:
            reported = self._reported(branch, a)
        stride = par.max_step * (1 if reported else s.report_steps)
        ds_cap = min(stride / scale / max(abs(tl), 1e-12), s.max_dx / max(tx, 1e-12))
        ds_min = 1e-6 * par.max_step / scale
        ds = min(ds, ds_cap)
        if reported and abs(tl) >= 0.5:
            target = self._grid_after(a.lam, math.copysign(1.0, tl))
            along = (target - a.lam) / scale / tl
            if 0 < along <= min(1.5 * ds, 1.01 * ds_cap):
                zp = za + along * t
                zp[N_X] = target / scale
                got = self._accept(branch, a, zp, np.eye(N_X + 1)[N_X], zp.copy(),
                                   fixed=target)
                if got is not None:
                            return got[0], got[1], min(1.5 * along, ds_cap)
                ds = min(ds, 0.5 * along)
        while ds >= ds_min:
            zp = za + ds * t
            got = self._accept(branch, a, zp, t, zp)
            if got is not None:
                if not reported and abs(got[0].lam - a.lam) > 1.01 * par.max_step and \
                        self._reported(branch, got[0]):
                    return self._step(branch, a, ds, reported=True)
                return got[0], got[1], min(1.5 * ds, ds_cap)
            ds *= 0.5
        return None, [], ds

    def _accept(self, branch, a, zp, row, ref, fixed: Optional[float] = None):
        """(the corrected point, the bifurcations between a and it) from the predictor zp,
        or None when the step is to be shortened: the corrector failed or needed many
        iterations, moved the point by more than half the predictor's step (the predictor was
        poor: the branch curves within the step, and a long step can land on another part
        of it), the state changed by more than 2 max_dx, the tangent turned by more than
        max_turn, or a test function changed sign but its zero is not a bifurcation (the
        step jumped between two close parts of the branch, as next to a fold at grazing)."""
        s = self.s
        c = correct(self.smap, zp, branch.period, row, ref, fixed=fixed,
                    iterations=s.accept_iterations)
        if c is None or c.iterations > s.accept_iterations:
            return None
        zc = np.concatenate([c.x, [c.lam / self.par.scale]])
        za = _z(a, self.par.scale)
        if np.linalg.norm(zc - zp) > 0.5 * np.linalg.norm(zp - za) + 1e3 * self.smap.newton_tol:
            return None
        if float(np.abs(c.x - a.x).max()) > 2 * s.max_dx:
            return None
        try:
            b = finish(self.smap, c, branch.period, a.tangent)
        except fmi.FMUError:
            return None
        if float(b.tangent @ a.tangent) < s.max_turn:
            return None
        if branch.period > 1 and b.distinct < 1e-6 <= a.distinct:
            return None                 # fell back onto the lower-period orbit
        got = self._locate_between(branch, a, b)
        if got is None:
            return None
        found, b = got
        return b, found

    def _grid_after(self, lam: float, sign: float) -> float:
        par = self.par
        k = (lam - par.start) / par.max_step * par.direction
        nxt = math.floor(k + 1e-3) + 1 if sign * par.direction > 0 else math.ceil(k - 1e-3) - 1
        return par.start + nxt * par.max_step * par.direction

    # -- bifurcations between two points --
    def _locate_between(self, branch: BranchTrace, a: OrbitPoint, b: OrbitPoint
                        ) -> Optional[tuple[list, OrbitPoint]]:
        """(the bifurcations between neighbouring points a and b, located; b), or None if a
        test function's zero is not a bifurcation (see _accept)."""
        found = []
        turned = a.tangent[N_X] * b.tangent[N_X] < 0
        if turned:
            found.append(("fold", "turn", None))
        changed = floquet.crossings(a.tests, b.tests)
        for kind in changed:
            if kind == "fold" and turned:
                continue
            found.append((kind, "det", None))
        for test, mesh in floquet.grazing_changes(a.grazing, b.grazing):
            found.append(("grazing", test, mesh))
        out = []
        for kind, test, mesh in found:
            twin = next((f for f in out if kind == "grazing" == f.kind and f.test == test
                         and self._at_zero(f.point, a, b, test, mesh)), None)
            if twin is not None:             # the mirror mesh (side A / side C) grazes there
                out.append(replace(twin, mesh=mesh + 1))
                continue
            bif = self._locate(branch, a, b, kind, test, mesh)
            if bif is False:
                return None
            if bif is not None:
                out.append(bif)
        return out, b

    def _at_zero(self, point, a, b, test, mesh) -> bool:
        value = float(point.grazing[test][mesh])
        return abs(value) <= GRAZING_ZERO * max(abs(float(a.grazing[test][mesh])),
                                                abs(float(b.grazing[test][mesh])))

    def _value(self, point: OrbitPoint, kind: str, test: str, mesh: Optional[int]) -> float:
        if kind == "grazing":
            return float(point.grazing[test][mesh])
        return float(point.tests[kind])

    def _locate(self, branch, a, b, kind, test, mesh):
        """The bifurcation of `kind` between a and b, on the chord between them (each trial
        point corrected onto the branch in the hyperplane through it normal to the chord):
        a turning fold as the extreme of the parameter (Brent's method, corrections only),
        the others as the zero of their test function (Illinois; grazing trials need only
        the sampled run, multiplier tests a monodromy each). False if what is found is not a
        bifurcation (its critical multiplier is not at +1, -1 or on the unit circle, a
        grazing test is not at zero, or the fold's parameter is not beyond both ends: the
        step jumped), None for a neutral saddle."""
        par, s = self.par, self.s
        scale = par.scale
        za, zb = _z(a, scale), _z(b, scale)
        chord = zb - za
        length = float(np.linalg.norm(chord))
        unit = chord / length
        tol = s.locate_share * par.max_step
        corrected: dict = {}
        at = {0.0: a, 1.0: b}

        def correction(sigma: float) -> _Corrected:
            if sigma not in corrected:
                ref = za + sigma * chord
                c = correct(self.smap, ref, branch.period, unit, ref)
                if c is None:
                    raise OrbitError(f"no orbit on the chord at sigma = {sigma:g}")
                corrected[sigma] = c
            return corrected[sigma]

        def point_at(sigma: float, full: bool) -> OrbitPoint:
            if sigma in at and (at[sigma].monodromy is not None or not full):
                return at[sigma]
            at[sigma] = finish(self.smap, correction(sigma), branch.period, a.tangent,
                               monodromy=full)
            return at[sigma]

        try:
            if test == "turn":
                up = 1.0 if a.tangent[N_X] > 0 else -1.0
                found = minimize_scalar(lambda sg: -up * correction(sg).lam, bounds=(0.0, 1.0),
                                        method="bounded",
                                        options={"xatol": min(1e-3, 1e-4 / length)})
                sigma = float(found.x)
                point = point_at(sigma, True)
                if up * point.lam - max(up * a.lam, up * b.lam) < -tol:
                    return False
                bracket = (point.lam, point.lam)
            else:
                full = kind != "grazing"

                def value(sigma: float) -> float:
                    return self._value(point_at(sigma, full), kind, test, mesh)

                def done(lo: float, hi: float) -> bool:
                    return abs(at[lo].lam - at[hi].lam) < tol

                fa, fb = value(0.0), value(1.0)
                sigma, got = floquet.illinois(value, 0.0, 1.0, fa, fb, done)
                keys = sorted(at)
                lo = max(k for k in keys if k <= sigma)
                hi = min(k for k in keys if k >= sigma)
                bracket = tuple(sorted((at[lo].lam, at[hi].lam)))
                if kind == "grazing" and not self._at_zero(at[sigma], a, b, test, mesh):
                    return False
                point = point_at(sigma, True)
        except (OrbitError, fmi.FMUError, ValueError):
            return False
        return _classified(kind, branch, point, a, mesh, test, bracket)

    # -- branch switching --
    def switch_all(self, switch_at: Sequence[str]) -> None:
        """Branch switching, breadth first from the period-1 branch: at each bifurcation of
        a kind in switch_at the branch that starts there (a doubled period at most
        max_period), unless a branch traced already ends or starts at it, up to
        settings.max_branches in all."""
        branches, bifurcations = self.branches, self.bifurcations
        queue = list(branches)
        while queue and len(branches) < self.s.max_branches:
            parent = queue.pop(0)
            for index in range(len(bifurcations)):
                bif = bifurcations[index]
                kind = _switch_kind(bif)
                if bif.branch != parent.id or kind is None or kind not in switch_at:
                    continue
                if kind == "period_doubling" and 2 * parent.period > self.max_period:
                    continue
                if any(b.joined == index or (b.origin and b.origin.bifurcation == index)
                       for b in branches):
                    continue                 # an end of a branch already traced
                if len(branches) >= self.s.max_branches:
                    break
                child = self.switch(parent, index)
                if child is not None:
                    queue.append(child)

    def switch(self, parent: BranchTrace, index: int) -> Optional[BranchTrace]:
        """The branch that bifurcates at `index` (in self.bifurcations) of `parent`, traced
        away from it; None if no orbit of it is found next to the bifurcation.

        At a period doubling the branch of twice the period: near the bifurcation the doubled
        orbit is x_pd +- eps v + O(eps^2) (v the eigenvector of the multiplier -1) at
        lam - lam_pd = O(eps^2): Newton on P_2n from x_pd + eps v with the constraint
        v . (x - x_pd) = eps. At a branch point (a multiplier through +1 without the branch
        turning: the symmetry-breaking pitchfork of the A/C-symmetric train, imperfect by the
        protocol's 1e-9 rad) the branch of the same period along v, the eigenvector of +1, in
        the same way; its mirror image (-eps, meshes 1, 2 and 3, 4 exchanged) is not traced.
        The first eps of switch_step, halved, whose orbit lies within one max_step of the
        bifurcation starts the branch (a doubled branch can be steep: at the baseline's first
        one lam moves by ~3700 eps^2 grid steps of 100 Hz)."""
        s, par = self.s, self.par
        bif = self.bifurcations[index]
        kind = _switch_kind(bif)
        point = bif.point
        period = 2 * parent.period if kind == "period_doubling" else parent.period
        target = -1.0 if kind == "period_doubling" else 1.0
        w, v = np.linalg.eig(point.monodromy)
        k = int(np.argmin(np.abs(w - target)))
        vec = np.real(v[:, k])
        vec = vec / np.abs(vec).max()
        zpd = _z(point, par.scale)
        unit = np.concatenate([vec, [0.0]]) / np.linalg.norm(vec)
        best = None
        eps = s.switch_step
        while eps >= s.switch_step / 128:
            z0 = zpd + eps * np.linalg.norm(vec) * unit
            c = correct(self.smap, z0, period, unit, z0.copy())
            if c is not None:
                try:
                    first = finish(self.smap, c, period, None)
                except fmi.FMUError:
                    first = None
                if first is not None and first.true_period == period and (
                        kind == "period_doubling" or float(np.abs(first.x - point.x).max())
                        > 0.5 * eps):
                    off = abs(first.lam - point.lam)
                    if best is None or off < best[0]:
                        best = (off, eps, first)
                    if off <= par.max_step:
                        break
            eps *= 0.5
        if best is None:
            return None
        _, eps, first = best
        t = first.tangent
        if float(t @ (_z(first, par.scale) - zpd)) < 0:
            first = replace(first, tangent=-t)
        branch = BranchTrace(len(self.branches), period, par.name,
                             origin=Origin(parent.id, index, kind, eps))
        self.branches.append(branch)
        self.bifurcations[index] = replace(bif, child=branch.id)
        return self.trace(branch, first)




def _classified(kind: str, branch: BranchTrace, point: OrbitPoint, a: OrbitPoint, mesh, test,
                bracket):
    """The Bifurcation located at `point`, or False if its critical multiplier says it is
    not one (not at +1, -1 or on the unit circle), None for a neutral saddle."""
    mu = point.multipliers
    # at a grazing orbit the map is not smooth and its differences straddle the kink:
    # its multiplier is the branch's on the side the continuation came from
    crit = floquet.critical_multiplier(a.multipliers if kind == "grazing" else mu, kind)
    if kind == "fold" and abs(crit - 1.0) > CRITICAL_TOL:
        return False
    if kind == "period_doubling" and abs(crit + 1.0) > CRITICAL_TOL:
        if not abs(abs(crit) - 1.0) <= CRITICAL_TOL:
            return False
        kind = "neimark_sacker"         # a complex pair through the circle next to -1
    elif kind == "neimark_sacker":
        if not floquet.neimark_sacker_pair(mu):
            return None                  # a neutral saddle: no bifurcation
        if abs(abs(crit) - 1.0) > CRITICAL_TOL:
            return False
    return Bifurcation(kind, branch.id, point.lam, point.f_mesh, crit, point,
                       None if mesh is None else mesh + 1, test, bracket)


def _stuck(points: Sequence[OrbitPoint], max_step: float, turns: int = 4) -> bool:
    """The last points turned back and forth `turns` times within a hundredth of a step."""
    last = points[-(turns + 2):]
    if len(last) < turns + 2:
        return False
    signs = [p.tangent[N_X] > 0 for p in last]
    flips = sum(a != b for a, b in zip(signs, signs[1:]))
    lams = [p.lam for p in last]
    return flips >= turns and max(lams) - min(lams) < 0.01 * max_step


def _switch_kind(bif: Bifurcation) -> Optional[str]:
    """What branch starts at a bifurcation: "period_doubling" (twice the period),
    "branch_point" (a fold without turning, real multiplier +1: the same period), or None."""
    if bif.kind == "period_doubling":
        return "period_doubling"
    if bif.kind == "fold" and bif.test == "det":
        return "branch_point"
    return None
