"""Tests of the patchrelax Python module (PyO3 + numpy) against the Rust core's reference answer."""

from __future__ import annotations

import numpy as np
import pytest

import patchrelax
from conftest import SETTINGS


@pytest.mark.parametrize("name", list(SETTINGS))
def test_float32_equals_core(mesh, reference, name):
    counts, indices, rest, pose = mesh
    settings = SETTINGS[name]
    want = reference(counts, indices, rest, pose, settings)
    got = patchrelax.Relaxer(counts, indices, rest, **settings).relax(pose)
    assert got.dtype == np.float32 and got.shape == pose.shape
    assert np.max(np.abs(got - want)) <= 1e-6
    assert np.max(np.abs(pose - want)) > 1e-3  # the relaxation did something


def test_float64_in_float64_out(mesh, reference):
    counts, indices, rest, pose = mesh
    want = reference(counts, indices, rest, pose, {})
    got = patchrelax.Relaxer(counts, indices, rest.astype(np.float64)).relax(pose.astype(np.float64))
    assert got.dtype == np.float64
    # Same f64 computation, only the final rounding to float32 differs.
    assert np.max(np.abs(got - want)) <= 1e-6
    assert np.array_equal(got.astype(np.float32), want) or np.max(np.abs(got.astype(np.float32) - want)) <= 1e-6


def test_one_relaxer_many_frames_and_modes(mesh, reference):
    """One Relaxer reused across frames and setting changes (rest precompute rebuilt on rotation_mode change)."""
    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts, indices, rest)
    frames = [pose, pose + np.float32(0.05) * rest[:, [2, 0, 1]], pose]
    for k, frame in enumerate(frames):
        for name in ("defaults", "fit+mask+pin", "defaults"):
            settings = SETTINGS[name]
            want = reference(counts, indices, rest, frame, settings)
            got = relaxer.relax(frame, **settings)
            assert np.max(np.abs(got - want)) <= 1e-6, (k, name)
    assert relaxer.settings["rotation_mode"] == "frames"  # per-call overrides do not stick
    assert relaxer.stats["iterations"] == 20


def test_input_untouched_and_layouts(mesh):
    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts.tolist(), indices.astype(np.int64), rest.tolist())
    before = pose.copy()
    want = relaxer.relax(pose)
    assert np.array_equal(pose, before)
    assert np.array_equal(relaxer.relax(np.asfortranarray(pose)), want)  # non-contiguous: copied, same answer
    assert np.array_equal(relaxer.relax(np.hstack([pose, pose])[:, :3]), want)
    lists = relaxer.relax(pose.tolist())  # plain lists are taken as float64
    assert lists.dtype == np.float64 and np.max(np.abs(lists - want)) <= 1e-6
    assert relaxer.point_count == len(rest)


def test_errors_are_value_errors_with_core_message(mesh):
    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts, indices, rest)
    with pytest.raises(ValueError, match=r"^pose has 2 points but the topology has 49$"):
        relaxer.relax(pose[:2])
    with pytest.raises(ValueError, match=r"^setting step = 0 is invalid: must lie in \(0, 1\]$"):
        relaxer.relax(pose, step=0.0)
    with pytest.raises(ValueError, match=r"^mask has 2 points but the topology has 49$"):
        relaxer.relax(pose, mask=[1.0, 1.0])
    with pytest.raises(ValueError, match=r"^mask value 2 at vertex 0 is outside \[0, 1\]$"):
        relaxer.relax(pose, mask=np.full(49, 2.0))
    bad = pose.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"^pose point 3 is not finite"):
        relaxer.relax(bad)
    with pytest.raises(ValueError, match=r"^faceVertexCounts sum to 4 but faceVertexIndices has 3 entries$"):
        patchrelax.Relaxer([4], [0, 1, 2], rest)
    with pytest.raises(ValueError, match=r"^face 0 corner 2 refers to point 99"):
        patchrelax.Relaxer([3], [0, 1, 99], rest)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        relaxer.relax(pose[:, :2])
    with pytest.raises(ValueError, match="rotation_mode must be one of"):
        relaxer.relax(pose, rotation_mode="spin")
    with pytest.raises(TypeError, match="unknown setting"):
        patchrelax.Relaxer(counts, indices, rest, iteratons=3)
