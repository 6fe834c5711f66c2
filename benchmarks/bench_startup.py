"""Wall time of whole `mrvalve` processes as a user starts them from the shell.

Run: python benchmarks/bench_startup.py [--repeats 7]
Prints the best and median of `repeats` runs of `mrvalve --help` and of
`mrvalve solve configs/dual_coil_051.yaml --json` (interpreter start, imports,
the solve and the JSON output), and the import time alone of what the solve
command loads. Run it on an idle machine: the figures are wall-clock.

The child processes run without PYTHONDONTWRITEBYTECODE, so Python caches its
compiled modules as it does on a user's machine (some sandboxes set it, which
makes every start compile mrvalve's sources again, ~0.1 s).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "dual_coil_051.yaml"
COMMANDS = {
    "mrvalve --help": [sys.executable, "-m", "mrvalve", "--help"],
    "mrvalve solve dual_coil_051.yaml --json": [sys.executable, "-m", "mrvalve", "solve", str(CONFIG), "--json"],
    "imports of the solve command only": [sys.executable, "-c",
                                          "import mrvalve.cli, mrvalve.design.parser, mrvalve.design.solve, "
                                          "mrvalve.magnetics.report"],
    "python -c pass (the interpreter alone)": [sys.executable, "-c", "pass"],
}


def timed(command: list[str], repeats: int) -> list[float]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, cwd=ROOT, env=env)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    timed(COMMANDS["mrvalve --help"], 1)  # warm the file cache
    print(f"{'process':<42} {'best (s)':>9} {'median (s)':>11}")
    for name, command in COMMANDS.items():
        times = timed(command, args.repeats)
        print(f"{name:<42} {min(times):>9.3f} {statistics.median(times):>11.3f}")


if __name__ == "__main__":
    main()
