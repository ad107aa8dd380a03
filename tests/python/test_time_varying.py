"""Settings that vary over time, checked with Pixar's USD: a time-sampled mask primvar is read at each frame, and
`patchRelax:envelope` (time-sampled) / `--envelope` blend each frame's result with its input."""

import json

import numpy as np
import pytest
from conftest import as_np, open_prim
from pxr import Sdf, Usd, UsdGeom
from test_cli import assert_fails, assert_points_equal, expected_points, out_samples, relax, settings_scene

GRID = "/Root/grid"


def author(src, fn):
    stage = Usd.Stage.Open(str(src))
    fn(stage.GetPrimAtPath(GRID))
    stage.Save()


def envelope_attr(prim):
    return prim.CreateAttribute("patchRelax:envelope", Sdf.ValueTypeNames.Double, custom=False)


def test_time_sampled_mask_is_read_per_frame(cli, tmp_path, out_dir):
    early = np.where(np.arange(25) < 10, 0.0, 1.0).astype(np.float32)  # t=1: the first 10 vertices held
    late = np.where(np.arange(25) >= 15, 0.0, 0.6).astype(np.float32)  # t=2: the last 10 held, others 0.6
    src = settings_scene(tmp_path, iterations=3, maskPrimvar="relaxMask")

    def masks(prim):
        pv = UsdGeom.PrimvarsAPI(prim).CreatePrimvar("relaxMask", Sdf.ValueTypeNames.FloatArray,
                                                     UsdGeom.Tokens.vertex)
        pv.Set(early.tolist(), 1.0)
        pv.Set(late.tolist(), 2.0)
    author(src, masks)
    layer = relax(cli, src, out_dir / "o.usda")
    prim = open_prim(src, GRID)
    got = {t: as_np(v) for t, v in out_samples(layer, GRID).items()}
    for t, mask in ((1.0, early), (2.0, late)):
        assert_points_equal(got[t], expected_points(cli, prim, t, mask=mask.tolist()))
        pose = as_np(prim.GetAttribute("points").Get(t))
        held = mask == 0
        np.testing.assert_array_equal(got[t][held], pose[held])
        assert not np.allclose(got[t][~held], pose[~held])
    # Frame 2 did not reuse frame 1's mask.
    wrong = expected_points(cli, prim, 2.0, mask=early.tolist())
    assert not np.allclose(got[2.0], wrong, atol=1e-4)


def test_time_sampled_envelope_blends_each_frame(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)

    def envelope(prim):
        attr = envelope_attr(prim)
        attr.Set(0.0, 1.0)
        attr.Set(0.5, 2.0)
    author(src, envelope)
    report = out_dir / "r.json"
    layer = relax(cli, src, out_dir / "o.usda", "--report", report)
    prim = open_prim(src, GRID)
    got = {t: as_np(v) for t, v in out_samples(layer, GRID).items()}
    pose1 = as_np(prim.GetAttribute("points").Get(1.0))
    np.testing.assert_array_equal(got[1.0], pose1)  # envelope 0: the input, exactly
    pose2 = as_np(prim.GetAttribute("points").Get(2.0)).astype(np.float64)
    full = expected_points(cli, prim, 2.0).astype(np.float64)
    assert not np.allclose(full, pose2, atol=1e-3)
    np.testing.assert_allclose(got[2.0], pose2 + 0.5 * (full - pose2), atol=1e-5)
    frames = json.loads(report.read_text())["prims"][0]["stats"]
    assert [(f["time"], f["envelope"]) for f in frames] == [(1.0, 0.0), (2.0, 0.5)]
    assert all(f["iterations"] == 3 and f["lastStep"] > 0 for f in frames)


def test_envelope_flag_overrides_the_schema_even_a_bad_one(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)

    def envelope(prim):
        attr = envelope_attr(prim)
        attr.Set(1.5, 1.0)  # out of range: refused unless the flag overrides it
        attr.Set(0.0, 2.0)
    author(src, envelope)
    layer = relax(cli, src, out_dir / "o.usda", "--envelope", 0.25)
    prim = open_prim(src, GRID)
    for t, v in out_samples(layer, GRID).items():
        pose = as_np(prim.GetAttribute("points").Get(t)).astype(np.float64)
        full = expected_points(cli, prim, t).astype(np.float64)
        np.testing.assert_allclose(as_np(v), pose + 0.25 * (full - pose), atol=1e-5)


def test_bad_schema_envelope_names_prim_attribute_and_time(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)

    def envelope(prim):
        attr = envelope_attr(prim)
        attr.Set(1.0, 1.0)
        attr.Set(1.5, 2.0)
    author(src, envelope)
    out = out_dir / "o.usda"
    r = cli.run("relax", src, "-o", out)
    assert_fails(r, out, GRID, "patchRelax:envelope", "1.5", "outside [0, 1]", "time 2")


