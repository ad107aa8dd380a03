"""The patchrelax CLI contract, checked with Pixar's USD.

Expected points come from `patchrelax core` (the relaxation without USD) fed with what pxr composes:
topology, the pose at each stage time, the rest chosen by the layout, and the composed settings.
"""

import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import (
    API, MESHES, REPO, as_np, build_simple, define_mesh, grid_pose, grid_rest,
    grid_topology, hashes, open_prim, vec3f,
)
from pxr import Sdf, Usd, UsdGeom

CORE_SETTINGS = ("iterations", "alpha", "surfaceBlend", "step", "pinBoundary", "rotationMode")
LAYER_METADATA = ("timeCodesPerSecond", "framesPerSecond", "startTimeCode", "endTimeCode", "upAxis",
                  "metersPerUnit")
FLAGS = {"iterations": "--iterations", "alpha": "--alpha", "surfaceBlend": "--surface-blend",
         "step": "--step", "rotationMode": "--rotation-mode"}


# ---------------------------------------------------------------- oracle: what the output must hold


def setting(prim, name):
    """A PatchRelaxAPI setting as pxr composes it, or the schema's fallback where nothing is authored
    (also for a mesh without the API, which the CLI relaxes with fallbacks and flags)."""
    value = prim.GetAttribute(f"patchRelax:{name}").Get()
    if value is None:
        schema = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(API)
        value = schema.GetAttributeFallbackValue(f"patchRelax:{name}")
    return value


def rest_points(prim, layout, rest_prim=None, rest_time=None, rest_attr=None):
    """The rest for `prim` by the schema's layout rules (None for "current": the pose itself);
    the keyword arguments stand for the CLI's --rest-* flags."""
    points = prim.GetAttribute("points")
    if layout == "current":
        return None
    if layout == "restPrim":
        target = rest_prim or prim.GetRelationship("patchRelax:restPrim").GetTargets()[0]
        return as_np(prim.GetStage().GetPrimAtPath(target).GetAttribute("points").Get())
    if layout == "restTime":
        t = rest_time if rest_time is not None else setting(prim, "restTime")
        return as_np(points.Get(points.GetTimeSamples()[0] if t is None else t))
    if layout == "restAttr":
        return as_np(prim.GetAttribute(rest_attr or setting(prim, "restAttr")).Get())
    raise AssertionError(f"unknown layout {layout}")


def expected_points(cli, prim, time, rest=None, layout=None, mask=None, **overrides):
    """What `relax` must write for `prim` at stage `time` (None: the default value): `core` on the
    composed topology and pose, with the given rest (or the one `layout`/the schema's layout picks)
    and the composed settings updated by `overrides`."""
    mesh = UsdGeom.Mesh(prim)
    pose = as_np(mesh.GetPointsAttr().Get(Usd.TimeCode.Default() if time is None else time))
    if rest is None:
        rest = rest_points(prim, layout or setting(prim, "layout"))
    settings = {n: setting(prim, n) for n in CORE_SETTINGS}
    settings.update(modeling_fallbacks(prim, layout or setting(prim, "layout"), {**settings, **overrides}))
    settings.update(overrides)
    return cli.core(mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get(),
                    pose if rest is None else rest, pose, mask=mask, **settings)


# Modeling mode's fallbacks (crates/patchrelax-usd/src/schema.rs MODELING) for what is neither authored nor a flag.
MODELING_FALLBACKS = {"iterations": 20, "tolerance": None, "passBand": 0.05, "layoutPrefilter": 20}


def modeling_fallbacks(prim, layout, settings):
    """The settings layout "current" changes: its fallbacks where `prim` authors nothing (pass band and prefilter
    only at alpha 0)."""
    if layout != "current":
        return {}
    names = ["iterations", "tolerance"] + (["passBand", "layoutPrefilter"] if settings.get("alpha") == 0.0 else [])
    return {n: MODELING_FALLBACKS[n] for n in names if not prim.GetAttribute(f"patchRelax:{n}").HasAuthoredValue()}


