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
    stats = relaxer.stats  # the defaults: a frame stops at the tolerance, the cap is 200
    assert stats["converged"] and 1 < stats["iterations"] <= 200, stats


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
    with pytest.raises(ValueError, match=r"^setting step = 0 is invalid: must lie in \(0, 0\.9\]$"):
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


@pytest.mark.parametrize(
    "bad",
    [
        np.int64(2**32 + 15),
        np.uint64(2**63),
        np.int64(-(2**31) - 1),
    ],
)
def test_indices_outside_int32_are_refused_naming_the_first(mesh, bad):
    """int64/uint64 indices used to wrap silently (2**32 + 15 became 15): a wrong topology with no error."""
    counts, indices, rest, _ = mesh
    wide = indices.astype(type(bad))
    wide[5] = bad
    wide[9] = bad
    with pytest.raises(ValueError, match=rf"^indices\[5\] = {int(bad)} is outside int32"):
        patchrelax.Relaxer(counts, wide, rest)
    as_list = indices.tolist()
    as_list[7] = int(bad)
    with pytest.raises(ValueError, match=r"^indices\[7\] = "):
        patchrelax.Relaxer(counts, as_list, rest)
    big_counts = counts.astype(np.int64)
    big_counts[0] = 2**32 + 4
    with pytest.raises(ValueError, match=r"^counts\[0\] = 4294967300 is outside int32"):
        patchrelax.Relaxer(big_counts, indices, rest)


def test_python_ints_beyond_int64_are_refused(mesh):
    counts, indices, rest, _ = mesh
    as_list = indices.tolist()
    as_list[3] = 2**70
    with pytest.raises(ValueError, match=r"^indices\[3\] = 1180591620717411303424 is outside int32"):
        patchrelax.Relaxer(counts, as_list, rest)


def test_float_indices_are_refused(mesh):
    """A float index of 14.7 used to become 14."""
    counts, indices, rest, _ = mesh
    floats = indices.astype(np.float64)
    floats[2] = 14.7
    with pytest.raises(ValueError, match=r"^indices must be an array of integers, got dtype float64; e\.g\. indices\[2\] = "):
        patchrelax.Relaxer(counts, floats, rest)
    with pytest.raises(ValueError, match=r"^indices must be an array of integers, got dtype float64"):
        patchrelax.Relaxer(counts, indices.astype(np.float64), rest)  # integral floats too: no silent cast
    as_list = indices.tolist()
    as_list[4] = 14.7
    with pytest.raises(ValueError, match=r"^indices\[4\] = 14\.7 is not an integer$"):
        patchrelax.Relaxer(counts, as_list, rest)
    with pytest.raises(ValueError, match=r"^counts must be a 1-D array of integers, got shape"):
        patchrelax.Relaxer(counts.reshape(-1, 1), indices, rest)
    # Every integer dtype within range is fine and gives the same relaxer.
    want = patchrelax.Relaxer(counts, indices, rest).relax(mesh[3])
    for dtype in (np.int8, np.int16, np.int64, np.uint16, np.uint32, np.uint64):
        if np.iinfo(dtype).max < indices.max():
            continue
        got = patchrelax.Relaxer(counts.astype(dtype), indices.astype(dtype), rest).relax(mesh[3])
        assert np.array_equal(got, want), dtype


def test_two_dimensional_mask_gets_a_clear_message(mesh):
    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts, indices, rest)
    with pytest.raises(ValueError, match=r"^mask must be a 1-D array with one value per point, got an array of shape \[49, 1\]$"):
        relaxer.relax(pose, mask=np.ones((49, 1)))
    with pytest.raises(ValueError, match=r"^mask must be a 1-D array"):
        patchrelax.Relaxer(counts, indices, rest, mask=np.ones((7, 7)))


def test_one_relaxer_from_several_threads(mesh):
    """Used to raise 'Already borrowed' when a second thread called relax while the first ran."""
    from concurrent.futures import ThreadPoolExecutor

    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts, indices, rest, iterations=200, tolerance=None)
    frames = [pose + np.float32(0.01 * k) * rest[:, [1, 2, 0]] for k in range(8)]
    want = [patchrelax.Relaxer(counts, indices, rest, iterations=200, tolerance=None).relax(f) for f in frames]
    with ThreadPoolExecutor(max_workers=4) as pool:
        got = list(pool.map(relaxer.relax, frames * 3))
    for k, g in enumerate(got):
        assert np.array_equal(g, want[k % len(frames)]), k
    assert relaxer.stats["iterations"] == 200