@pytest.mark.parametrize("value", ["nan", "1.01", "-0.5", "x"])
def test_bad_envelope_flag_refused(cli, tmp_path, out_dir, value):
    src = settings_scene(tmp_path, iterations=3)
    out = out_dir / "o.usda"
    r = cli.run("relax", src, "-o", out, "--envelope", value)
    assert r.returncode == 2, r.stderr
    first = r.stderr.splitlines()[0]  # clap's usage error: the reason, then its "--help" hint
    assert "--envelope" in first and ("outside [0, 1]" in first or "not a number" in first), first
    assert not out.exists() and not list(out_dir.iterdir())


# ---------------------------------------------------------------- flags override bad schema values


def test_flags_override_bad_schema_values(cli, tmp_path, out_dir):
    """A bad authored value is an error only when it is used: the flag that replaces it wins."""
    src = settings_scene(tmp_path, iterations=3, rotationMode="sideways")

    def more(prim):
        prim.GetAttribute("patchRelax:layout").Set("nowhere")
        prim.CreateRelationship("patchRelax:restPrim", custom=False).SetTargets(["/Root/a", "/Root/b"])
        envelope_attr(prim).Set(7.0)
    author(src, more)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out), out, "patchRelax:rotationMode", "sideways")
    assert_fails(cli.run("relax", src, "-o", out, "--rotation-mode", "fit"), out, "patchRelax:layout", "nowhere")
    layer = relax(cli, src, out, "--rotation-mode", "fit", "--rest-current", "--envelope", 1)
    prim = open_prim(src, GRID)
    got = out_samples(layer, GRID)
    for t in (1.0, 2.0):
        assert_points_equal(as_np(got[t]), expected_points(cli, prim, t, layout="current", rotationMode="fit"))


# ---------------------------------------------------------------- tolerance


@pytest.mark.parametrize("how", ["schema", "flag"])
def test_tolerance_stops_early_and_the_report_says_when(cli, tmp_path, out_dir, how):
    # Plain smoothing settles; the modeling fallback's pass band keeps stepping (λ|μ pairs), so it is switched off.
    src = settings_scene(tmp_path, iterations=400, passBand=0.0, **({"tolerance": 1e-3} if how == "schema" else {}))
    report = out_dir / "r.json"
    flags = ["--tolerance", "1e-3"] if how == "flag" else []
    layer = relax(cli, src, out_dir / "o.usda", "--report", report, *flags)
    data = json.loads(report.read_text())["prims"][0]
    assert data["settings"]["tolerance"] == 1e-3
    prim = open_prim(src, GRID)
    got = out_samples(layer, GRID)
    for frame in data["stats"]:
        assert frame["converged"] and frame["lastStep"] <= 1e-3 and 1 < frame["iterations"] < 400, frame
        # Stopping after k iterations is running k iterations.
        want = expected_points(cli, prim, frame["time"], iterations=frame["iterations"])
        assert_points_equal(as_np(got[frame["time"]]), want)


def test_without_tolerance_every_iteration_runs(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=7)
    report = out_dir / "r.json"
    relax(cli, src, out_dir / "o.usda", "--report", report)
    frames = json.loads(report.read_text())["prims"][0]["stats"]
    assert [(f["iterations"], f["converged"]) for f in frames] == [(7, False), (7, False)]


def test_negative_tolerance_refused(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out, "--tolerance", "-1"), out, "tolerance", GRID)


def test_envelope_samples_spelled_as_whole_numbers_interpolate(cli, tmp_path, out_dir):
    # pxr writes the double samples 0.0 and 1.0 as `0` and `1`; they must interpolate like `0.0` and `1.0` do.
    src = settings_scene(tmp_path, iterations=3)

    def envelope(prim):
        attr = envelope_attr(prim)
        attr.Set(0.0, 0.0)
        attr.Set(1.0, 4.0)
    author(src, envelope)
    assert "0: 0," in src.read_text() and "4: 1," in src.read_text()  # pxr's spelling, no decimal point
    report = out_dir / "r.json"
    relax(cli, src, out_dir / "o.usda", "--report", report)
    attr = open_prim(src, GRID).GetAttribute("patchRelax:envelope")
    frames = json.loads(report.read_text())["prims"][0]["stats"]
    assert [(f["time"], f["envelope"]) for f in frames] == [(t, attr.Get(t)) for t in (1.0, 2.0)]
    assert [f["envelope"] for f in frames] == [0.25, 0.5]


@pytest.mark.parametrize("samples, time", [({1.0: float("nan"), 2.0: 0.5}, "time 1"),
                                           ({1.0: 0.5, 2.0: float("nan")}, "time 2")])
def test_nan_envelope_sample_names_its_time(cli, tmp_path, out_dir, samples, time):
    # A crate file holds the NaN as a double (Pixar's text format spells it `nan`); the earliest sample is also
    # the envelope's value outside the sampled frames, and was refused without a time.
    src = settings_scene(tmp_path, iterations=3)

    def envelope(prim):
        attr = envelope_attr(prim)
        for t, v in samples.items():
            attr.Set(v, t)
    author(src, envelope)
    crate = tmp_path / "s.usdc"
    assert Sdf.Layer.FindOrOpen(str(src)).Export(str(crate))
    out = out_dir / "o.usda"
    r = cli.run("relax", crate, "-o", out)
    assert_fails(r, out, GRID, "patchRelax:envelope", "NaN", "outside [0, 1]", time)