def assert_points_equal(got, want):
    """Exact to float32, or within 1e-6 relative to the mesh's size."""
    assert got is not None and got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * float(np.abs(want).max()))


def out_samples(layer, prim_path, name="points"):
    """{time: value} of an attribute's time samples in one layer (no composition)."""
    path = Sdf.Path(prim_path).AppendProperty(name)
    return {t: layer.QueryTimeSample(path, t) for t in layer.ListTimeSamplesForPath(path)}


def relax(cli, src, out, *flags):
    cli.ok("relax", src, "-o", out, *flags)
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    assert layer is not None, f"pxr cannot open {out}"
    return layer


def assert_fails(result, out, *names):
    """Non-zero exit, a one-line message naming each of `names`, and no output file left behind."""
    assert result.returncode != 0, f"expected failure, got exit 0\n{result.stdout}"
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected a one-line message, got:\n{result.stderr}"
    for name in names:
        assert str(name) in lines[0], f"message does not name {name!r}: {lines[0]}"
    out = Path(out)
    assert not out.exists(), f"{out} was left behind"
    if out.parent.is_dir():  # the tests' output folders start empty: no temporary files either
        leftovers = [p.name for p in out.parent.iterdir()]
        assert not leftovers, f"files left behind: {leftovers}"


# ---------------------------------------------------------------- composition, times, values


def test_output_and_preview_open_and_compose(cli, shot, out_dir):
    out, preview = out_dir / "relaxed.usda", out_dir / "preview" / "shot_preview.usda"
    preview.parent.mkdir()
    relax(cli, shot.shot, out, "--preview", preview)
    assert Usd.Stage.Open(str(out)) is not None

    layer = Sdf.Layer.FindOrOpen(str(preview))
    subs = list(layer.subLayerPaths)
    assert len(subs) == 2 and not any(os.path.isabs(p) for p in subs), subs
    resolved = [(preview.parent / p).resolve() for p in subs]
    assert resolved == [out.resolve(), shot.shot.resolve()]

    stage = Usd.Stage.Open(str(preview))
    assert not stage.GetCompositionErrors()
    assert stage.GetPrimAtPath(shot.prop).IsA(UsdGeom.Mesh)  # the input shows through
    relaxed = Sdf.Layer.FindOrOpen(str(out))
    for path, times in ((shot.grid, shot.grid_times), (shot.extra, shot.extra_times)):
        attr = stage.GetPrimAtPath(path).GetAttribute("points")
        assert attr.GetTimeSamples() == times
        samples = out_samples(relaxed, path)
        for t in times:
            assert_points_equal(as_np(attr.Get(t)), as_np(samples[t]))


