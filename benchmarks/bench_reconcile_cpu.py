"""CPU time of the thesis' reconcile cases with the field tables built and the eddy-current runs cold: the cost of
the search itself, which issue 24 bounds at 60 CPU-s per dual-coil case with steps of both coils.

Run: python benchmarks/bench_reconcile_cpu.py [--repeats 3]
A first run of each case (into a seed folder) builds its tables. Each measured run then gets a fresh output
folder holding a copy of those tables only, so no eddy-current run is reused, and runs the CLI in its own
process (`--no-plot`); its CPU time is the child's user + system time. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "examples" / "thesis"
CASES = {
    "original valve, 12 V and 6 V steps": ("configs/original_single_coil.yaml", "original_*_current.csv"),
    "dual-coil valve, steps of both coils": ("configs/dual_coil_051.yaml", "dual051_*_current.csv"),
}


def run(config: str, pattern: str, out: Path) -> tuple[float, dict]:
    """CPU-s of one `mrvalve reconcile` into `out`, and its JSON summary."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    files = sorted(str(p) for p in THESIS.glob(pattern))
    done = subprocess.run([sys.executable, "-m", "mrvalve", "reconcile", config, *files, "--out", str(out),
                           "--no-plot", "--json"], cwd=ROOT, capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    lines = ["| case | CPU-s per run (tables built, eddy-current runs cold) | median | outcome | named | gap before → "
             "after (σ) |", "|---|---|---:|---|---|---:|"]
    with tempfile.TemporaryDirectory() as tmp:
        for name, (config, pattern) in CASES.items():
            seed = Path(tmp) / "seed"
            run(config, pattern, seed)  # builds the tables
            times = []
            for k in range(args.repeats):
                out = Path(tmp) / f"run{k}"
                shutil.copytree(seed / "tables", out / "tables")
                cpu, info = run(config, pattern, out)
                times.append(cpu)
                shutil.rmtree(out)
                print(f"{name}: run {k + 1}: {cpu:.1f} CPU-s", flush=True)
            shutil.rmtree(seed)
            named = ", ".join(e["id"] for e in info["effects"]) or "–"
            lines.append(f"| {name} | {', '.join(f'{t:.1f}' for t in times)} | {np.median(times):.1f} | "
                         f"{info['outcome']} | {named} | {info['gap_before']:.2f} → {info['gap_after']:.2f} |")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
