"""The FEMM backend without FEMM: the generated Lua runs in a real Lua interpreter against a
recording fake of FEMM's mi_/mo_ functions (tests/femm_fake.py); the recorded model is checked
against the shapely geometry, the results it writes go through the runner's own reader, and the
runner's timeout, kill and sentinel checks are exercised with a fake FEMM executable. One test
runs real FEMM where `find_femm` finds it and is skipped, saying why, elsewhere."""

from __future__ import annotations

import math
import os
import re
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
import shipped
from femm_fake import AnalyticField, run_script
from shapely.geometry import LineString

from mrvalve.base.errors import MrvalveError
from mrvalve.design.model import with_currents
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import point_solver, solve_design
from mrvalve.magnetics import femm
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.fe import prepare_fe
from mrvalve.magnetics.fields import b_at, locate
from mrvalve.materials.library import MU0
from mrvalve.materials.wires import copper_resistivity

ROOT = shipped.ROOT
TESTS = shipped.ROOT / "tests"  # where femm_fake.py lives, for the fake executables
posix_only = pytest.mark.skipif(os.name == "nt", reason="the fake executables are POSIX scripts")

# An explicit valve that exercises the arrangement: a core with a chamfered (45°) groove, a coil
# split in two by a later spacer, a housing with two winding holes wound in opposite senses, air
# left in the groove, and a gap probe.
EXPLICIT = {
    "name": "explicit",
    "geometry": {
        "regions": [
            {"name": "core", "material": "steel_1018",
             "polygon": [[0, -20], [10, -20], [10, -5], [8, -3], [8, 3], [10, 5], [10, 20], [0, 20]]},
            {"name": "gap", "material": "mrf_132dg", "rect": [10, 11, -20, 20]},
            {"name": "housing", "material": "steel_1018", "rect": [11, 16, -20, 20]},
            {"name": "coil_a", "material": "copper", "rect": [8.5, 9.9, -2.5, 2.5]},
            {"name": "divider", "material": "aluminium", "rect": [8.5, 9.9, -0.3, 0.3]},
            {"name": "coil_b1", "material": "copper", "rect": [12, 13, 8, 12]},
            {"name": "coil_b2", "material": "copper", "rect": [12, 13, -12, -8]},
        ],
        "background": "air",
        "box": [60, -60, 60],
    },
    "coils": [
        # 89 turns fit the 6.2 mm² the divider leaves of coil_a (101 needed 6.9 mm²: issue 12 §1.1)
        {"name": "a", "windings": [{"region": "coil_a", "turns": 89}], "wire": {"diameter_mm": 0.2},
         "current": 0.5},
        {"name": "b", "windings": [{"region": "coil_b1", "turns": 40},
                                   {"region": "coil_b2", "turns": 40, "polarity": -1}],
         "wire": {"diameter_mm": 0.2}, "current": 0.0, "temperature_C": 60},
    ],
    "probes": [{"name": "gap", "r": 10.5, "z": [-18, 18]}],
    "solver": {"h_max": 1.0, "h_far": 6},
}


@pytest.fixture(scope="module")
def dual(dual_design):
    return dual_design


@pytest.fixture(scope="module")
def explicit():
    return design_from_dict(EXPLICIT)


def _render(design, tmp_path, currents=None, **option_kw):
    currents = with_currents(design, {}) if currents is None else currents
    results = (tmp_path / "results.txt").as_posix()
    options = femm.FemmOptions(**option_kw)
    script = femm.render_lua(design.geometry, design.materials, currents, results, grid=design.settings.grid,
                             options=options)
    return script, results


def _solve(design, overrides=None, **kw):
    """`solve_femm` at the design's operating currents with per-coil `overrides` (A)."""
    currents = with_currents(design, overrides or {})
    return femm.solve_femm(design.geometry, design.materials, currents, grid=design.settings.grid, **kw)


def _run(design, tmp_path, field=None, currents=None, **option_kw):
    """Render, run in the fake, and return (fake, results text)."""
    script, results = _render(design, tmp_path, currents, **option_kw)
    fake = run_script(script, field or AnalyticField())
    return fake, Path(results).read_text()