def test_output_prims_are_overs(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    for path in (shot.grid, shot.extra):
        spec = layer.GetPrimAtPath(path)
        assert spec is not None, f"no spec for {path}"
        p = Sdf.Path(path)
        while p != Sdf.Path.absoluteRootPath:
            assert layer.GetPrimAtPath(p).specifier == Sdf.SpecifierOver, p
            p = p.GetParentPath()
        attr = spec.attributes["points"]
        assert attr.typeName == Sdf.ValueTypeNames.Point3fArray and not attr.custom


def test_sample_times_honour_reference_layer_offset_and_scale(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    assert sorted(out_samples(layer, shot.grid)) == shot.grid_times  # 10 + 2 * (1, 2, 3)


def test_sample_times_honour_sublayer_offset(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    assert sorted(out_samples(layer, shot.extra)) == shot.extra_times  # 20 + (1, 2, 3)


@pytest.mark.parametrize("which", ["grid", "extra"])
def test_every_output_sample_equals_core_result(cli, shot, out_dir, which):
    # grid: rest prim from another file through a relationship, iterations from a sublayer (4);
    # extra: layout restTime without a restTime, i.e. the earliest sample is the rest.
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    stage = Usd.Stage.Open(str(shot.shot))
    path, times = getattr(shot, which), getattr(shot, f"{which}_times")
    prim = stage.GetPrimAtPath(path)
    samples = out_samples(layer, path)
    for t in times:
        want = expected_points(cli, prim, t)
        assert not np.allclose(want, as_np(prim.GetAttribute("points").Get(t))), "test pose too easy"
        assert_points_equal(as_np(samples[t]), want)


def test_extent_matches_points(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    for path in (shot.grid, shot.extra):
        points, extents = out_samples(layer, path), out_samples(layer, path, "extent")
        assert sorted(extents) == sorted(points)
        for t, p in points.items():
            p = as_np(p)
            np.testing.assert_array_equal(as_np(extents[t]), np.stack([p.min(0), p.max(0)]))


def test_default_written_when_input_has_no_samples(cli, tmp_path, out_dir):
    src = build_simple(tmp_path / "still.usda", points=grid_pose(grid_rest(), 3), layout="current",
                       alpha=0.0, iterations=3)
    layer = relax(cli, src, out_dir / "o.usda")
    spec = layer.GetAttributeAtPath("/Root/grid.points")
    assert not out_samples(layer, "/Root/grid")
    prim = open_prim(src, "/Root/grid")
    assert_points_equal(as_np(spec.default), expected_points(cli, prim, None))
    extent = as_np(layer.GetAttributeAtPath("/Root/grid.extent").default)
    p = as_np(spec.default)
    np.testing.assert_array_equal(extent, np.stack([p.min(0), p.max(0)]))


def test_layer_metadata_copied(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    src = Sdf.Layer.FindOrOpen(str(shot.shot))
    for key in LAYER_METADATA:
        assert src.pseudoRoot.HasInfo(key), key
        assert layer.pseudoRoot.GetInfo(key) == src.pseudoRoot.GetInfo(key), key


def test_custom_layer_data_records_version_and_settings(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    data = layer.customLayerData
    text = json.dumps(data, default=str)
    assert re.search(r"\d+\.\d+\.\d+", text), f"no tool version in customLayerData: {text}"
    assert shot.grid in text and shot.extra in text, text
    assert "iterations" in text, text


# ---------------------------------------------------------------- selection and untouched inputs


def test_unselected_prims_and_input_files_untouched(cli, shot, out_dir):
    before = hashes(shot.inputs)
    layer = relax(cli, shot.shot, out_dir / "o.usda", "--prim", shot.grid,
                  "--preview", out_dir / "p.usda", "--report", out_dir / "r.json")
    assert hashes(shot.inputs) == before
    assert layer.GetPrimAtPath(shot.grid) is not None
    for path in (shot.extra, shot.prop, shot.rest_prim):
        spec = layer.GetPrimAtPath(path)
        assert spec is None or not spec.properties, f"unselected {path} was written"


def test_without_prim_every_api_mesh_is_relaxed(cli, shot, out_dir):
    layer = relax(cli, shot.shot, out_dir / "o.usda")
    assert out_samples(layer, shot.grid) and out_samples(layer, shot.extra)
    for path in (shot.prop, shot.rest_prim):  # meshes without PatchRelaxAPI
        assert layer.GetAttributeAtPath(f"{path}.points") is None


def test_without_api_meshes_error_lists_meshes(cli, tmp_path, out_dir):
    src = tmp_path / "plain.usda"
    s = Usd.Stage.CreateNew(str(src))
    define_mesh(s, "/A/one", points=grid_rest())
    define_mesh(s, "/B/two", points=grid_rest())
    s.Save()
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out), out, "/A/one", "/B/two")


# ---------------------------------------------------------------- settings: schema and flags


def settings_scene(tmp_path, name="s.usda", **settings):
    rest = grid_rest()
    return build_simple(tmp_path / name, samples={1: grid_pose(rest, 2), 2: grid_pose(rest, 4)},
                        layout="current", alpha=0.0, **settings)


def relaxed_and_expected(cli, src, out, *flags, **overrides):
    layer = relax(cli, src, out, *flags)
    prim = open_prim(src, "/Root/grid")
    got = {t: as_np(v) for t, v in out_samples(layer, "/Root/grid").items()}
    want = {t: expected_points(cli, prim, t, **overrides) for t in (1.0, 2.0)}
    assert sorted(got) == sorted(want)
    return got, want


def test_schema_iterations_change_output(cli, tmp_path, out_dir):
    few = relaxed_and_expected(cli, settings_scene(tmp_path, "a.usda", iterations=1), out_dir / "a.usda")
    many = relaxed_and_expected(cli, settings_scene(tmp_path, "b.usda", iterations=6), out_dir / "b.usda")
    for got, want in (few, many):
        for t in want:
            assert_points_equal(got[t], want[t])
    assert not np.allclose(few[0][1.0], many[0][1.0])


def test_schema_settings_drive_result(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3, surfaceBlend=0.5, step=0.4, pinBoundary=True,
                         rotationMode="fit")
    got, want = relaxed_and_expected(cli, src, out_dir / "o.usda")
    for t in want:
        assert_points_equal(got[t], want[t])
    boundary = [i for i in range(25) if i % 5 in (0, 4) or i // 5 in (0, 4)]
    pose = as_np(open_prim(src, "/Root/grid").GetAttribute("points").Get(1))
    np.testing.assert_array_equal(got[1.0][boundary], pose[boundary])  # pinned


def test_flags_override_schema_settings(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=2, step=0.5, rotationMode="frames")
    flags = {"iterations": 5, "alpha": 0.25, "surfaceBlend": 0.3, "step": 0.35, "rotationMode": "fit"}
    args = [x for k, v in flags.items() for x in (FLAGS[k], v)] + ["--pin-boundary"]
    got, want = relaxed_and_expected(cli, src, out_dir / "o.usda", *args, pinBoundary=True, **flags)
    for t in want:
        assert_points_equal(got[t], want[t])


def test_iterations_flag_overrides_schema(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=2)
    got, want = relaxed_and_expected(cli, src, out_dir / "o.usda", "--iterations", 5, iterations=5)
    for t in want:
        assert_points_equal(got[t], want[t])


@pytest.mark.parametrize("how", ["flag", "schema"])
def test_mask_primvar_scales_motion(cli, tmp_path, out_dir, how):
    mask = np.where(np.arange(25) < 10, 0.0, np.linspace(0.2, 1.0, 25)).astype(np.float32)
    src = settings_scene(tmp_path, iterations=3, **({"maskPrimvar": "relaxMask"} if how == "schema" else {}))
    s = Usd.Stage.Open(str(src))
    pv = UsdGeom.PrimvarsAPI(s.GetPrimAtPath("/Root/grid")).CreatePrimvar(
        "relaxMask", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.vertex)
    pv.Set(mask.tolist())
    s.Save()
    flags = ["--mask-primvar", "relaxMask"] if how == "flag" else []
    got, want = relaxed_and_expected(cli, src, out_dir / "o.usda", *flags, mask=mask.tolist())
    pose = as_np(s.GetPrimAtPath("/Root/grid").GetAttribute("points").Get(1))
    for t in want:
        assert_points_equal(got[t], want[t])
    np.testing.assert_array_equal(got[1.0][:10], pose[:10])  # mask 0 never moves


def test_threads_do_not_change_result(cli, shot, out_dir):
    one = relax(cli, shot.shot, out_dir / "t1.usda", "--threads", 1)
    two = relax(cli, shot.shot, out_dir / "t2.usda", "--threads", 2)
    for path in (shot.grid, shot.extra):
        a, b = out_samples(one, path), out_samples(two, path)
        assert sorted(a) == sorted(b)
        for t in a:
            np.testing.assert_array_equal(as_np(a[t]), as_np(b[t]))


def test_frames_range_relaxes_only_those_frames(cli, shot, out_dir):
    out, preview = out_dir / "o.usda", out_dir / "p.usda"
    relax(cli, shot.shot, out, "--prim", shot.grid, "--frames", "12:14", "--preview", preview)
    src = open_prim(shot.shot, shot.grid)
    composed = open_prim(preview, shot.grid).GetAttribute("points")
    for t in (12.0, 14.0):
        assert_points_equal(as_np(composed.Get(t)), expected_points(cli, src, t))
    # Outside the range the preview shows the input pose (not a held relaxed sample).
    np.testing.assert_array_equal(as_np(composed.Get(16.0)), as_np(src.GetAttribute("points").Get(16.0)))


def test_report_is_json_naming_prims(cli, shot, out_dir):
    report = out_dir / "r.json"
    relax(cli, shot.shot, out_dir / "o.usda", "--report", report)
    text = report.read_text()
    json.loads(text)
    assert shot.grid in text and shot.extra in text


# ---------------------------------------------------------------- rest sources by flag


def rest_scene(tmp_path):
    """/Root/grid (samples 1..3, primvars:rest, no PatchRelaxAPI) and a rest mesh /Root/restMesh."""
    rest = grid_rest()
    src = build_simple(tmp_path / "rest_src.usda", samples={k: grid_pose(rest, k) for k in (1, 2, 3)},
                       api=False)
    s = Usd.Stage.Open(str(src))
    prim = s.GetPrimAtPath("/Root/grid")
    UsdGeom.PrimvarsAPI(prim).CreatePrimvar(
        "rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex).Set(vec3f(rest * 1.1))
    define_mesh(s, "/Root/restMesh", points=rest)
    s.Save()
    return src


@pytest.mark.parametrize("flags,layout,kw", [
    (["--rest-prim", "/Root/restMesh"], "restPrim", {"rest_prim": "/Root/restMesh"}),
    (["--rest-time", "2"], "restTime", {"rest_time": 2.0}),
    (["--rest-attr", "primvars:rest"], "restAttr", {"rest_attr": "primvars:rest"}),
    (["--rest-current", "--alpha", "0"], "current", {}),
], ids=["rest-prim", "rest-time", "rest-attr", "rest-current"])
def test_rest_flags_choose_the_rest(cli, tmp_path, out_dir, flags, layout, kw):
    src = rest_scene(tmp_path)
    layer = relax(cli, src, out_dir / "o.usda", "--prim", "/Root/grid", "--iterations", 3, *flags)
    prim = open_prim(src, "/Root/grid")
    rest = rest_points(prim, layout, **kw)
    extra = {"alpha": 0.0} if layout == "current" else {}
    samples = out_samples(layer, "/Root/grid")
    assert sorted(samples) == [1.0, 2.0, 3.0]
    for t, got in samples.items():
        want = expected_points(cli, prim, t, rest=rest, layout=layout, iterations=3, **extra)
        assert_points_equal(as_np(got), want)


# ---------------------------------------------------------------- refused output and bad input


def test_usdz_output_refused_and_no_file(cli, shot, out_dir):
    # .usdc output is written (tests/python/test_usdc.py); a .usdz package cannot be.
    out = out_dir / "o.usdz"
    assert_fails(cli.run("relax", shot.shot, "-o", out), out, "o.usdz", "zip", ".usdc")
    assert list(out_dir.iterdir()) == []


def test_missing_input_file(cli, tmp_path, out_dir):
    src, out = tmp_path / "nope.usda", out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out), out, "nope.usda")


@pytest.mark.parametrize("name,data", [
    ("broken.usda", b'#usda 1.0\ndef Mesh "m" {\n    point3f[] points = [(1, 2, \n'),
    ("broken.usdc", b"PXR-USDC" + bytes(range(256)) * 4),
])
def test_corrupt_layer(cli, tmp_path, out_dir, name, data):
    src, out = tmp_path / name, out_dir / "o.usda"
    src.write_bytes(data)
    assert_fails(cli.run("relax", src, "-o", out), out, name)


def test_unknown_prim(cli, shot, out_dir):
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out, "--prim", "/World/Nope"), out, "/World/Nope")


def test_prim_not_a_mesh(cli, shot, out_dir):
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out, "--prim", "/World/Char"), out, "/World/Char")


