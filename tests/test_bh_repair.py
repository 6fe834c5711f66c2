"""Repair of digitised B-H curves (issue 12 §5): least-squares, monotone, slope >= mu0; strict refuses."""

from __future__ import annotations

import copy
import pickle
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import shipped
import yaml
from scipy.optimize import lsq_linear

from mrvalve.base.errors import ConfigError, MrvalveWarning
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import solve_design
from mrvalve.magnetics.femm.problem import build_problem
from mrvalve.materials.library import MU0, REPAIR_MAX_SHIFT, Material, load_library, material_from_spec, repair_bh
from mrvalve.tables.build import build_table
from mrvalve.tables.store import load_table, save_table

LIBRARY = load_library()
NONLINEAR = [k for k, m in LIBRARY.items() if not m.is_linear]

# a wiggle (bh[4] below bh[3]) and, near saturation, a segment with slope 0.4 mu0 (bh[6] -> bh[7])
WIGGLY = [[0, 0], [500, 0.9], [2000, 1.45], [10000, 1.76], [20000, 1.75], [50000, 1.95], [100000, 2.06],
          [200000, 2.11]]

NOISE = 0.01  # relative standard deviation of the digitising noise of the physics test
SEED = 0


def _constraints_hold(points) -> bool:
    h, b = np.array(points).T
    return bool(np.all(np.diff(b) > 0) and np.all(np.diff(b) >= MU0 * np.diff(h) * (1 - 1e-9)))


def _repaired(points):
    with pytest.warns(MrvalveWarning):
        return material_from_spec("wiggly", {"bh": points})


# -- the repair itself ----------------------------------------------------------
@pytest.mark.parametrize("key", NONLINEAR)
def test_library_curves_need_no_repair_and_come_back_bit_for_bit(key):
    m = LIBRARY[key]
    points, repairs = repair_bh(m.bh_points)
    assert repairs == () and m.bh_repairs == ()
    assert [(x.hex(), y.hex()) for x, y in points] == [(x.hex(), y.hex()) for x, y in m.bh_points]