# -- the Lua 4.0 subset ---------------------------------------------------------------------------
# From FEMM_LUA.md §8 (FEMM embeds Lua 4.0): no # (getn instead), no pairs/ipairs (4.0 iterates
# with `for k, v in t do`, which Lua 5 rejects, so the script uses numeric loops only), no
# `local function` and no nested function reading an enclosing local (4.0 needs %upvalue), no
# true/false, no string methods with ':' and no io./string./table. library tables, `--` comments
# only. Lua 5 additions (goto, //, bitwise operators, varargs, hex literals) do not exist in 4.0;
# `%` is an upvalue marker in 4.0 and modulo in 5. mo_getb/mo_geth are pyfemm wrappers, not Lua,
# and exitpre/exitpost do not exist in 4.2; uo, pi and mi_makeABC come from an init.lua that a
# bare femmcli lacks; I is FEMM's imaginary unit.
LUA40_RULES = [
    (r"#", "the # length operator"),
    (r"\blocal\s+function\b", "local function"),
    (r"\bgoto\b|::", "goto or a label"),
    (r"//", "integer division"),
    (r"\.\.=", "..="),
    (r":", "a method call with ':'"),
    (r"\bfor\b[^\n]*\bin\b", "a generic for loop"),
    (r"\b(pairs|ipairs|select|unpack|require|load|loadstring|pcall|xpcall|setmetatable|getmetatable|"
     r"rawget|rawset|rawequal)\b", "a Lua 5 base function"),
    (r"\b(true|false)\b", "true/false"),
    (r"\b(io|string|table|math|os|coroutine|debug|package|utf8)\s*\.", "a Lua 5 library table"),
    (r"%", "% (upvalue in Lua 4.0, modulo in Lua 5)"),
    (r"\.\.\.", "varargs"),
    (r"~(?!=)|&|\||<<|>>", "a bitwise operator"),
    (r"\b0[xX]", "a hex literal"),
    (r"\b(mo_getb|mo_geth|mo_getmu|mi_setcurrent|opendocument|exitpre|exitpost)\b",
     "a pyfemm-only or missing FEMM function"),
    (r"\b(uo|pi|mi_makeABC|mi_drawline|mi_drawrectangle|mi_drawarc|mi_getmaterial)\b",
     "an init.lua/matlib name a bare femmcli lacks"),
    (r"\bI\b", "I (FEMM's imaginary unit)"),
]


def _code_only(script: str) -> tuple[str, list[str]]:
    """The script with comments removed and string contents blanked, and dialect problems met."""
    out, problems, i, n = [], [], 0, len(script)
    while i < n:
        ch = script[i]
        if script.startswith("--", i):
            if re.match(r"--\[=*\[", script[i:]):
                problems.append("a --[[ block comment")
            i = script.find("\n", i)
            i = n if i < 0 else i
        elif ch in "\"'":
            j = i + 1
            while j < n and script[j] != ch:
                if script[j] == "\n":
                    problems.append("an unterminated string")
                    break
                j += 2 if script[j] == "\\" else 1
            out.append('""')
            i = j + 1
        elif re.match(r"\[=*\[", script[i:]):
            problems.append("a [[long string]]")
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out), problems


def lua40_violations(script: str) -> list[str]:
    """Constructs outside the Lua 4.0 subset that FEMM and the harness share, with line numbers."""
    code, problems = _code_only(script)
    for number, line in enumerate(code.splitlines(), start=1):
        for pattern, what in LUA40_RULES:
            if re.search(pattern, line):
                problems.append(f"line {number}: {what}: {line.strip()[:60]}")
    stack = []
    for word in re.findall(r"\b(function|if|do|repeat|end|until)\b", code):
        if word == "function" and "function" in stack:
            problems.append("a function nested inside a function")
        if word in ("end", "until"):
            if stack:
                stack.pop()
        else:
            stack.append(word)
    return problems


def test_the_generated_script_stays_in_lua_4_0(dual, explicit, tmp_path):
    for design in (dual, explicit):
        script, _ = _render(design, tmp_path)
        assert lua40_violations(script) == []
    assert lua40_violations(femm.driver_text()) == []


@pytest.mark.parametrize("snippet", [
    "n = #t", "local function f() end", "for k, v in pairs(t) do end", "for k, v in t do end",
    "x = a // b", "s = s:upper()", "x = true", "h = io.open(f)", "x = a % b", "goto done",
    "--[[ block ]]", "function f() function g() end end", "b = mo_getb(1, 2)", "x = 2 * pi",
    "I = 3", "f(...)", "x = string.format('%g', 1)",
])
def test_the_dialect_check_catches_lua_5_constructs(snippet):
    assert lua40_violations(snippet)


def test_the_dialect_check_allows_lua_4_0_idioms():
    ok = 'function f(a)\n  local t = {1, 2}\n  for k = 1, getn(t) do\n    write(h, format("%.3e # :", a))\n  end\nend\n'
    assert lua40_violations(ok) == []


