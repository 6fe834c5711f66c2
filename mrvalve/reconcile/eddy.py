"""The eddy-current step response for reconciliation: a time grid that resolves the rise, and a reduced model in σ.

Grid. A run of the transient solver (magnetics.transient) samples the step on
`step_grid`: blocks of BLOCK equal steps, the step doubling from block to
block, from a first step of the lumped 63 % time / FIRST_STEP_RATIO up to the
lumped 63 % time / RISE_STEPS, held there until HOLD × the lumped 95 % time
(at most HOLD_T63 × the 63 % time), then doubling again to the end (the
whole grid scaled by ≤ 1 + h/duration so that it ends on the duration).
Geometric steps fixed by the count (the solver's default) put steps of a quarter of the elapsed time on the rise: on
the original valve, 40 of them overshoot V/R by 5 % at the saturation knee
(variable-step BDF2 is not monotone there). Equal steps within a block also
keep the solver's LU preconditioner exact in α.

Reduced model. For a fixed valve, drive and loop resistances the solver's
only other input is the cell conductivity field σ(x). Along a family
σ(x) = σ_0(x) + s·d(x), d a fixed direction (max d = 1), the response is a
smooth function of log s: every conductor scaled together (σ_0 = 0, s = max σ)
or the steel alone (σ_0 the other conductors, s the largest steel σ).
`SigmaFamily` runs the solver at nodes s_k = 10^(k/NODES_PER_DECADE) S/m (a
fixed lattice, so node runs are shared by every fit and kept on disk) and
interpolates currents and gap |H| profiles at any s by the cubic Lagrange
polynomial in log s through the four nearest nodes. Against direct runs on
the original valve (13.94 V, every conductor scaled with the steel): at steel
σ = 0.45…11 MS/m t63 and t95 within 0.4 % and the current within 0.16 % of
its steady value; at 25 MS/m t63 0.05 %, the curve 0.43 %, but t95 1.3 %
(the slow tail makes t95 ill-conditioned). Two nodes per decade gave 3 % in
t95 at 11 MS/m.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..design.model import Design
from ..evaluation.spec import EvalSpec
from ..evaluation.transient import eddy_current_model, steel_conductivity
from ..io.store import KeyedStore, atomic_write, parts_key, savez

BLOCK = 4  # equal steps per block
RISE_STEPS = 10  # steps per lumped 63 % time during the rise
FIRST_STEP_RATIO = 2000.0  # lumped 63 % time / first step
HOLD = 2.5  # × lumped 95 % time: end of the held step ...
HOLD_T63 = 4.0  # ... or this × the lumped 63 % time, if earlier
NODES_PER_DECADE = 4  # σ lattice nodes per decade of s (S/m); see the module text for the accuracy
DIGEST_CHARS = 16  # hex digits of a family key (`digest`): the names of the runs already on disk
NEWTON_TOLERANCE = 1e-6  # ‖∇Φ‖/‖b‖ per step: currents within 2e-5 (of the steady one) of 1e-8's, 30 % fewer Newton


def step_grid(duration: float, t63: float, t95: float) -> np.ndarray:
    """Sample times (s) from 0 to `duration` for a step whose lumped response has the 63 % / 95 % times (s)."""
    h, h_rise = t63 / FIRST_STEP_RATIO, t63 / RISE_STEPS
    hold = min(HOLD * t95, HOLD_T63 * t63)
    t, k = [0.0], 0
    while t[-1] < duration * (1 - 1e-9):
        t.append(t[-1] + h)
        k += 1
        if k % BLOCK == 0 and (2 * h <= h_rise or t[-1] >= hold):
            h *= 2.0
    return np.array(t) * (duration / t[-1])  # the last step lands on `duration`; step ratios unchanged


@dataclass(frozen=True)
class EddyRun:
    """What reconciliation reads of one eddy-current step run (arrays on `t`, s)."""

    t: np.ndarray
    currents: np.ndarray  # (n_t, N) A
    gap_z: np.ndarray  # m
    gap_profile: np.ndarray  # (n_t, n_z) |H| A/m along the gap probe
    steady_currents: np.ndarray  # (N,) A

    def save(self, path: Path) -> None:
        """Write the run to `path` (.npz) atomically: parallel fits storing the same run cannot clash."""
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda tmp: savez(tmp, t=self.t, currents=self.currents, gap_z=self.gap_z,
                                                gap_profile=self.gap_profile, steady_currents=self.steady_currents))

    @staticmethod
    def load(path: Path) -> EddyRun:
        with np.load(path) as data:
            return EddyRun(*(data[k] for k in ("t", "currents", "gap_z", "gap_profile", "steady_currents")))


class SigmaFamily:
    """The runs of one valve, drive and circuit along σ(x) = σ_0(x) + s·d(x), s in S/m.

    The first scale asked is solved directly (unless the family was marked
    `reduced` before, as a fit of σ alone does); from the second distinct scale
    on, every scale (the first included) is the reduced model: the cubic in
    log s through the four nearest lattice nodes, so a fit sees one smooth
    function of s. `args` are `solve_eddy`'s design, spec, voltages, grid and
