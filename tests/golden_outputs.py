"""The shipped configs' and the thesis examples' machine-readable outputs, recorded so a refactoring can
prove it changed no behaviour.

`python tests/golden_outputs.py` rewrites tests/golden/ from the current code. Run it only when a change of
output is intended, and say why in the commit. `tests/test_golden_outputs.py` compares against the record.
"""

from __future__ import annotations

import csv
import io
import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "golden"
DESIGNS = ("dual_coil_051", "dual_coil_120", "original_single_coil")
STRUT = "configs/system/mr4s4.yaml"
SWEEP = "configs/sweeps/dual_coil_gap_turns.yaml"
# two points of the shipped sweep keep the slow tier short; their columns are the full sweep's
SWEEP_POINTS = {"geometry.gap": [0.51, 1.21], "coils[0].turns": [200]}
TIMING_COLUMNS = ("seconds", "solve_s", "wall_s")
RELATIVE = 1e-9  # summation order may differ between BLAS builds; a behaviour change is far larger


def mrvalve(*args: str) -> str:
    """Run the CLI from the repository root and return its standard output."""
    done = subprocess.run([sys.executable, "-m", "mrvalve", *args], cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"mrvalve {' '.join(args)} exited {done.returncode}:\n{done.stderr[-2000:]}")
    return done.stdout


def evaluate_json(name: str) -> str:
    return mrvalve("evaluate", f"configs/{name}.yaml", "--json")


def strut_json() -> str:
    return mrvalve("strut", STRUT, "--json")


def sweep_csv() -> str:
    """The sweep's CSV for SWEEP_POINTS, without its timing columns."""
    config = yaml.safe_load((REPO / SWEEP).read_text())
    config["sweep"]["parameters"] = SWEEP_POINTS
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "golden_sweep.yaml"
        path.write_text(yaml.safe_dump(config, sort_keys=False))
        mrvalve("sweep", str(path), "--out", str(Path(folder) / "out"))
        rows = list(csv.DictReader((Path(folder) / "out" / "sweep.csv").open()))
    columns = [c for c in rows[0] if not c.endswith(TIMING_COLUMNS)]
    out = io.StringIO()
    writer = csv.DictWriter(out, columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


RECONCILE = ("configs/original_single_coil.yaml", "examples/thesis/original_12V_current.csv",
             "examples/thesis/original_6V_current.csv")
RUN_KEYS = ("seconds", "written")  # the run's wall time and the files it wrote (a temporary folder)


def reconcile_json() -> str:
    """`reconcile --json --no-plot` on the thesis' two step records of the original valve, without RUN_KEYS."""
    with tempfile.TemporaryDirectory() as folder:
        data = json.loads(mrvalve("reconcile", *RECONCILE, "--json", "--no-plot", "--out", folder))
    return json.dumps({k: v for k, v in data.items() if k not in RUN_KEYS}, indent=1) + "\n"


def outputs() -> dict[str, Callable[[], str]]:
    """Golden file name → the function that produces its text today."""
    named = {f"evaluate_{n}.json": (lambda n=n: evaluate_json(n)) for n in DESIGNS}
    return {**named, "strut_mr4s4.json": strut_json, "sweep_dual_coil_gap_turns.csv": sweep_csv,
            "reconcile_thesis_original.json": reconcile_json}


def same(recorded, produced, where: str = "") -> list[str]:
    """Differences between two parsed outputs: floats within RELATIVE, everything else exactly."""
    if isinstance(recorded, dict) and isinstance(produced, dict):
        if recorded.keys() != produced.keys():
            return [f"{where}: keys {sorted(recorded.keys() ^ produced.keys())} differ"]
        return [d for k in recorded for d in same(recorded[k], produced[k], f"{where}.{k}")]
    if isinstance(recorded, list) and isinstance(produced, list):
        if len(recorded) != len(produced):
            return [f"{where}: {len(recorded)} items recorded, {len(produced)} produced"]
        return [d for i, (a, b) in enumerate(zip(recorded, produced, strict=True)) for d in same(a, b, f"{where}[{i}]")]
    number = (int, float)
    if isinstance(recorded, number) and isinstance(produced, number) and not isinstance(recorded, bool):
        if math.isclose(recorded, produced, rel_tol=RELATIVE, abs_tol=1e-12) or recorded == produced:
            return []
        return [f"{where}: recorded {recorded!r}, produced {produced!r}"]
    return [] if recorded == produced else [f"{where}: recorded {recorded!r}, produced {produced!r}"]


def parse(name: str, text: str):
    """JSON as parsed; CSV as rows of numbers where a cell is one."""
    if name.endswith(".json"):
        return json.loads(text)

    def cell(value: str):
        try:
            return float(value)
        except ValueError:
            return value

    return [[cell(v) for v in row] for row in csv.reader(io.StringIO(text))]


if __name__ == "__main__":
    GOLDEN.mkdir(exist_ok=True)
    for file, produce in outputs().items():
        (GOLDEN / file).write_text(produce())
        print(f"wrote tests/golden/{file}", flush=True)