# -- the recorded model against the geometry ------------------------------------------------------
def _faces(fake):
    faces = list(shapely.get_parts(shapely.polygonize(fake.linework())))
    labels_in = []
    for face in faces:
        inside = [k for k, lb in enumerate(fake.labels) if face.contains(shapely.Point(lb.r, lb.z))]
        labels_in.append(inside)
    return faces, labels_in


def _check_arrangement(fake):
    """No duplicate nodes, every segment between two nodes, no crossing, overlap or stray node on an edge."""
    nodes = np.array(fake.nodes)
    assert np.all(nodes[:, 0] >= 0.0)
    assert len({(round(r, 9), round(z, 9)) for r, z in fake.nodes}) == len(nodes)
    edges = [LineString([fake.nodes[e.a], fake.nodes[e.b]]) for e in fake.edges]
    tree = shapely.STRtree(edges)
    for predicate in ("crosses", "overlaps", "contains", "within"):
        left, right = tree.query(edges, predicate=predicate)
        assert not np.any(left != right), predicate
    node, edge = tree.query(shapely.points(nodes), predicate="dwithin", distance=1e-6)
    incident = np.array([node[k] in (fake.edges[e].a, fake.edges[e].b) for k, e in enumerate(edge)])
    assert incident.all()


@pytest.mark.parametrize("boundary", ["open", "box"])
@pytest.mark.parametrize("which", ["dual", "explicit"])
def test_recorded_model_matches_the_geometry(which, boundary, request, tmp_path):
    design = request.getfixturevalue(which)
    geo = design.geometry
    fake, _ = _run(design, tmp_path, boundary=boundary)
    assert fake.probdef == (0, "millimeters", "axi", 1e-8, 0, 30, 0)
    _check_arrangement(fake)

    # one label per face, with the region (group) whose visible area the face is
    faces, labels_in = _faces(fake)
    assert [len(x) for x in labels_in] == [1] * len(faces)
    assert len(fake.labels) == len(faces)
    area_by_group: dict[int, float] = {}
    for face, (k,) in zip(faces, labels_in, strict=True):
        group = fake.labels[k].props[5]
        area_by_group[group] = area_by_group.get(group, 0.0) + face.area
    for k, (reg, visible) in enumerate(geo.effective_polygons()):
        snap = visible.length * 1e3 * 1e-6  # coordinates are snapped to 1e-6 mm
        assert area_by_group.get(k + 1, 0.0) == pytest.approx(visible.area * 1e6, abs=snap), reg.name
    covered = sum(v.area for _, v in geo.effective_polygons()) * 1e6
    if boundary == "box":
        r_max, z_min, z_max = (v * 1e3 for v in geo.box)
        assert area_by_group[0] == pytest.approx(r_max * (z_max - z_min) - covered, rel=1e-6)
    else:
        (arc,) = fake.arcs
        radius = abs(fake.nodes[arc.b][1] - fake.nodes[arc.a][1]) / 2
        r_max, z_min, z_max = (v * 1e3 for v in geo.box)
        assert radius > math.hypot(r_max, (z_max - z_min) / 2)  # the built-in solver's box fits inside
        assert area_by_group[0] == pytest.approx(math.pi * radius**2 / 2 - covered, rel=1e-4)

    # each label's material, circuit and signed turns
    windings = {w.region: (c, w) for c in geo.coils for w in c.windings}
    turns: dict[tuple[str, str], int] = {}
    for lb in fake.labels:
        material, automesh, meshsize, circuit, magdir, group, n = lb.props
        assert automesh == 0 and meshsize > 0 and magdir == 0
        region = geo.regions[group - 1] if group else None
        expected = geo.background if region is None else region.material
        assert geo.material_at(np.array([lb.r * 1e-3]), np.array([lb.z * 1e-3]))[0] == expected
        if region is not None and region.name in windings:
            coil, w = windings[region.name]
            assert (material, circuit) == (f"mrvalve_wire_{coil.name}", coil.name)
            turns[(coil.name, region.name)] = turns.get((coil.name, region.name), 0) + n
        else:
            assert (material, circuit, n) == (expected, "<None>", 1)
    assert turns == {(c.name, w.region): w.polarity * w.turns for c in geo.coils for w in c.windings}

    # materials with their B-H points, wires, circuits
    for name in {geo.background, *(r.material for r in geo.regions)}:
        mat, rec = design.materials[name], fake.materials[name]
        assert rec["cduct"] == pytest.approx(mat.conductivity / 1e6)
        if mat.is_linear:
            assert (rec["mu_x"], rec["mu_y"], rec["bh"]) == (mat.mu_r, mat.mu_r, [])
        else:
            assert rec["bh"] == [(b, h) for h, b in mat.bh_points[1:]]
    for coil in geo.coils:
        wire = fake.materials[f"mrvalve_wire_{coil.name}"]
        assert (wire["lamtype"], wire["nstrands"]) == (3, 1)
        assert wire["wired"] == pytest.approx(coil.wire.bare_diameter * 1e3)
        assert wire["cduct"] == pytest.approx(1e-6 / copper_resistivity(coil.temperature_c))
    assert list(fake.circuits) == [c.name for c in geo.coils]
    assert all(c["type"] == 1 for c in fake.circuits.values())
    base = fake.analyses[0]
    assert base == dict(zip(fake.circuits, with_currents(design, {}), strict=True))

    # the outer boundary
    if boundary == "open":
        assert (arc.angle, fake.nodes[arc.a][0], fake.nodes[arc.b][0]) == (180, 0, 0)
        fmt, c0 = fake.boundprops[arc.bc][8], fake.boundprops[arc.bc][6]
        assert fmt == 2 and c0 == pytest.approx(2 / (MU0 * radius * 1e-3))
        assert all(e.bc is None for e in fake.edges)
    else:
        assert not fake.arcs
        r_max, z_min, z_max = (v * 1e3 for v in geo.box)
        for e in fake.edges:
            (r1, z1), (r2, z2) = fake.nodes[e.a], fake.nodes[e.b]
            near = [abs(v - w) < 1e-6 for v, w in ((r1, r_max), (r2, r_max), (z1, z_min), (z2, z_min),
                                                     (z1, z_max), (z2, z_max))]
            outer = (near[0] and near[1]) or (near[2] and near[3]) or (near[4] and near[5])
            assert (e.bc is not None) == outer
        assert fake.boundprops["mrvalve_outer"][8] == 0

    # solved at the currents, then each coil stepped up and down; saved first; FEMM closed at the end
    assert len(fake.analyses) == 1 + 2 * len(geo.coils)
    assert fake.saved == (tmp_path / "valve.fem").as_posix()
    assert fake.quit_called


