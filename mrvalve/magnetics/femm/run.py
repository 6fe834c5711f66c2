"""Finding a FEMM install (``$MRVALVE_FEMM``: femm.exe or femmcli; pyfemm; xfemm's femmcli on PATH) and running it."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ...base.errors import MrvalveError
from ...geometry.model import Geometry
from ...materials.library import Material
from ..grid import GridSettings
from ..solution import FieldSolution
from .lua import render_lua
from .problem import FemmOptions
from .results import parse_results

ENV_VAR = "MRVALVE_FEMM"


@dataclass(frozen=True)
class FemmInstall:
    """A way to run FEMM: ``pyfemm``, ``femm`` (femm.exe or a wrapper), ``femm-wine`` or ``femmcli``."""

    kind: str
    executable: str  # femm.exe / femmcli; the Python interpreter for pyfemm
    how: str  # how it was found, for messages

    def femm_path(self, path: Path) -> str:
        """`path` as FEMM sees it (Wine maps the Unix root to drive Z:)."""
        path = Path(path).resolve()
        if self.kind == "femm-wine" or (self.kind == "pyfemm" and os.name != "nt"):
            return "Z:" + path.as_posix()
        return path.as_posix()

    def command(self, script: Path) -> list[str]:
        """The command line that runs `script`."""
        where = self.femm_path(script)
        if self.kind == "femmcli":
            return [self.executable, f"--lua-script={where}"]
        if self.kind == "femm-wine":
            return ["wine", self.executable, f"-lua-script={where}", "-windowhide"]
        if self.kind == "pyfemm":
            return [self.executable, "-c", _PYFEMM_DRIVER, where]
        return [self.executable, f"-lua-script={where}", "-windowhide"]


_PYFEMM_DRIVER = (
    "import sys, femm\n"
    "femm.openfemm(1)\n"
    "try:\n"
    "    femm.callfemm('dofile(\"' + sys.argv[1] + '\")')\n"
    "finally:\n"
    "    femm.closefemm()\n"
)


def find_femm(environ: Mapping[str, str] | None = None) -> FemmInstall:
    """Where FEMM is: ``$MRVALVE_FEMM`` if set, else pyfemm if importable, else femmcli on PATH."""
    env = os.environ if environ is None else environ
    value = env.get(ENV_VAR, "").strip()
    if value:
        return _from_env(value, env)
    if _pyfemm_importable():
        return FemmInstall("pyfemm", sys.executable, "the pyfemm package")
    cli = shutil.which("femmcli", path=env.get("PATH"))
    if cli:
        return FemmInstall("femmcli", cli, f"xfemm's femmcli on PATH ({cli})")
    raise MrvalveError(
        f"no FEMM found: {ENV_VAR} is not set, the pyfemm package is not importable and xfemm's femmcli "
        f"is not on PATH; set {ENV_VAR} to femm.exe (run through wine off Windows) or to femmcli, "
        "install pyfemm, or put femmcli on PATH"
    )


def _pyfemm_importable() -> bool:
    return importlib.util.find_spec("femm") is not None


def _from_env(value: str, env: Mapping[str, str]) -> FemmInstall:
    path = Path(value).expanduser()
    if not path.is_file():
        raise MrvalveError(
            f"{ENV_VAR}={value!r} is not a file; point it at femm.exe (FEMM 4.2) or at xfemm's femmcli"
        )
    how = f"{ENV_VAR}={value}"
    if path.name.lower().startswith("femmcli"):
        return FemmInstall("femmcli", str(path), how)
    if path.suffix.lower() == ".exe" and os.name != "nt":
        wine = shutil.which("wine", path=env.get("PATH"))
        if wine is None:
            raise MrvalveError(
                f"{ENV_VAR} points at the Windows program {value!r} but wine is not on PATH; "
                "install wine or use xfemm's femmcli"
            )
        return FemmInstall("femm-wine", str(path), how + " through wine")
    return FemmInstall("femm", str(path), how)


RESULTS_NAME = "results.txt"
SCRIPT_NAME = "valve.lua"


def run_script(install: FemmInstall, script: str, workdir: Path, timeout_s: float) -> tuple[str, float]:
    """Run `script` (already rendered for `workdir`) and return the results text and the wall time (s).

    FEMM waits behind a modal dialog after a script error, so a run that
    outlives `timeout_s` is killed with its process group.
    """
    workdir = Path(workdir)
    script_path = workdir / SCRIPT_NAME
    script_path.write_text(script, "utf-8")
    env = dict(os.environ)
    env.setdefault("WINEDEBUG", "-all")
    t0 = time.perf_counter()
    popen_kw = {"start_new_session": True} if os.name != "nt" else {
        "creationflags": subprocess.CREATE_NEW_PROCESS_GROUP}
    proc = subprocess.Popen(
        install.command(script_path), cwd=workdir, env=env, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace", **popen_kw,
    )
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _kill(proc)
        raise MrvalveError(
            f"FEMM ({install.how}) did not finish within {timeout_s:g} s and was killed (after a script error "
            f"FEMM waits behind a dialog); the script and any partial results are in {workdir}"
        ) from None
    wall = time.perf_counter() - t0
    results = workdir / RESULTS_NAME
    if not results.is_file():
        tail = " ".join((err or out or "").split())[-300:]
        raise MrvalveError(
            f"FEMM ({install.how}) exited with code {proc.returncode} without writing its results"
            f"{': ' + tail if tail else ''}; the script is in {workdir}"
        )
    return results.read_text("utf-8", errors="replace"), wall


def _kill(proc: subprocess.Popen) -> None:
    """Kill the FEMM process and everything it started (its own process group)."""
    if os.name == "nt":
        subprocess.run(["taskkill", "/F", "/T", "/PID", str(proc.pid)], capture_output=True, check=False)
        proc.kill()
    else:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.communicate(timeout=10)


def solve_femm(
    geometry: Geometry,
    materials: Mapping[str, Material],
    currents: Sequence[float],
    *,
    grid: GridSettings | None = None,
    timeout_s: float = 600.0,
    options: FemmOptions | None = None,
    install: FemmInstall | None = None,
    keep_workdir: bool = False,
) -> FieldSolution:
    """Solve `geometry` with `materials` in FEMM at coil `currents` (A, in coil order).

    `grid` gives the mesh sizes (m; default `GridSettings()`); a run that
    outlives `timeout_s` (s) is killed. Each run gets a fresh working folder,
    removed afterwards unless `keep_workdir`; a failed run keeps it and names
    it in the error.
    """
    install = install or find_femm()
    amps = tuple(float(i) for i in currents)
    workdir = Path(tempfile.mkdtemp(prefix="mrvalve-femm-"))
    script = render_lua(
        geometry, materials, amps, install.femm_path(workdir / RESULTS_NAME),
        grid=grid, fem_path=install.femm_path(workdir / "valve.fem"),
        options=options, quit_at_end=install.kind != "pyfemm",
    )
    text, wall = run_script(install, script, workdir, timeout_s)
    try:
        solution = parse_results(text, geometry, materials, wall_time=wall)
    except MrvalveError as exc:
        raise MrvalveError(f"{exc}; the script and results are in {workdir}") from None
    if not keep_workdir:
        shutil.rmtree(workdir, ignore_errors=True)
    return solution