def test_rest_point_count_mismatch(cli, tmp_path, out_dir):
    src = build_simple(tmp_path / "m.usda", samples={1: grid_pose(grid_rest(), 1)}, layout="restPrim")
    s = Usd.Stage.Open(str(src))
    define_mesh(s, "/Root/small", points=grid_rest(3), topology=grid_topology(3))
    s.GetPrimAtPath("/Root/grid").GetRelationship("patchRelax:restPrim").SetTargets(["/Root/small"])
    s.Save()
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out), out, "/Root/grid")


def test_nan_points_name_prim_and_frame(cli, tmp_path, out_dir):
    rest = grid_rest()
    bad = grid_pose(rest, 2)
    bad[7, 1] = np.nan
    src = build_simple(tmp_path / "nan.usda", samples={101: grid_pose(rest, 1), 102: bad,
                                                       103: grid_pose(rest, 3)},
                       layout="current", alpha=0.0)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out), out, "/Root/grid", "102")


@pytest.mark.parametrize("spelling", ["same", "dotted"])
def test_output_equal_to_input_refused(cli, shot, spelling):
    before = hashes(shot.inputs)
    out = shot.shot if spelling == "same" else shot.dir / "sub" / ".." / "shot.usda"
    (shot.dir / "sub").mkdir()
    r = cli.run("relax", shot.shot, "-o", out)
    assert r.returncode != 0 and r.stderr.strip(), r.stderr
    assert "shot.usda" in r.stderr
    assert hashes(shot.inputs) == before


