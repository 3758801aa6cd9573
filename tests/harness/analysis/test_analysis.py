"""harness/analysis/curves.py: jumps, onset, hysteresis and maxima on synthetic curves with known
features, then on a real coarse sweep of the baseline FMU."""
from __future__ import annotations

import json
import math

import pytest

from harness.analysis import curves as an
from harness.experiments import sweep as sw


def _rows(direction, freqs, y, sep=None, column="x_rms1"):
    """Sweep-like rows in the order of `freqs` (the sweep order)."""
    sep = sep or [0.0] * len(freqs)
    rows = []
    for f, v, s in zip(freqs, y, sep):
        r = {"direction": direction, "f_mesh": float(f), "Omega": f / 1678.0, column: v}
        for i in range(1, 5):
            r[f"sep{i}"] = s if i == 1 else 0.0
        rows.append(r)
    return rows


GRID = [200.0 + 10.0 * i for i in range(101)]          # 200..1200 Hz


def _noise(i):   # deterministic, small, zero-mean-ish scatter
    return 2e-5 * math.sin(12.9898 * i) * math.cos(78.233 * i)


def test_steps_on_a_flat_curve_are_found_with_their_sign():
    # level 1.0, drop by 0.01 between 600 and 610 Hz, back up by 0.008 between 900 and 910 Hz
    y = [1.0 + _noise(i) - (0.01 if 610 <= f < 910 else 0.0) - (0.002 if f >= 910 else 0.0)
         for i, f in enumerate(GRID)]
    jumps = an.find_jumps(_rows("forward", GRID, y))
    assert [(j.f_from, j.f_to, j.kind) for j in jumps] == [(600.0, 610.0, "down"),
                                                          (900.0, 910.0, "up")]
    assert jumps[0].delta == pytest.approx(-0.01, abs=1e-4)
    assert jumps[1].delta == pytest.approx(0.008, abs=1e-4)


def test_the_same_curve_swept_backward_reverses_the_kinds():
    y = [1.0 - (0.01 if f >= 610 else 0.0) for f in GRID]
    back = list(reversed(GRID))
    rows = _rows("backward", back, [y[GRID.index(f)] for f in back])
    (jump,) = an.find_jumps(rows)
    assert (jump.f_from, jump.f_to, jump.kind) == (610.0, 600.0, "up")


def test_a_smooth_steep_resonance_is_not_a_jump():
    # a damped resonance peak: steep flanks (steps up to ~0.03 per point) but smooth
    y = [1.0 + 0.5 / math.sqrt((1 - (f / 700.0) ** 2) ** 2 + (0.1 * f / 700.0) ** 2) * 0.1
         + _noise(i) for i, f in enumerate(GRID)]
    assert an.find_jumps(_rows("forward", GRID, y)) == []


def test_a_jump_on_a_sloped_trend_and_a_two_point_jump_are_found_once():
    # slope 1e-3 per point (above the floor on its own), a drop of 0.02 spread over two steps
    y = []
    for i, f in enumerate(GRID):
        v = 1.0 + 1e-3 * i
        if f == 700.0:
            v -= 0.01
        if f >= 710.0:
            v -= 0.02
        y.append(v)
    jumps = an.find_jumps(_rows("forward", GRID, y))
    assert len(jumps) == 1
    assert (jumps[0].f_from, jumps[0].f_to, jumps[0].kind) == (690.0, 710.0, "down")
    assert jumps[0].delta == pytest.approx(-0.02 + 2e-3, abs=1e-9)


def test_steps_below_the_floor_are_not_jumps():
    y = [1.0 - (5e-4 if f >= 610 else 0.0) for f in GRID]
    assert an.find_jumps(_rows("forward", GRID, y)) == []
    assert len(an.find_jumps(_rows("forward", GRID, y), floor=1e-4)) == 1


