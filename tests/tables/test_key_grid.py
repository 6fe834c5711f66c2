"""One table key and one axis rule: each caller's key and grid are what they were before they shared them."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import shipped

from mrvalve.design.model import config_hash
from mrvalve.design.parser import load_design
from mrvalve.tables.grid import current_axes, span_axis
from mrvalve.tables.key import field_hash, table_key
from mrvalve.tables.store import cache_folder

CONFIGS = ("original_single_coil", "dual_coil_051", "dual_coil_120")


def _old_digest(*parts) -> str:
    """reconcile.eddy.digest as it was written before the key moved to tables.key."""
    h = hashlib.sha256()
    for p in parts:
        h.update(np.asarray(p).tobytes() if isinstance(p, np.ndarray) else repr(p).encode())
        h.update(b"|")
    return h.hexdigest()[:16]


@pytest.mark.parametrize("name", CONFIGS)
def test_the_keys_name_the_folders_already_on_disk(name):
    design = load_design(shipped.ROOT / "configs" / f"{name}.yaml")
    axes = current_axes(design)
    own = table_key(design.raw)
    assert own == table_key(magnetics=design.magnetics_hash) == design.magnetics_hash[:20]
    assert cache_folder("c", own).name == design.magnetics_hash[:20]
    sub = config_hash({"magnetics": design.magnetics_hash, "axes": [a.tolist() for a in axes]})[:20]
    assert table_key(axes=axes, magnetics=design.magnetics_hash) == sub  # a sweep point's sub-grid
    assert table_key(axes=axes, static_field=field_hash(design.raw)) == _old_digest(field_hash(design.raw), *axes)


def test_each_grid_policy_is_unchanged():
    """The three callers' grids, bit for bit, against the formulas they used before (random spans)."""
    rng = np.random.default_rng(1)
    for _ in range(2000):
        top, n = float(rng.uniform(1e-3, 20)), int(rng.integers(2, 30))
        reach = float(rng.choice([0.0, 0.25, rng.uniform(0, 3)]))
        # the config's default grid (tables.grid.current_axes): one linspace over the span
        assert np.array_equal(span_axis(top, n, 0.25, None), np.linspace(-0.25 * top, top, n))
        assert np.array_equal(span_axis(top, n, 0.0, None), np.linspace(0.0, top, n))
        # reconcile.forward.table_axes: 2 points below 0 A, 13 from 0 A
        positive = np.linspace(0.0, top, 13)
        assert np.array_equal(span_axis(top, 13, 0.25, 2),
                              np.concatenate([np.linspace(-0.25 * top, 0.0, 3)[:-1], positive]))
        assert np.array_equal(span_axis(top, 13, 0.25, 0), positive)
        # studies.optimise.coils.table_currents: one point at the reverse reach
        below = 1 if reach > 0 else 0
        old = ([-reach * top] if reach > 0 else []) + [float(a) for a in np.linspace(0.0, top, max(2, n - below))]
        assert span_axis(top, max(2, n - below), reach, below).tolist() == old


def test_the_policies_do_differ():
    """Why span_axis keeps both spacings: one linspace over the span is not the two halves joined, bit for bit."""
    top = 0.7
    one = span_axis(top, 11, 0.25, None)
    joined = span_axis(top, 9, 0.25, 2)
    assert np.allclose(one, joined, rtol=0, atol=1e-15) and not np.array_equal(one, joined)