@pytest.mark.parametrize("layer", ["fx.usda", "rest.usda"])
def test_output_onto_an_input_layer_refused(cli, shot, layer):
    # fx.usda is a sublayer and rest.usda a nested reference of the shot: inputs too.
    before = hashes(shot.inputs)
    r = cli.run("relax", shot.shot, "-o", shot.dir / layer)
    assert r.returncode != 0 and layer in r.stderr, r.stderr
    assert hashes(shot.inputs) == before


@pytest.mark.parametrize("flag", ["--preview", "--report"])
def test_preview_or_report_onto_input_refused(cli, shot, out_dir, flag):
    before = hashes(shot.inputs)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out, flag, shot.shot), out, "shot.usda")
    assert hashes(shot.inputs) == before


@pytest.mark.parametrize("flag", ["--preview", "--report"])
def test_side_file_folder_missing_leaves_no_output(cli, shot, out_dir, tmp_path, flag):
    out = out_dir / "o.usda"
    side = tmp_path / "nodir" / "side.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out, flag, side), out, "nodir")


@pytest.mark.parametrize("arc", ["reference", "sublayer"])
def test_missing_referenced_file(cli, shot, out_dir, arc):
    layer = Sdf.Layer.FindOrOpen(str(shot.shot))
    if arc == "sublayer":
        layer.subLayerPaths.append("./gone.usda")
    else:
        lost = Sdf.PrimSpec(layer.GetPrimAtPath("/World"), "Lost", Sdf.SpecifierDef)
        lost.referenceList.Append(Sdf.Reference("./gone.usda"))
    layer.Save()
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out), out, "gone.usda")


