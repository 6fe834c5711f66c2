"""The keyed disk store: atomic writes that parallel writers of one key cannot tear, and its key rules."""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from mrvalve.design.model import config_hash
from mrvalve.io.store import KEY_CHARS, KeyedStore, atomic_write, atomic_write_bytes, hash_key, key_of, savez

SIZE = 256 * 1024  # bytes per stored file: large enough that a write takes several system calls
ROUNDS = 150


def _payload(writer: int, round_: int) -> bytes:
    """A self-checking file: 32 bytes of SHA-256 of the body, then the body (writer and round in it)."""
    body = (f"{writer}:{round_}:".encode() * SIZE)[:SIZE]
    return hashlib.sha256(body).digest() + body


def _complete(data: bytes) -> bool:
    return len(data) == SIZE + 32 and hashlib.sha256(data[32:]).digest() == data[:32]


def _hammer(folder: str, writer: int, start, write) -> None:
    start.wait()
    store = KeyedStore(Path(folder), ".bin")
    for k in range(ROUNDS):
        data = _payload(writer, k)
        write(store, data)


def _store_write(store: KeyedStore, data: bytes) -> None:
    store.write("k" * KEY_CHARS, lambda tmp: tmp.write_bytes(data))


def _read_all(folder: str, start, stop, out) -> None:
    start.wait()
    path = KeyedStore(Path(folder), ".bin").path("k" * KEY_CHARS)
    reads = torn = 0
    while not stop.is_set():
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            continue
        reads += 1
        torn += not _complete(data)
    out.put((reads, torn))


def _run(folder: Path, write) -> tuple[int, int, list[int]]:
    """(reads, torn reads, writers' exit codes) of two writer processes and one reader on one key."""
    ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    start, stop, out = ctx.Event(), ctx.Event(), ctx.Queue()
    writers = [ctx.Process(target=_hammer, args=(str(folder), w, start, write)) for w in (1, 2)]
    reader = ctx.Process(target=_read_all, args=(str(folder), start, stop, out))
    for p in [*writers, reader]:
        p.start()
    start.set()
    for p in writers:
        p.join(120)
    stop.set()
    reads, torn = out.get(timeout=60)
    reader.join(60)
    return reads, torn, [p.exitcode for p in writers]


def test_two_processes_writing_one_key_never_leave_a_torn_file(tmp_path):
    reads, torn, codes = _run(tmp_path, _store_write)
    assert codes == [0, 0]
    assert reads > 0 and torn == 0
    final = KeyedStore(tmp_path, ".bin").path("k" * KEY_CHARS).read_bytes()
    assert _complete(final)
    assert [p.name for p in tmp_path.iterdir()] == ["k" * KEY_CHARS + ".bin"]  # no temporary file left


def _in_place_write(store: KeyedStore, data: bytes) -> None:
    """The naive writer the store replaces: straight into the stored file."""
    store.path("k" * KEY_CHARS).write_bytes(data)


def test_the_reader_check_can_fail(tmp_path):
    """The same harness catches torn files when the writes are not atomic (so the test above can fail)."""
    _, torn, codes = _run(tmp_path, _in_place_write)
    assert codes == [0, 0]
    assert torn > 0


def _fixed_name_write(path: Path, data: bytes, during=None) -> None:
    """The old reconcile idiom: one fixed temporary name per target."""
    tmp = path.with_suffix(".tmp.npz")
    tmp.write_bytes(data[: len(data) // 2])
    if during is not None:
        during()  # another writer of the same target, meanwhile
    with tmp.open("ab") as fh:
        fh.write(data[len(data) // 2:])
    tmp.replace(path)


def test_a_fixed_temporary_name_collides_where_atomic_write_does_not(tmp_path):
    """Two writers of one file, the second starting while the first is half way (deterministic interleaving)."""
    a, b = _payload(1, 0), _payload(2, 0)
    fixed = tmp_path / "fixed.npz"
    _fixed_name_write(fixed, a, during=lambda: _fixed_name_write(fixed, b))
    assert not _complete(fixed.read_bytes())  # the second writer took the shared temporary file: a torn file

    path = tmp_path / "store.npz"

    def first(tmp: Path) -> None:
        tmp.write_bytes(a[: len(a) // 2])
        atomic_write_bytes(path, b)  # the second writer, meanwhile
        with tmp.open("ab") as fh:
            fh.write(a[len(a) // 2:])

    atomic_write(path, first)
    assert path.read_bytes() == a  # both writes completed; the last to finish wins, whole
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_temporary_names_are_unique_hidden_and_removed_on_failure(tmp_path):
    path = tmp_path / "x.json"
    names = []

    def record(tmp: Path) -> None:
        names.append(tmp)
        assert tmp.parent == path.parent and tmp.name.startswith(".x.json.") and tmp.suffix == ".tmp"
        tmp.write_text("{}")

    for _ in range(20):
        atomic_write(path, record)
    assert len(set(names)) == 20

    def fail(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_write(path, fail)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json"]
    assert path.read_text() == "{}"


def test_files_get_the_mode_of_a_plain_open(tmp_path):
    plain = tmp_path / "plain"
    plain.write_text("")
    atomic_write_bytes(tmp_path / "atomic", b"")
    assert stat.S_IMODE((tmp_path / "atomic").stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)


def test_savez_writes_exactly_the_temporary_file(tmp_path):
    store = KeyedStore(tmp_path / "runs", ".npz")
    store.write("abc", lambda tmp: savez(tmp, t=np.arange(3.0)))
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["abc.npz"]
    with np.load(store.path("abc")) as data:
        assert data["t"].tolist() == [0.0, 1.0, 2.0]
    assert store.has("abc") and not store.has("abd")
    assert store.read("abd", np.load) is None


def test_one_key_length():
    data = {"b": [1, 2], "a": "x"}
    assert hash_key(data) == key_of(config_hash(data)) == config_hash({"a": "x", "b": [1, 2]})[:KEY_CHARS]
    assert len(hash_key(data)) == KEY_CHARS == 20  # the table cache's folder names: existing caches stay valid
    assert os.path.basename(KeyedStore(Path("c"), ".npz").path("0123")) == "0123.npz"