def test_ctrl_c_interrupts_a_long_relax():
    """Relaxer.relax used to hold the caller until the whole run ended; now Ctrl-C raises KeyboardInterrupt."""
    import _thread
    import threading
    import time

    n = 120
    jj, ii = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    rest = np.stack([ii.ravel(), jj.ravel(), np.zeros(n * n)], axis=1).astype(np.float32)
    counts = np.full((n - 1) ** 2, 4, dtype=np.int32)
    a = (jj[:-1, :-1] * n + ii[:-1, :-1]).ravel()
    indices = np.stack([a, a + 1, a + n + 1, a + n], axis=1).ravel().astype(np.int32)
    pose = rest + np.random.default_rng(3).normal(0, 0.1, rest.shape).astype(np.float32)
    # Every iteration runs (no tolerance stop), so the run's length is known.
    relaxer = patchrelax.Relaxer(counts, indices, rest, tolerance=None)
    start = time.monotonic()
    relaxer.relax(pose, iterations=20)
    per_iteration = (time.monotonic() - start) / 20
    iterations = int(4.0 / max(per_iteration, 1e-6))  # about 4 s uninterrupted
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        relaxer.relax(pose, iterations=iterations)
    elapsed = time.monotonic() - start
    assert elapsed < 2.0, f"KeyboardInterrupt came after {elapsed:.1f} s of an ~4 s run"
    # The relaxer still works (the next call waits for the abandoned run to finish).
    assert relaxer.relax(pose, iterations=2).shape == pose.shape


def test_new_options_are_keywords_with_the_core_names(mesh):
    """The stabilisation switches and the options beyond the talk reach the core by keyword, show in `settings`, and bad values are refused."""
    counts, indices, rest, pose = mesh
    relaxer = patchrelax.Relaxer(counts, indices, rest, acceleration="off", max_face_turn=45.0, pass_band=0.0)
    s = relaxer.settings
    assert (s["acceleration"], s["max_face_turn"], s["weld_seams"], s["divergence_guard"]) == ("off", 45.0, True, True)
    assert "diverged" in (relaxer.relax(pose), relaxer.stats)[1]
    plain = patchrelax.Relaxer(counts, indices, rest).relax(pose)
    assert np.max(np.abs(relaxer.relax(pose) - plain)) > 1e-6  # the options change the result
    with pytest.raises(ValueError, match="acceleration must be one of"):
        patchrelax.Relaxer(counts, indices, rest, acceleration="fast")
    with pytest.raises(ValueError, match="passBand"):
        relaxer.relax(pose, pass_band=1.5)


def test_every_keyword_of_the_settings_table_reaches_the_relaxer(mesh):
    """The keywords are the core settings table's (patchrelax.SETTINGS): each is accepted, shown by `settings` with
    the value given, and 0 or None is off for the optional numbers."""
    counts, indices, rest, _ = mesh
    defaults = patchrelax.Relaxer(counts, indices, rest).settings
    assert set(defaults) == {kw for kw, _, _ in patchrelax.SETTINGS} | {"mask"}
    for kw, kind, names in patchrelax.SETTINGS:
        if kw == "literal":
            continue
        value = {"count": 3, "number": 0.05, "bool": not defaults[kw],
                 "name": next((n for n in names if n != defaults[kw]), None)}[kind]
        assert patchrelax.Relaxer(counts, indices, rest, **{kw: value}).settings[kw] == value, kw
    assert patchrelax.Relaxer(counts, indices, rest, literal=True).settings["literal"] is True
    for kw in ("tolerance", "max_face_turn"):
        for off in (0, 0.0, None):
            assert patchrelax.Relaxer(counts, indices, rest, **{kw: off}).settings[kw] is None, (kw, off)


def test_literal_keyword_is_the_talks_method(mesh):
    """`literal=True` starts from the talk's method, as the CLI's --literal and C++'s `literal`; other keywords apply
    on top of it."""
    counts, indices, rest, pose = mesh
    s = patchrelax.Relaxer(counts, indices, rest, literal=True).settings
    assert (s["transfer"], s["hold_rigid"], s["acceleration"], s["iterations"], s["tolerance"]) == (
        "offset", False, "off", 20, None)
    assert (s["anchor"], s["surface_mode"], s["boundary_weights"], s["rotation_smoothing"]) == (
        "first", "lift", "halfdisk", False)
    on_top = patchrelax.Relaxer(counts, indices, rest, literal=True, rotation_smoothing=True).settings
    assert on_top["rotation_smoothing"] and on_top["anchor"] == "first"
    defaults = patchrelax.Relaxer(counts, indices, rest).settings
    assert (defaults["transfer"], defaults["hold_rigid"], defaults["acceleration"]) == ("spokes", True, "auto")
    literal = patchrelax.Relaxer(counts, indices, rest, literal=True)
    assert np.max(np.abs(literal.relax(pose) - patchrelax.Relaxer(counts, indices, rest).relax(pose))) > 1e-6
    with pytest.raises(TypeError, match="literal"):
        literal.relax(pose, literal=False)