def test_output_folder_missing(cli, shot, tmp_path):
    out = tmp_path / "missing" / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out), out, "missing")
    assert not out.parent.exists()


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder nobody can write to; as root, chmod is not enough and the immutable flag is used."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    immutable = False
    if os.geteuid() == 0:
        immutable = shutil.which("chattr") and subprocess.run(
            ["chattr", "+i", str(d)], capture_output=True).returncode == 0
        if not immutable:
            pytest.skip("running as root without chattr: no folder is read-only")
    yield d
    if immutable:
        subprocess.run(["chattr", "-i", str(d)], check=True)
    d.chmod(0o755)


def test_output_folder_read_only(cli, shot, read_only_dir):
    out = read_only_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out), out, "o.usda")


def test_mesh_under_instance_refused(cli, shot, out_dir):
    s = Usd.Stage.Open(str(shot.shot))
    inst = s.DefinePrim("/World/Inst")
    inst.GetReferences().AddReference("./asset.usdc")
    inst.SetInstanceable(True)
    s.Save()
    proxy = "/World/Inst/Geo/grid"
    assert open_prim(shot.shot, proxy).IsInstanceProxy()
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out, "--prim", proxy), out, proxy)


# ---------------------------------------------------------------- real meshes, usdz, info, core


def real_meshes():
    return sorted(p.name for p in MESHES.iterdir() if p.suffix in (".usda", ".usdc"))