def test_mesh_is_fine_in_the_gap(dual, tmp_path):
    fake, _ = _run(dual, tmp_path)
    sizes = {lb.props[0]: lb.props[2] for lb in fake.labels}
    assert sizes["mrhccs4_b"] <= 0.51 / 6 + 1e-9
    assert sizes["en3a"] == pytest.approx(dual.settings.grid.h_max * 1e3)


def test_probe_samples_cover_the_probe_and_split_at_active_segments(dual, tmp_path):
    _, text = _run(dual, tmp_path)
    sol = femm.parse_results(text, dual.geometry, dual.materials)
    (probe,) = dual.geometry.probes
    got = sol.probe("gap")
    assert np.allclose(got.r, probe.r0)
    assert got.weight.sum() == pytest.approx(probe.length)
    assert got.z.min() > probe.z0 and got.z.max() < probe.z1
    edges = np.concatenate([[probe.z0], got.z[:-1] + got.weight[:-1] / 2, [probe.z1]])
    for z0, z1 in probe.active:
        assert np.min(np.abs(edges - z0)) < 1e-9 and np.min(np.abs(edges - z1)) < 1e-9
    assert len(got.segments) == len(probe.active)
    assert got.weight.max() <= femm.FemmOptions().probe_step * (1 + 1e-9)