direction; `fixed` its σ_0. Runs are kept in
    memory and, with a `folder`, on disk (``<key>_<k>.npz`` for node k,
    ``<key>_s<scale>.npz`` for a direct run).
    """

    def __init__(self, key: str, args: tuple, folder: Path | None = None, fixed: Mapping[str, float] | None = None):
        self.key = key
        self.args = args
        self.fixed = dict(fixed or {})
        self.folder = folder
        self.nodes: dict[int, EddyRun] = {}
        self.first: tuple[float, EddyRun] | None = None
        self.reduced = False

    def at(self, s: float) -> EddyRun:
        """The run at scale `s` (S/m): see the class text; σ = 0 is always direct."""
        if self._direct(s):
            if self.first is None:
                self.store(("s", s), self._load(("s", s)) or self.solve(s))
            return self.first[1]
        self.reduced = True
        x = math.log10(s) * NODES_PER_DECADE
        ks = _stencil(x)
        runs = [self.node(k) for k in ks]
        weights = _lagrange(x, ks)
        return EddyRun(runs[0].t, _mix(weights, [r.currents for r in runs]), runs[0].gap_z,
                       _mix(weights, [r.gap_profile for r in runs]), runs[0].steady_currents)

    def missing(self, s: float) -> list[tuple[tuple, float]]:
        """The solver runs (label, scale S/m) that `at(s)` would make, none when they are kept."""
        if self._direct(s):
            wanted = [] if self.first is not None else [(("s", s), s)]
        else:
            wanted = [(("k", k), 10.0 ** (k / NODES_PER_DECADE)) for k in _stencil(math.log10(s) * NODES_PER_DECADE)
                      if k not in self.nodes]
        return [(label, scale) for label, scale in wanted if not self._stored(label)]

    def node(self, k: int) -> EddyRun:
        """The solver's run at lattice node k, s = 10^(k/NODES_PER_DECADE) S/m."""
        if k not in self.nodes:
            self.store(("k", k), self._load(("k", k)) or self.solve(10.0 ** (k / NODES_PER_DECADE)))
        return self.nodes[k]

    def solve(self, s: float) -> EddyRun:
        return solve_eddy(*self.args, s, self.fixed)

    def eligible(self, s: float) -> bool:
        """Whether `s` is served by the reduced model (another scale has been asked before)."""
        return s > 0.0 and (self.reduced or self.first is not None and not math.isclose(s, self.first[0],
                                                                                         rel_tol=1e-9))

    def store(self, label: tuple, run: EddyRun) -> None:
        """Keep a run made for `label` (("k", node) or ("s", scale)), on disk too."""
        if label[0] == "k":
            self.nodes[label[1]] = run
        else:
            self.first = (label[1], run)
        path = self._path(label)
        if path is not None and not path.exists():
            run.save(path)

    def _direct(self, s: float) -> bool:
        return s <= 0.0 or not self.reduced and (self.first is None or math.isclose(s, self.first[0], rel_tol=1e-9))

    def _path(self, label: tuple) -> Path | None:
        if self.folder is None:
            return None
        return KeyedStore(self.folder, ".npz").path(f"{self.key}_{label[1]}" if label[0] == "k"
                                                    else f"{self.key}_s{label[1]:.9e}")

    def _stored(self, label: tuple) -> bool:
        path = self._path(label)
        return path is not None and path.exists()

    def _load(self, label: tuple) -> EddyRun | None:
        return EddyRun.load(self._path(label)) if self._stored(label) else None