def test_monotone_user_curve_is_unchanged_and_silent():
    given = [[0.1 * 3, 0.1 + 0.2], [1e3 / 3, 1 / 3 + 1], [7777.7, 1.7000000000000002], [1e5, 1.9]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = material_from_spec("ok", {"bh": given})
    assert m.bh_repairs == ()
    assert m.bh_points[1:] == tuple((float(h), float(b)) for h, b in given)


def test_wiggle_and_sub_mu0_slope_are_repaired_locally():
    m = _repaired(WIGGLY)
    assert _constraints_hold(m.bh_points)
    moved = {r.index for r in m.bh_repairs}
    assert moved == {3, 4, 6, 7}
    for k, (given, used) in enumerate(zip(WIGGLY, m.bh_points, strict=True)):
        if k not in moved:  # every other point is kept exactly
            assert used == (float(given[0]), float(given[1]))
    # a pooled run lies on one line of slope mu0: B - mu0 H is the same for its points
    m_used = {k: b - MU0 * h for k, (h, b) in enumerate(m.bh_points)}
    assert m_used[3] == pytest.approx(m_used[4], abs=1e-14)
    assert m_used[6] == pytest.approx(m_used[7], abs=1e-14)
    # the pooled value is the mean of the given magnetisation terms (least squares of equal weights)
    given_m = [b - MU0 * h for h, b in WIGGLY]
    assert m_used[3] == pytest.approx(0.5 * (given_m[3] + given_m[4]), abs=1e-14)
    assert all(r.shift == r.b_used - r.b_given and r.b_given == WIGGLY[r.index][1] for r in m.bh_repairs)


def test_the_repaired_curve_is_a_working_material():
    m = _repaired(WIGGLY)
    h = np.geomspace(1.0, 1e6, 4000)
    assert np.all(np.diff(m.b_of_h(h)) > 0)
    b = np.linspace(0.0, 3.0, 3001)
    assert np.all(np.diff(m.h_of_b(b)) > 0)
    again = Material("copy", "steel", 0.0, "test", bh_points=m.bh_points)  # strict constructor accepts it
    assert again.bh_points == m.bh_points
    assert pickle.loads(pickle.dumps(m)) == m


def test_slope_below_mu0_from_the_origin_keeps_the_origin():
    # 0.12 T at 100 kA/m is below mu0 H = 0.1257 T: only a slope of mu0 from (0, 0) is left
    points, repairs = repair_bh([[1e5, 0.124], [2e5, 0.26]])
    assert points[0] == (0.0, 0.0)
    assert points[1][1] == pytest.approx(MU0 * 1e5, rel=1e-12)
    assert [r.index for r in repairs] == [0]  # indices as given: (0, 0) was prepended


@pytest.mark.parametrize("seed", range(6))
def test_repair_meets_the_constraints_and_is_idempotent(seed):
    rng = np.random.default_rng(seed)
    h = np.concatenate([[0.0], np.geomspace(100, 3e5, 30)])
    clean = LIBRARY["steel_1010"].b_of_h(h)
    noisy = np.concatenate([[0.0], clean[1:] * (1 + 0.01 * rng.standard_normal(30))])
    points, repairs = repair_bh(np.column_stack([h, noisy]).tolist())
    assert repairs
    assert _constraints_hold(points)
    assert max(abs(r.shift) / r.b_given for r in repairs) <= REPAIR_MAX_SHIFT
    assert repair_bh(points) == (points, ())


def test_repair_is_the_least_squares_projection():
    """Against scipy: B - mu0 H written as cumulative non-negative increments, a bounded linear least squares."""
    rng = np.random.default_rng(7)
    h = np.array([0.0, 2e4, 4e4, 6e4, 8e4, 1e5, 1.2e5])
    b = np.array([0.0, 1.80, 1.86, 1.85, 1.93, 1.95, 1.96]) + 0.003 * rng.standard_normal(7) * [0, 1, 1, 1, 1, 1, 1]
    points, repairs = repair_bh(np.column_stack([h, b]).tolist())
    assert repairs
    mag = b[1:] - MU0 * h[1:]
    lower = np.tril(np.ones((6, 6)))  # M_k = sum of the first k increments, each >= 0 (and M_0 = 0)
    ref = lsq_linear(lower, mag, bounds=(0.0, np.inf), method="bvls", tol=1e-15)
    expected = lower @ ref.x + MU0 * h[1:]
    np.testing.assert_allclose(np.array(points)[1:, 1], expected, rtol=0, atol=1e-12)
    # and no feasible curve nearby is closer
    used = np.array(points)[:, 1]
    best = np.sum((used - b) ** 2)
    for _ in range(2000):
        trial = used + 1e-3 * rng.standard_normal(7) * [0, 1, 1, 1, 1, 1, 1]
        if _constraints_hold(np.column_stack([h, trial])):
            assert np.sum((trial - b) ** 2) >= best


# -- what is refused ---------------------------------------------------------------
@pytest.mark.parametrize(
    "points, start",
    [
        ([[0, 0], [1000, 1.5], [2000, 0.15], [3000, 1.6]], "bh[2]: B must increase"),  # a dropped digit
        ([[0, 0], [100, 0.0], [1000, 1.0]], "bh[1]: B must increase"),  # B = 0 away from the origin
        ([[100, 0.5], [1e6, 0.6]], "bh[1]: slope"),  # far below mu0
        ([[0, 0], [-10, 0.1], [100, 0.5]], "bh[1]: H and B must be non-negative"),
        ([[0, 0], [100, float("nan")]], "bh[1]: must be finite"),
        ([[0, 0], [100, float("inf")]], "bh[1]: must be finite"),
        ([[0, 0], [100, 0.5], [100, 0.6]], "bh[2]: H must increase"),
        ([[0, 0], [200, 0.5], [100, 0.4]], "bh[2]: H must increase"),
        ([[0, 0]], "bh: needs at least one point"),
        ([[0, 0.2], [100, 0.5]], "bh[0]: curve must start at (0, 0)"),
    ],
)
def test_what_cannot_be_repaired_is_refused(points, start):
    with pytest.raises(ValueError) as err:
        material_from_spec("bad", {"bh": points})
    assert str(err.value).startswith(start)


def test_a_gross_decrease_says_how_far_the_repair_would_go():
    with pytest.raises(ValueError, match=r"too far off to repair: .* would move bh\[\d\] by .* T .* at most 5 %"):
        repair_bh([[0, 0], [1000, 1.5], [2000, 1.2], [3000, 1.6]])


def test_strict_refuses_with_the_original_error():
    with pytest.raises(ValueError, match=r"^bh\[4\]: B must increase \(B = 1.75 after 1.76 T\)$"):
        material_from_spec("wiggly", {"bh": WIGGLY, "strict": True})
    with pytest.raises(ValueError, match="^strict: expected true or false"):
        material_from_spec("wiggly", {"bh": WIGGLY, "strict": "yes"})
    assert material_from_spec("fine", {"like": "steel_1018", "strict": True}).bh_repairs == ()


def test_like_inherits_the_repair_and_strict_refuses_it():
    base = {"wiggly": _repaired(WIGGLY)}
    child = material_from_spec("child", {"like": "wiggly", "conductivity": 1e6}, base=base)
    assert child.bh_points == base["wiggly"].bh_points and child.bh_repairs == base["wiggly"].bh_repairs
    with pytest.raises(ValueError, match="^strict: the B-H curve of wiggly was repaired"):
        material_from_spec("child", {"like": "wiggly", "strict": True}, base=base)


# -- through a config file -------------------------------------------------------------
def _config_with(tmp_path: Path, extra: str) -> tuple[Path, list[str]]:
    """The dual-coil config with its core made of the `wiggly` material defined in `extra`."""
    text = shipped.DUAL.read_text(encoding="utf-8").replace("core: en3a", "core: wiggly")
    text += "materials:\n  wiggly:\n" + extra + "    bh:\n" + "".join(f"      - [{h}, {b}]\n" for h, b in WIGGLY)
    path = tmp_path / "wiggly.yaml"
    path.write_text(text, encoding="utf-8")
    return path, text.splitlines()


def _line_of(lines: list[str], snippet: str) -> int:
    return next(i for i, line in enumerate(lines, start=1) if snippet in line)


def test_strict_config_refuses_with_file_and_line(tmp_path):
    path, lines = _config_with(tmp_path, "    strict: true\n")
    with pytest.raises(ConfigError) as err:
        load_design(path)
    assert err.value.where == f"{path}:{_line_of(lines, '[20000, 1.75]')}"
    assert err.value.key == "materials.wiggly.bh[4]"
    assert "B must increase" in str(err.value)


def test_config_warning_names_the_file_material_points_and_shifts(tmp_path):
    path, lines = _config_with(tmp_path, "")
    with pytest.warns(MrvalveWarning) as record:
        design = load_design(path)
    (message,) = [str(w.message) for w in record if issubclass(w.category, MrvalveWarning)]
    assert message.startswith(f"{path}:{_line_of(lines, '    bh:')}: materials.wiggly.bh: B-H curve repaired")
    repairs = design.materials["wiggly"].bh_repairs
    for r in repairs:
        assert f"bh[{r.index}] {r.shift:+.3g} T" in message
    assert re.search(r"bh\[3\] -0\.\d+ T, bh\[4\] \+0\.\d+ T", message)
    assert "strict: true" in message and "\n" not in message


# -- where the repaired points go -------------------------------------------------------
@pytest.fixture(scope="module")
def wiggly_design():
    raw = yaml.safe_load(shipped.DUAL.read_text(encoding="utf-8"))
    raw["materials"] = {"wiggly": {"bh": WIGGLY}}
    raw["geometry"]["materials"]["core"] = "wiggly"
    with pytest.warns(MrvalveWarning):
        return design_from_dict(raw)


def test_table_metadata_records_the_repair_only_when_there_was_one(wiggly_design, dual_design, tmp_path):
    axes = (np.array([0.3]), np.array([0.0]))

    def solve(currents, previous):
        return solve_design(wiggly_design, dict(zip(("small", "large"), currents, strict=True)))

    table = build_table(wiggly_design, solve, axes=axes)
    back = load_table(save_table(table, tmp_path / "t")).meta["bh_repairs"]
    assert list(back) == ["wiggly"]
    assert back["wiggly"] == [r.as_dict() for r in wiggly_design.materials["wiggly"].bh_repairs]
    assert {row["index"] for row in back["wiggly"]} == {3, 4, 6, 7}
    plain = build_table(dual_design, lambda c, p: solve_design(dual_design, {"small": 0.3, "large": 0.0}), axes=axes)
    assert "bh_repairs" not in plain.meta


def test_femm_model_gets_the_repaired_points(wiggly_design):
    problem = build_problem(wiggly_design.geometry, wiggly_design.materials, (0.3, 0.0))
    (femm,) = [m for m in problem.materials if m.name == "wiggly"]
    used = wiggly_design.materials["wiggly"].bh_points
    assert femm.bh == tuple((b, h) for h, b in used[1:])
    assert (1.75, 20000.0) not in femm.bh  # the given point that was moved


# -- physics: a noisy digitised copy of a shipped steel -------------------------------------
def _noisy_copy(steel: Material) -> tuple[np.ndarray, np.ndarray]:
    """40 log-spaced samples of the steel's curve up to its last point, B with NOISE relative Gaussian noise."""
    h = np.concatenate([[0.0], np.geomspace(100.0, steel.bh_points[-1][0], 40)])
    rng = np.random.default_rng(SEED)
    b = steel.b_of_h(h) * (1 + NOISE * rng.standard_normal(h.size))
    b[0] = 0.0
    return h, b


def test_repaired_noisy_steel_moves_the_gap_field_less_than_the_noise():
    raw = yaml.safe_load(shipped.DUAL.read_text(encoding="utf-8"))  # core, poles and housing of en3a
    h, b = _noisy_copy(LIBRARY["en3a"])
    slope = np.diff(b) / np.diff(h)
    assert np.any(slope <= 0) and np.any((slope > 0) & (slope < MU0))  # wiggles and sub-mu0 slopes
    assert np.all(b[1:][slope < MU0] > 1.95)  # both near saturation
    noisy = copy.deepcopy(raw)
    noisy["materials"] = {"en3a_noisy": {"kind": "steel", "bh": np.column_stack([h, b]).tolist()}}
    noisy["geometry"]["materials"].update(core="en3a_noisy", poles="en3a_noisy", housing="en3a_noisy")
    with pytest.warns(MrvalveWarning, match="materials.en3a_noisy.bh: B-H curve repaired"):
        repaired = design_from_dict(noisy)
    assert repaired.materials["en3a_noisy"].bh_repairs
    clean = design_from_dict(raw)
    for currents in ({"small": 0.3, "large": 0.0}, {}):  # below saturation; the operating point (12 V each)
        h_clean = solve_design(clean, currents).probe("gap").mean_h
        h_noisy = solve_design(repaired, currents).probe("gap").mean_h
        assert abs(h_noisy / h_clean - 1) < NOISE