# -- results round trip ---------------------------------------------------------------------------
def test_results_round_trip_through_the_runners_reader(explicit, tmp_path):
    m = np.array([[0.2, 0.03], [0.03, 0.05]])
    field = AnalyticField(m=m, k=0.01)
    fake, text = _run(explicit, tmp_path, field=field)
    sol = femm.parse_results(text, explicit.geometry, explicit.materials, wall_time=1.5)
    amps = np.array(with_currents(explicit, {}))
    field.solve(dict(zip(fake.circuits, amps, strict=True)))

    assert sol.coil_names == ("a", "b")
    assert np.array_equal(sol.currents, amps)
    assert np.allclose(sol.flux_linkage, m @ amps + 0.01 * amps**3, rtol=1e-12)
    # the central difference of λ = M·I + k·I³ is M + diag(3k·I² + k·δ²)
    steps = np.array([0.01 * 0.5, 0.01 * 0.5])
    assert np.allclose(sol.inductance_incremental, m + np.diag(0.03 * amps**2 + 0.01 * steps**2), rtol=1e-9)
    w = 0.5 * float((m @ amps + 0.01 * amps**3) @ amps)
    assert (sol.energy, sol.coenergy) == (pytest.approx(w, rel=1e-12), pytest.approx(w, rel=1e-12))

    probe = sol.probe("gap")
    expected = [field.point(r * 1e3, z * 1e3) for r, z in zip(probe.r, probe.z, strict=True)]
    h = np.array([math.hypot(hr, hz) for _, _, hr, hz in expected])
    assert np.allclose(probe.h, h, rtol=1e-12)
    assert np.allclose(probe.bz, [bz for _, bz, _, _ in expected], rtol=1e-12)
    assert probe.mean_h == pytest.approx(np.sum(probe.weight * h) / np.sum(probe.weight), rel=1e-12)
    # the field's |H| grows with z², so its exact line average over the probe is known
    s, r = float(amps.sum()), 10.5
    bz, z0, z1 = s * (0.2 + 1e-4 * r * r), -18.0, 18.0
    zs = np.linspace(z0, z1, 200001)
    exact = np.trapezoid(np.hypot(s * 1e-3 * r * zs, bz), zs) / (z1 - z0) / MU0
    assert probe.mean_h == pytest.approx(exact, rel=1e-6)

    steel = {p.region for p in sol.saturation}
    assert steel == {"core", "housing"}
    core = next(p for p in sol.saturation if p.region == "core")
    b_core = [math.hypot(*field.b(r, z)) for r, z in _part_points(text, "s1")]
    assert core.b_peak == pytest.approx(max(b_core), rel=1e-12)

    info = sol.solver
    assert (info.backend, info.grid_shape, info.unknowns, info.iterations) == ("femm", (0, 0), 4321, 5)
    assert info.converged and info.wall_time == 1.5 and sol.field is None


def _part_points(text, tag):
    rows = [ln.split() for ln in text.splitlines() if ln.startswith(f"PART {tag} ")]
    return [(float(r[2]), float(r[3])) for r in rows]


class FdField:
    """The fake FEMM answering from the built-in solver's solution of the same design."""

    def __init__(self, design):
        self.design = design
        self.model = prepare(design.geometry, design.materials, design.settings)
        self.names = [c.name for c in design.geometry.coils]
        nz, nr = self.model.grid.shape
        self.mat_cells = self.model.cells.index.reshape(nz - 1, nr - 1)

    def solve(self, currents):
        self.sol = self.model.solve([currents[n] for n in self.names])
        self.psi = self.sol.field.psi
        return self

    def b(self, r, z):
        br, bz = b_at(self.model.grid, self.psi, np.array([r * 1e-3]), np.array([z * 1e-3]))
        return float(br[0]), float(bz[0])

    def point(self, r, z):
        br, bz = self.b(r, z)
        g = self.model.grid
        mat = self.model.cells.materials[self.mat_cells[locate(g.z, z * 1e-3), locate(g.r, r * 1e-3)]]
        b = math.hypot(br, bz)
        scale = float(mat.h_of_b(np.array([b]))[0]) / b if b > 0 else 1 / MU0
        return br, bz, br * scale, bz * scale

    def circuit(self, name):
        k = self.names.index(name)
        amps = self.sol.currents[k]
        return float(amps), float(amps * self.design.geometry.coils[k].resistance), float(self.sol.flux_linkage[k])

    def energy(self):
        return self.sol.energy, self.sol.coenergy


def test_femm_results_reproduce_the_built_in_solution_they_were_fed(dual, tmp_path):
    """Fed the built-in solver's field, the FEMM path returns that solution: same λ and energy, the
    exact incremental inductance within the central difference's error, and probe means and steel
    percentiles within the difference between FEMM's samples and the grid's cells."""
    currents = with_currents(dual, {})
    fd = prepare(dual.geometry, dual.materials, dual.settings).solve(currents)
    _, text = _run(dual, tmp_path, field=FdField(dual), boundary="box")
    sol = femm.parse_results(text, dual.geometry, dual.materials)
    assert np.allclose(sol.flux_linkage, fd.flux_linkage, rtol=1e-12)
    assert sol.energy == pytest.approx(fd.energy, rel=1e-12)
    assert np.allclose(sol.inductance_incremental, fd.inductance_incremental, rtol=1e-4)
    assert sol.probe("gap").mean_h == pytest.approx(fd.probe("gap").mean_h, rel=0.01)
    for got, ref in zip(sol.probe("gap").segments, fd.probe("gap").segments, strict=True):
        assert (got.z0, got.z1) == (ref.z0, ref.z1)
        assert got.mean_h == pytest.approx(ref.mean_h, rel=0.01)
    assert [p.region for p in sol.saturation] == [p.region for p in fd.saturation]
    for got, ref in zip(sol.saturation, fd.saturation, strict=True):
        assert got.b_p95 == pytest.approx(ref.b_p95, rel=0.03), got.region
        assert got.b_mean == pytest.approx(ref.b_mean, rel=0.03), got.region
        assert got.state == ref.state