def solve_all(jobs: Sequence[tuple[SigmaFamily, tuple, float]], workers: int,
              check: Callable[[], None] | None = None) -> None:
    """Make the solver runs `jobs` ((family, label, scale S/m), as `SigmaFamily.missing` lists them) and store them,
    on up to `workers` processes (forked; in this process when there is one job or one worker), `workers` runs at
    a time. `check`, when given, is called before each such wave and may raise to stop (a search's time budget):
    the runs made by then are stored."""
    if workers > 1 and len(jobs) > 1 and "fork" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
            for start in range(0, len(jobs), workers):
                if check is not None:
                    check()
                wave = jobs[start:start + workers]
                runs = list(pool.map(_solve_job, [(family.args, scale, family.fixed) for family, _, scale in wave]))
                for (family, label, _), run in zip(wave, runs, strict=True):
                    family.store(label, run)
    else:
        for family, label, scale in jobs:
            if check is not None:
                check()
            family.store(label, family.solve(scale))


def _solve_job(job: tuple[tuple, float, dict]) -> EddyRun:
    args, scale, fixed = job
    return solve_eddy(*args, scale, fixed)


def _stencil(x: float) -> list[int]:
    """The four lattice nodes around x (in node units); x itself alone when it is a node."""
    if abs(x - round(x)) < 1e-9:
        return [round(x)]
    k0 = math.floor(x)
    return list(range(k0 - 1, k0 + 3))


def region_conductivity(design: Design, spec: EvalSpec) -> dict[str, float]:
    """σ (S/m) of every conducting region the eddy-current solver sees (``background`` too): the config's
    ``response.steel_conductivity_MS_m`` for steel, each material's otherwise; coil windings carry none."""
    geometry = design.geometry
    windings = {w.region for c in geometry.coils for w in c.windings}
    steel = steel_conductivity(design, spec.response.steel_conductivity)
    out = {r.name: steel.get(r.name, design.materials[r.material].conductivity)
           for r in geometry.regions if r.name not in windings}
    out["background"] = design.materials[geometry.background].conductivity
    return {k: float(v) for k, v in out.items() if v > 0}


def solve_eddy(design: Design, spec: EvalSpec, voltages: Mapping[str, float], grid: np.ndarray,
               direction: Mapping[str, float], scale: float, fixed: Mapping[str, float] | None = None) -> EddyRun:
    """The transient solver's step (V by coil, flyback diodes on idle coils) sampled on `grid` (s), with
    σ = `fixed` + `scale`·`direction` (S/m by region name, as `region_conductivity` gives; 0 in every other
    region) and the Newton tolerance NEWTON_TOLERANCE."""
    geometry = design.geometry
    windings = {w.region for c in geometry.coils for w in c.windings}
    sigma = {r.name: 0.0 for r in geometry.regions if r.name not in windings} | {"background": 0.0}
    sigma |= dict(fixed or {})
    sigma |= {k: sigma.get(k, 0.0) + scale * v for k, v in direction.items()}
    model = replace(eddy_current_model(design, spec, conductivity=sigma), gap_pressure=None)  # ΔP: from profiles
    newton = replace(model.fd.settings.newton, tolerance=NEWTON_TOLERANCE)
    tr = model.step(dict(voltages), float(grid[-1]), times=grid, idle="diode", newton=newton)
    return EddyRun(tr.t, tr.currents, tr.gap_z, tr.gap_profile, tr.steady_currents)


def _lagrange(x: float, nodes: list[int]) -> np.ndarray:
    """Weights of the Lagrange polynomial through `nodes` evaluated at x."""
    w = np.ones(len(nodes))
    for i, a in enumerate(nodes):
        for j, b in enumerate(nodes):
            if i != j:
                w[i] *= (x - b) / (a - b)
    return w


def _mix(weights: np.ndarray, arrays: list[np.ndarray]) -> np.ndarray:
    return sum(w * a for w, a in zip(weights, arrays, strict=True))


def digest(*parts) -> str:
    """A short stable hash of `parts` (reprs of numbers, strings, tuples and arrays): DIGEST_CHARS hex digits,
    the names of the eddy runs (and reconcile's tables) already on disk."""
    return parts_key(*parts, chars=DIGEST_CHARS)