def test_every_real_mesh_is_credited():
    # tests/data/README.md (and NOTICE) credit exactly the files shipped; an empty folder would also make the
    # parametrised test below collect nothing.
    listed = set(re.findall(r"^\| `([^`]+\.usd[ac])` \|", (MESHES / "README.md").read_text(), re.M))
    assert listed and set(real_meshes()) == listed
    notice = (REPO / "NOTICE").read_text()
    assert all(f"tests/data/{name}" in notice for name in listed), "a shipped mesh is missing from NOTICE"


@pytest.mark.parametrize("name", real_meshes())
def test_real_mesh_relaxes_and_output_opens(cli, out_dir, name):
    src = MESHES / name
    before = hashes([src])
    stage = Usd.Stage.Open(str(src))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    out, preview = out_dir / "o.usda", out_dir / "p.usda"
    layer = relax(cli, src, out, "--prim", prim.GetPath(), "--rest-current", "--alpha", 0,
                  "--iterations", 2, "--preview", preview)
    assert hashes([src]) == before
    src_root = stage.GetRootLayer().pseudoRoot
    for key in LAYER_METADATA:
        if src_root.HasInfo(key):
            assert layer.pseudoRoot.GetInfo(key) == src_root.GetInfo(key), key

    relaxed = open_prim(preview, prim.GetPath())
    got = as_np(relaxed.GetAttribute("points").Get())
    want = expected_points(cli, prim, None, layout="current", alpha=0.0, iterations=2)
    assert np.isfinite(got).all()
    assert_points_equal(got, want)

    # Authored normals (the Blender file has faceVarying ones) are either blocked or recomputed.
    normals = UsdGeom.Mesh(prim).GetNormalsAttr()
    if normals.HasAuthoredValue():
        new = relaxed.GetAttribute("normals").Get()
        if new is not None:
            mesh = UsdGeom.Mesh(relaxed)
            counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
            size = {"faceVarying": counts.sum(), "vertex": len(got), "varying": len(got),
                    "uniform": len(counts)}[mesh.GetNormalsInterpolation()]
            new = as_np(new)
            assert len(new) == size, "normals do not match their interpolation"
            assert not np.array_equal(new, as_np(normals.Get())), "stale normals kept"
            np.testing.assert_allclose(np.linalg.norm(new, axis=1), 1.0, atol=1e-4)


def test_usdz_input_works(cli, usdz, out_dir):
    before = hashes([usdz.path])
    out, preview = out_dir / "o.usda", out_dir / "p.usda"
    layer = relax(cli, usdz.path, out, "--preview", preview)
    assert hashes([usdz.path]) == before
    prim = open_prim(usdz.path, usdz.prim)
    samples = out_samples(layer, usdz.prim)
    assert sorted(samples) == usdz.times
    for t in usdz.times:  # layout restAttr: the rest comes from primvars:rest inside the package
        assert_points_equal(as_np(samples[t]), expected_points(cli, prim, t))
    assert open_prim(preview, usdz.prim).IsA(UsdGeom.Mesh)


def test_info_lists_meshes(cli, shot):
    r = cli.ok("info", shot.shot)
    for path in (shot.grid, shot.extra, shot.prop, shot.rest_prim):
        assert path in r.stdout, f"{path} missing from info:\n{r.stdout}"
    assert "25" in r.stdout  # point count
    for t in ("12", "14", "16"):
        assert t in r.stdout
    assert "iterations" in r.stdout


