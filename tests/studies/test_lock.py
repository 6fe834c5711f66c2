"""The output-folder lock: a second run into the same folder is refused, a killed run's lock is taken over.

The runs here are refused before they compute anything, so these tests are fast.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import shipped
import yaml

from mrvalve.base.errors import MrvalveError, MrvalveWarning
from mrvalve.io.files import LOCK_NAME, folder_lock
from mrvalve.studies.optimise import run_optimisation
from mrvalve.studies.sweep import run_sweep


def sweep_config(folder: Path) -> Path:
    raw = yaml.safe_load(shipped.DUAL.read_text(encoding="utf-8"))
    raw["sweep"] = {"parameters": {"geometry.gap": [0.45, 0.55]}}
    path = folder / "sweep.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def dead_pid() -> int:
    """The pid of a process that has finished (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def write_lock(folder: Path, **holder) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    path.write_text(json.dumps({"pid": 1, "host": socket.gethostname(), "since": "2020-01-01T00:00:00+00:00",
                                "command": "mrvalve sweep", "config": "held.yaml", **holder}), encoding="utf-8")
    return path


def test_the_lock_names_its_holder_and_goes_away_afterwards(tmp_path):
    with folder_lock(tmp_path / "out", "mine.yaml") as path:
        holder = json.loads(path.read_text(encoding="utf-8"))
        assert holder["pid"] == os.getpid() and holder["host"] == socket.gethostname()
        assert holder["config"] == "mine.yaml" and holder["since"]
        with pytest.raises(MrvalveError) as info, folder_lock(tmp_path / "out", "other.yaml"):
            pass
    text = str(info.value)
    assert f"pid {os.getpid()}" in text and socket.gethostname() in text and "mine.yaml" in text
    assert "\n" not in text
    assert not path.exists()
    with pytest.raises(RuntimeError), folder_lock(tmp_path / "out"):
        raise RuntimeError("boom")
    assert not path.exists()  # released on an error too


def test_a_sweep_into_a_folder_another_run_holds_is_refused(tmp_path):
    config = sweep_config(tmp_path)
    out = tmp_path / "out"
    with folder_lock(out, "the_other_config.yaml"), pytest.raises(MrvalveError, match="the_other_config.yaml"):
        run_sweep(config, out)
    assert not (out / "points").exists()


def test_an_optimisation_into_a_folder_another_run_holds_is_refused(tmp_path):
    config = shipped.ROOT / "configs" / "optimise" / "dual_coil_thesis.yaml"
    with folder_lock(tmp_path / "out", "held.yaml"), pytest.raises(MrvalveError, match=r"in use by another run"):
        run_optimisation(config, 2, tmp_path / "out", budget=12)
    assert not (tmp_path / "out" / "best.yaml").exists()


def test_a_lock_held_by_another_process_is_refused(tmp_path):
    out = tmp_path / "out"
    code = ("import sys, time\nfrom mrvalve.io.files import folder_lock\n"
            f"with folder_lock({str(out)!r}, 'first.yaml'):\n    print('held', flush=True)\n    time.sleep(60)\n")
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(MrvalveError) as info, folder_lock(out, "second.yaml"):
            pass
        assert f"pid {holder.pid}" in str(info.value) and "first.yaml" in str(info.value)
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_of_a_killed_run_is_taken_over_with_a_warning(tmp_path):
    out = tmp_path / "out"
    pid = dead_pid()
    write_lock(out, pid=pid)
    with pytest.warns(MrvalveWarning, match=f"no longer alive.*pid {pid}"), folder_lock(out, "new.yaml") as path:
        assert json.loads(path.read_text(encoding="utf-8"))["pid"] == os.getpid()
    assert not path.exists()
    assert list(out.iterdir()) == []  # nothing left aside


def test_a_lock_from_another_host_is_not_guessed_stale(tmp_path):
    write_lock(tmp_path, pid=dead_pid(), host="elsewhere.example")
    with pytest.raises(MrvalveError, match="elsewhere.example"), folder_lock(tmp_path):
        pass


def test_a_sweep_takes_over_a_stale_lock(tmp_path):
    """Refused only by a live holder: with a dead one the run goes on (here to a config-wide error)."""
    config = sweep_config(tmp_path)
    write_lock(tmp_path / "out", pid=dead_pid())
    start = time.perf_counter()
    with pytest.warns(MrvalveWarning, match="no longer alive"), pytest.raises(MrvalveError, match="--resume"):
        (tmp_path / "out" / "points").mkdir()
        (tmp_path / "out" / "points" / "x.json").write_text("{}", encoding="utf-8")
        run_sweep(config, tmp_path / "out")
    assert not (tmp_path / "out" / LOCK_NAME).exists()
    assert time.perf_counter() - start < 30