def test_scatter_inside_a_noisy_region_is_not_reported():
    # a region of large point-to-point scatter (a chaotic band) entered and left by jumps
    y = []
    for i, f in enumerate(GRID):
        v = 1.0
        if 500 <= f < 800:
            v = 0.95 + 0.004 * math.sin(2.7 * i)
        y.append(v)
    jumps = an.find_jumps(_rows("forward", GRID, y))
    assert [j.kind for j in jumps] == ["down", "up"]
    assert jumps[0].f_to == 500.0 and jumps[1].f_from == 790.0


def test_main_jump_picks_the_largest_of_its_kind():
    jumps = [an.Jump(1, 2, -0.01), an.Jump(3, 4, -0.03), an.Jump(5, 6, 0.02)]
    assert an.main_jump(jumps, "down") == an.Jump(3, 4, -0.03)
    assert an.main_jump(jumps, "up") == an.Jump(5, 6, 0.02)
    assert an.main_jump([], "up") is None
    with pytest.raises(ValueError, match="sideways"):
        an.main_jump(jumps, "sideways")


def test_onset_is_the_first_separated_point_in_sweep_order():
    sep = [0.3 if 700 <= f <= 900 else 0.0 for f in GRID]
    fw = _rows("forward", GRID, [1.0] * len(GRID), sep)
    bw = list(reversed(_rows("backward", GRID, [1.0] * len(GRID), sep)))
    assert an.onset_frequency(fw) == 700.0
    assert an.onset_frequency(bw) == 900.0
    assert an.onset_per_mesh(fw) == {"sep1": 700.0, "sep2": None, "sep3": None, "sep4": None}
    assert an.onset_frequency(_rows("forward", GRID, [1.0] * len(GRID))) is None


def test_hysteresis_bands_are_the_runs_where_the_directions_differ():
    fw_y = {f: 1.0 - (0.01 if 700 <= f <= 900 else 0.0) for f in GRID}
    bw_y = {f: 1.0 - (0.01 if 500 <= f <= 900 else 0.0) - (0.01 if 1000 <= f <= 1050 else 0.0)
            for f in GRID}
    fw = _rows("forward", GRID, [fw_y[f] for f in GRID])
    back = list(reversed(GRID))
    bw = _rows("backward", back, [bw_y[f] for f in back])
    assert an.hysteresis_bands(fw, bw) == [[500.0, 690.0], [1000.0, 1050.0]]
    assert an.hysteresis_bands(fw, bw, tol=0.02) == []
    assert an.band_width([[500.0, 690.0], [1000.0, 1050.0]]) == 240.0


def test_maximum_and_where():
    y = [1.0, 3.0, 2.0, 3.0]
    rows = _rows("forward", [100.0, 200.0, 300.0, 400.0], y)
    assert an.maximum(rows, "x_rms1") == {"value": 3.0, "f_mesh": 200.0}


def test_split_directions_refuses_an_unknown_direction():
    with pytest.raises(ValueError, match="sideways"):
        an.split_directions([{"direction": "sideways"}])


def test_curve_summary_on_a_real_coarse_sweep(fmu_path):
    # baseline: forward separates from ~1740 Hz with a drop of the RMS (teeth in the backlash);
    # backward stays separated down to ~1350 Hz and regains contact with a jump up
    freqs = sw.frequencies(1000, 2600, 100)
    rows = sw.sweep_directions(fmu_path, sw.DIRECTIONS, freqs, settle=50, record=30)
    fw, bw = an.split_directions(rows)
    s = an.curve_summary(fw, bw)
    json.dumps(s, allow_nan=False)
    f_on, b_on = s["forward"]["onset"], s["backward"]["onset"]
    assert 1600.0 <= f_on <= 1900.0
    assert b_on is not None and b_on > f_on         # coming down from above
    low, high = s["backward"]["separated_range"]
    assert low < f_on                               # separated below the forward onset
    down = s["forward"]["columns"]["x_rms1"]["jump_down"]
    assert down is not None and down["f_to"] == f_on
    up = s["backward"]["columns"]["x_rms1"]["jump_up"]
    assert up is not None and up["f_from"] == low   # contact regained below the last separated
    bands = s["hysteresis"]["x_rms1"]
    assert bands and any(lo <= low and f_on - 100.0 <= hi for lo, hi in bands)