def test_rendering_is_deterministic(dual, tmp_path):
    a, _ = _render(dual, tmp_path)
    b, _ = _render(load_design(ROOT / "configs" / "dual_coil_051.yaml"), tmp_path)
    assert a == b


# -- the reader refuses what it cannot trust ------------------------------------------------------
def test_reader_detects_a_truncated_file(dual, tmp_path):
    _, text = _run(dual, tmp_path)
    cut = text[: text.rindex("END mrvalve")]
    with pytest.raises(MrvalveError, match="without its 'END mrvalve' line"):
        femm.parse_results(cut, dual.geometry, dual.materials)
    with pytest.raises(MrvalveError, match="without its 'END mrvalve' line"):
        femm.parse_results(text[: len(text) // 2], dual.geometry, dual.materials)


def test_reader_rejects_foreign_malformed_and_holed_results(dual, explicit, tmp_path):
    _, text = _run(dual, tmp_path)
    with pytest.raises(MrvalveError, match="do not belong to this valve"):
        femm.parse_results(text, explicit.geometry, explicit.materials)
    with pytest.raises(MrvalveError, match="does not start with the mrvalve header"):
        femm.parse_results("hello\nEND mrvalve\n", dual.geometry, dual.materials)
    bad = text.replace("ENERGY", "ENERGY 1", 1)
    with pytest.raises(MrvalveError, match=r"line \d+ of the FEMM results file is malformed"):
        femm.parse_results(bad, dual.geometry, dual.materials)
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("PROBE p1 "))
    fields = lines[k].split()
    lines[k] = " ".join(fields[:5] + ["nan"] * 4)
    with pytest.raises(MrvalveError, match="outside its mesh"):
        femm.parse_results("\n".join(lines), dual.geometry, dual.materials)


def test_points_outside_the_mesh_come_back_as_nan(dual, tmp_path):
    """mo_getpointvalues returns nothing outside the mesh; the script writes nan, not an error."""
    script, results = _render(dual, tmp_path)
    start = script.index("MRV_PROBES")
    first = re.compile(r"\{(-?[\d.e+-]+), (-?[\d.e+-]+), (-?[\d.e+-]+)\}").search(script, start)
    far = script[: first.start()] + f"{{1e4, {first[2]}, {first[3]}}}" + script[first.end():]
    run_script(far, AnalyticField())
    row = next(ln for ln in Path(results).read_text().splitlines() if ln.startswith("PROBE p1 "))
    assert row.split()[-4:] == ["nan"] * 4


# -- input mistakes ----------------------------------------------------------------------------------
def test_render_refuses_wrong_currents_and_options(dual, tmp_path):
    with pytest.raises(MrvalveError, match="1 currents given for 2 coils"):
        femm.render_lua(dual.geometry, dual.materials, [1.0], "r.txt")
    with pytest.raises(MrvalveError, match="finite"):
        femm.render_lua(dual.geometry, dual.materials, [1.0, math.nan], "r.txt")
    with pytest.raises(MrvalveError, match="boundary must be 'open' or 'box'"):
        femm.FemmOptions(boundary="kelvin")
    with pytest.raises(MrvalveError, match="is not among the materials given"):
        femm.render_lua(dual.geometry, {}, [1.0, 1.0], "r.txt")


def test_features_below_femms_node_tolerance_are_refused():
    cfg = {**EXPLICIT, "geometry": {**EXPLICIT["geometry"], "regions": [
        {"name": "core", "material": "steel_1018", "rect": [0, 10, -20, 20]},
        {"name": "sliver", "material": "steel_1018", "rect": [10.00001, 11, -20, 20]},
    ]}, "coils": [], "probes": [{"name": "p", "r": 10.5, "z": [-18, 18]}]}
    design = design_from_dict(cfg)
    with pytest.raises(MrvalveError, match="closer than FEMM's node tolerance"):
        femm.render_lua(design.geometry, design.materials, [], "r.txt", grid=design.settings.grid)


# -- finding FEMM ----------------------------------------------------------------------------------
def _executable(path: Path, body: str) -> Path:
    path.write_text(f"#!{sys.executable}\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return path


def test_no_femm_found_says_what_was_looked_for(monkeypatch, tmp_path):
    monkeypatch.setattr(femm.run, "_pyfemm_importable", lambda: False)
    with pytest.raises(MrvalveError) as info:
        femm.find_femm({"PATH": str(tmp_path)})
    message = str(info.value)
    for needle in ("MRVALVE_FEMM", "pyfemm", "femmcli", "PATH", "wine"):
        assert needle in message


@posix_only
def test_finder_takes_the_environment_variable_then_femmcli(monkeypatch, tmp_path):
    monkeypatch.setattr(femm.run, "_pyfemm_importable", lambda: False)
    with pytest.raises(MrvalveError, match="is not a file"):
        femm.find_femm({"MRVALVE_FEMM": str(tmp_path / "nowhere" / "femm.exe")})
    exe = tmp_path / "femm.exe"
    exe.write_text("")
    with pytest.raises(MrvalveError, match="wine is not on PATH"):
        femm.find_femm({"MRVALVE_FEMM": str(exe), "PATH": str(tmp_path / "empty")})
    _executable(tmp_path / "wine", "")
    found = femm.find_femm({"MRVALVE_FEMM": str(exe), "PATH": str(tmp_path)})
    assert found.kind == "femm-wine"
    cmd = found.command(tmp_path / "valve.lua")
    assert cmd[:2] == ["wine", str(exe)] and cmd[2] == f"-lua-script=Z:{(tmp_path / 'valve.lua').as_posix()}"
    cli = _executable(tmp_path / "femmcli", "")
    found = femm.find_femm({"PATH": str(tmp_path)})
    assert (found.kind, found.executable) == ("femmcli", str(cli))
    assert found.command(tmp_path / "valve.lua") == [str(cli), f"--lua-script={(tmp_path / 'valve.lua').as_posix()}"]


def test_pyfemm_runs_the_script_through_dofile(monkeypatch, tmp_path):
    monkeypatch.setattr(femm.run, "_pyfemm_importable", lambda: True)
    found = femm.find_femm({"PATH": str(tmp_path)})
    cmd = found.command(tmp_path / "valve.lua")
    assert found.kind == "pyfemm" and cmd[:2] == [sys.executable, "-c"]
    assert "dofile" in cmd[2] and "openfemm" in cmd[2] and "closefemm" in cmd[2]
    wine = "Z:" if os.name != "nt" else ""
    assert cmd[3] == wine + (tmp_path / "valve.lua").resolve().as_posix()


# -- the runner with a fake FEMM executable ----------------------------------------------------------
FAKE_FEMM = """
import os, subprocess, sys, time
script = next(a.split("=", 1)[1] for a in sys.argv[1:] if a.lower().startswith(("-lua-script=", "--lua-script=")))
mode = os.environ.get("FAKE_FEMM_MODE", "ok")
if mode == "hang":  # as FEMM behind a modal dialog, with a child of its own (like wine's)
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    with open(os.environ["FAKE_FEMM_PIDS"], "w") as f:
        f.write(f"{os.getpid()} {child.pid}")
    time.sleep(600)
if mode == "crash":
    print("femmcli: valve.lua:12: attempt to call a nil value", file=sys.stderr)
    sys.exit(1)
sys.path.insert(0, os.environ["FAKE_FEMM_TESTS"])
from femm_fake import AnalyticField, run_script
fake = run_script(open(script).read(), AnalyticField())
if mode == "truncate":
    path = os.path.join(os.path.dirname(script), "results.txt")
    text = open(path).read()
    open(path, "w").write(text[: text.rindex("SOLVE")])
"""


@pytest.fixture
def fake_femm(tmp_path, monkeypatch):
    if os.name == "nt":
        pytest.skip("the fake FEMM executable is a POSIX script")
    exe = _executable(tmp_path / "fake_femm", FAKE_FEMM)
    monkeypatch.setenv("MRVALVE_FEMM", str(exe))
    monkeypatch.setenv("FAKE_FEMM_TESTS", str(TESTS))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(femm.run.tempfile, "tempdir", None)
    return exe


def _workdirs(tmp_path):
    return sorted(tmp_path.glob("mrvalve-femm-*"))


def test_solve_femm_through_a_fake_femm_executable(dual, fake_femm, tmp_path):
    found = femm.find_femm()
    assert (found.kind, found.executable) == ("femm", str(fake_femm))
    sol = _solve(dual, timeout_s=120)
    assert sol.solver.backend == "femm" and sol.solver.wall_time > 0
    assert sol.coil_names == ("small", "large")
    assert np.allclose(sol.currents, with_currents(dual, {}))
    assert sol.probe("gap").mean_h > 0 and len(sol.saturation) == 4
    assert _workdirs(tmp_path) == []  # the run's folder is removed after a good run
    overrides = _solve(dual, {"small": 0.0}, timeout_s=120)
    assert overrides.currents[0] == 0.0


def test_solve_design_resolves_the_currents_for_the_femm_backend(dual, fake_femm, tmp_path):
    """`solve_design` and `point_solver` hand FEMM the design's currents, with overrides."""
    sol = solve_design(dual, {"small": 0.0}, backend="femm")
    assert sol.solver.backend == "femm"
    assert np.allclose(sol.currents, with_currents(dual, {"small": 0.0}), rtol=1e-9, atol=0)
    point = point_solver(dual, "femm")([0.25, -0.5], None)
    assert np.allclose(point.currents, [0.25, -0.5], rtol=1e-9, atol=0)
    assert _workdirs(tmp_path) == []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to see the killed processes")
def test_runner_kills_a_hanging_femm_and_its_children(dual, fake_femm, tmp_path, monkeypatch):
    pids = tmp_path / "pids"
    monkeypatch.setenv("FAKE_FEMM_MODE", "hang")
    monkeypatch.setenv("FAKE_FEMM_PIDS", str(pids))
    t0 = time.perf_counter()
    with pytest.raises(MrvalveError, match=r"did not finish within 3 s and was killed") as info:
        _solve(dual, timeout_s=3)
    assert time.perf_counter() - t0 < 30
    (workdir,) = _workdirs(tmp_path)
    assert str(workdir) in str(info.value) and (workdir / "valve.lua").is_file()
    parent, child = (int(p) for p in pids.read_text().split())
    deadline = time.time() + 10
    while (_alive(parent) or _alive(child)) and time.time() < deadline:
        time.sleep(0.1)
    assert not _alive(parent) and not _alive(child)


def test_runner_detects_results_without_the_sentinel(dual, fake_femm, tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_FEMM_MODE", "truncate")
    with pytest.raises(MrvalveError, match="without its 'END mrvalve' line") as info:
        _solve(dual, timeout_s=120)
    (workdir,) = _workdirs(tmp_path)
    assert str(workdir) in str(info.value)


def test_runner_reports_a_femm_that_wrote_nothing(dual, fake_femm, monkeypatch):
    monkeypatch.setenv("FAKE_FEMM_MODE", "crash")
    with pytest.raises(MrvalveError, match=r"exited with code 1 without writing its results: .*nil value"):
        _solve(dual, timeout_s=120)


# -- real FEMM, where there is one -----------------------------------------------------------------
@pytest.mark.slow
def test_real_femm_agrees_with_the_built_in_solver(dual):
    """Only where FEMM is installed (xfemm's femmcli here): FEMM's engine and the fe backend within 0.3 % on
    the gap mean, each active segment's mean and λ (FEMM's ±1 % difference quotient for L_d: 1 %)."""
    try:
        install = femm.find_femm()
    except MrvalveError as exc:
        pytest.skip(str(exc))
    if "FAKE_FEMM_TESTS" in os.environ:
        pytest.skip("MRVALVE_FEMM points at the test suite's fake FEMM")
    currents = with_currents(dual, {})
    got = femm.solve_femm(dual.geometry, dual.materials, currents, grid=dual.settings.grid, timeout_s=900,
                          install=install, options=femm.FemmOptions(boundary="box"))
    ref = prepare_fe(dual.geometry, dual.materials, dual.settings).solve(currents)
    assert got.probe("gap").mean_h == pytest.approx(ref.probe("gap").mean_h, rel=3e-3)
    for mine, theirs in zip(ref.probe("gap").segments, got.probe("gap").segments, strict=True):
        assert theirs.mean_h == pytest.approx(mine.mean_h, rel=3e-3)
    assert np.allclose(got.flux_linkage, ref.flux_linkage, rtol=3e-3)
    assert np.allclose(np.diag(got.inductance_incremental), np.diag(ref.inductance_incremental), rtol=0.01)