def test_core_rest_pose_is_a_fixed_point(cli):
    counts, indices = grid_topology()
    rest = grid_rest()
    got = cli.core(counts, indices, rest, rest, iterations=5)
    np.testing.assert_allclose(got, rest, atol=1e-6)


def test_core_rigid_motion_is_a_fixed_point(cli):
    counts, indices = grid_topology()
    rest = grid_rest()
    c, s = math.cos(0.7), math.sin(0.7)
    q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    pose = (rest @ q.T + [1.0, -2.0, 0.5]).astype(np.float32)
    np.testing.assert_allclose(cli.core(counts, indices, rest, pose, iterations=5), pose, atol=1e-5)


def test_core_moves_a_noisy_pose(cli):
    counts, indices = grid_topology()
    rest = grid_rest()
    pose = grid_pose(rest, 0)
    got = cli.core(counts, indices, rest, pose, iterations=5)
    assert got.shape == pose.shape and np.isfinite(got).all()
    assert np.abs(got - pose).max() > 1e-3


def test_custom_layer_data_records_provenance_and_keeps_the_inputs_entries(cli, shot, out_dir):
    import datetime

    out = out_dir / "prov.usda"
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    layer = relax(cli, shot.shot, out, "--prim", shot.grid, "--frames", "12:14")
    after = datetime.datetime.now(datetime.timezone.utc)
    data = layer.customLayerData
    assert data.get("studio") == "test", data  # the input root layer's own entry is kept
    ours = data["patchRelax"]
    assert ours["inputLayer"] == str(shot.shot), ours
    assert ours["frames"] == "12:14", ours
    assert "relax" in ours["commandLine"] and str(out) in ours["commandLine"] and "--frames 12:14" in ours["commandLine"]
    stamp = datetime.datetime.strptime(ours["time"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=datetime.timezone.utc)
    assert before <= stamp <= after, (before, stamp, after)


@pytest.mark.parametrize("how", ["flag", "schema"])
@pytest.mark.parametrize("element", ["face", "point"])
def test_pin_subset_keeps_its_vertices_still(cli, tmp_path, out_dir, how, element):
    src = settings_scene(tmp_path, iterations=3, **({"pinSubset": "pins"} if how == "schema" else {}))
    s = Usd.Stage.Open(str(src))
    mesh = UsdGeom.Mesh(s.GetPrimAtPath("/Root/grid"))
    chosen = [0, 5, 10] if element == "face" else [3, 7, 12, 24]
    UsdGeom.Subset.CreateGeomSubset(mesh, "pins", element, chosen)
    s.Save()
    if element == "face":
        counts = mesh.GetFaceVertexCountsAttr().Get()
        indices = list(mesh.GetFaceVertexIndicesAttr().Get())
        starts = np.concatenate([[0], np.cumsum(counts)])
        pinned = {v for f in chosen for v in indices[starts[f]:starts[f + 1]]}
    else:
        pinned = set(chosen)
    mask = [0.0 if v in pinned else 1.0 for v in range(25)]
    flags = ["--pin-subset", "pins"] if how == "flag" else []
    got, want = relaxed_and_expected(cli, src, out_dir / "o.usda", *flags, mask=mask)
    pose = as_np(s.GetPrimAtPath("/Root/grid").GetAttribute("points").Get(1))
    for t in want:
        assert_points_equal(got[t], want[t])
    moved = np.abs(got[1.0] - pose).max(axis=1) > 0
    assert not moved[sorted(pinned)].any() and moved.sum() > 5, moved


def test_pin_subset_that_does_not_exist_is_refused(cli, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out, "--pin-subset", "nope"), out, "/Root/grid/nope", "GeomSubset")
    s = Usd.Stage.Open(str(src))
    s.DefinePrim("/Root/grid/notSubset", "Xform")
    s.Save()
    assert_fails(cli.run("relax", src, "-o", out, "--pin-subset", "notSubset"), out, "notSubset", "Xform")
