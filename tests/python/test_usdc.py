"""`.usdc` output checked against Pixar's USD.

openusd 0.6.0's crate writer has two defects (vector fields typed as arrays; int arrays of 4-15 elements written
compressed, which Pixar reads as raw bytes) that patchrelax repairs and verifies
(crates/patchrelax-usd/src/usdc/repair.rs). openusd reads its own output back fine either way, so only a pxr
read catches them: every check here reads with pxr.

`usd_convert` (crates/patchrelax-usd/examples/usd_convert.rs) writes any layer with the same writers `relax`
uses, so the repaired writer is checked on every value type, not only on what a relax happens to author.
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, build_shot, vec3f
from pxr import Gf, Sdf, Usd, UsdGeom, Vt


@pytest.fixture(scope="session")
def convert(binary):
    """The usd_convert example, built next to the patchrelax binary (a no-op when it is up to date)."""
    target = Path(binary).resolve().parents[1]
    env = dict(os.environ, CARGO_TARGET_DIR=str(target))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "patchrelax-usd", "--example", "usd_convert"],
                   cwd=REPO, env=env, check=True, timeout=600)
    exe = target / "release" / "examples" / "usd_convert"

    def run(src, dst):
        r = subprocess.run([str(exe), str(src), str(dst)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        return dst

    return run


def specs(layer):
    paths = []
    layer.Traverse(Sdf.Path.absoluteRootPath, paths.append)
    return sorted(paths, key=str)


def assert_layers_equal(a, b, ignore=()):
    """Same specs, same fields (but `ignore`) with equal values, same time samples (values compared exactly)."""
    pa, pb = specs(a), specs(b)
    assert [str(p) for p in pa] == [str(p) for p in pb]
    checked = 0
    for path in pa:
        sa, sb = a.GetObjectAtPath(path), b.GetObjectAtPath(path)
        ka = sorted(k for k in sa.ListInfoKeys() if k not in ignore)
        kb = sorted(k for k in sb.ListInfoKeys() if k not in ignore)
        assert ka == kb, (str(path), ka, kb)
        for k in ka:
            va, vb = sa.GetInfo(k), sb.GetInfo(k)
            assert type(va) is type(vb) and va == vb, (str(path), k, va, vb)
            checked += 1
        ta, tb = a.ListTimeSamplesForPath(path), b.ListTimeSamplesForPath(path)
        assert list(ta) == list(tb), str(path)
        for t in ta:
            va, vb = a.QueryTimeSample(path, t), b.QueryTimeSample(path, t)
            assert type(va) is type(vb) and va == vb, (str(path), t)
            checked += 1
    return checked


LENGTHS = range(41)


def ints(n, k=1):
    return [((i * 7919 * k) % 2001) - 1000 + (i % 3) * 100000 for i in range(n)]


def all_types_layer(path):
    """Every value type the output layers carry, plus int/float/double/token arrays of every length 0-40."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    quad = UsdGeom.Mesh.Define(stage, "/World/Geo/quad")
    pts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    quad.CreatePointsAttr(Vt.Vec3fArray(pts))
    quad.CreateFaceVertexCountsAttr([4])
    quad.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    quad.CreateExtentAttr(Vt.Vec3fArray([(0, 0, 0), (1, 1, 0)]))
    normals = quad.CreateNormalsAttr(Vt.Vec3fArray([(0, 0, 1)] * 4))
    quad.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    for t in (1, 2, 3):
        quad.GetPointsAttr().Set(Vt.Vec3fArray([(x + 0.1 * t, y, z) for x, y, z in pts]), t)
        normals.Set(Vt.Vec3fArray([(0, 0.01 * t, 1)] * 4), t)
        quad.GetExtentAttr().Set(Vt.Vec3fArray([(0.1 * t, 0, 0), (1 + 0.1 * t, 1, 0)]), t)
    ids = quad.GetPrim().CreateAttribute("primvars:ids", Sdf.ValueTypeNames.IntArray)
    for t, n in ((1, 4), (2, 9), (3, 15)):
        ids.Set(Vt.IntArray(ints(n, t)), t)
    data = stage.DefinePrim("/World/Data")
    for n in LENGTHS:
        data.CreateAttribute(f"i{n}", Sdf.ValueTypeNames.IntArray).Set(Vt.IntArray(ints(n)))
        data.CreateAttribute(f"l{n}", Sdf.ValueTypeNames.Int64Array).Set(Vt.Int64Array([v * 3_000_000_007 for v in ints(n)]))
        data.CreateAttribute(f"f{n}", Sdf.ValueTypeNames.FloatArray).Set(Vt.FloatArray([0.1 * v for v in ints(n)]))
        data.CreateAttribute(f"d{n}", Sdf.ValueTypeNames.DoubleArray).Set(Vt.DoubleArray([1e-3 * v for v in ints(n)]))
        data.CreateAttribute(f"t{n}", Sdf.ValueTypeNames.TokenArray).Set(Vt.TokenArray([f"tok{i % 5}" for i in range(n)]))
    stage.DefinePrim("/World/A/B/C").CreateAttribute("x", Sdf.ValueTypeNames.Double).Set(0.25)
    over = stage.OverridePrim("/Over/child")
    over.CreateAttribute("points", Sdf.ValueTypeNames.Point3fArray).Set(Vt.Vec3fArray(pts))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/World"))
    layer = stage.GetRootLayer()
    layer.customLayerData = {
        "patchRelax": {"tool": "patchrelax", "iterations": 4, "alpha": 0.5, "pin": True,
                       "frames": Vt.IntArray([1001, 1010]), "ids": Vt.IntArray(ints(12)),
                       "nested": {"deeper": {"ints": Vt.IntArray(ints(5)), "empty": {}}}},
        "empty": {},
    }
    stage.Save()
    return path


def test_every_value_type_round_trips_through_the_repaired_writer(convert, tmp_path):
    src = all_types_layer(tmp_path / "src.usda")
    out = convert(src, tmp_path / "out.usdc")
    assert out.read_bytes().startswith(b"PXR-USDC")
    a, b = Sdf.Layer.OpenAsAnonymous(str(src)), Sdf.Layer.OpenAsAnonymous(str(out))
    assert b.GetFileFormat().formatId == "usdc"
    assert assert_layers_equal(a, b) > 5 * len(LENGTHS)
    # The composed stage, read with Pixar's crate reader.
    stage = Usd.Stage.Open(str(out))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Geo/quad"))
    assert list(mesh.GetFaceVertexIndicesAttr().Get()) == [0, 1, 2, 3]
    for n in LENGTHS:
        assert list(stage.GetPrimAtPath("/World/Data").GetAttribute(f"i{n}").Get()) == ints(n), n
    assert stage.GetPrimAtPath("/Over/child").GetSpecifier() == Sdf.SpecifierOver


def test_one_quad_mesh_keeps_its_topology(convert, tmp_path):
    """Defect (b): without the repair pxr reads [0, 1, 2, 3] as [8, 0, 90112, 65536]."""
    stage = Usd.Stage.CreateNew(str(tmp_path / "quad.usda"))
    m = UsdGeom.Mesh.Define(stage, "/quad")
    m.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]))
    m.CreateFaceVertexCountsAttr([4])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    stage.Save()
    for ext in ("usdc", "usd"):
        out = convert(tmp_path / "quad.usda", tmp_path / f"quad.{ext}")
        assert out.read_bytes().startswith(b"PXR-USDC")
        opened = Usd.Stage.Open(str(out))
        got = UsdGeom.Mesh(opened.GetPrimAtPath("/quad"))
        assert list(got.GetFaceVertexIndicesAttr().Get()) == [0, 1, 2, 3]
        assert list(got.GetFaceVertexCountsAttr().Get()) == [4]


def test_relax_usdc_output_equals_usda_output_in_pxr(cli, shot, out_dir):
    a, c, d = out_dir / "o.usda", out_dir / "o.usdc", out_dir / "o.usd"
    for out in (a, c, d):
        cli.ok("relax", shot.shot, "-o", out)
    assert c.read_bytes().startswith(b"PXR-USDC") and d.read_bytes().startswith(b"PXR-USDC")
    la = Sdf.Layer.OpenAsAnonymous(str(a))
    for out in (c, d):
        lc = Sdf.Layer.OpenAsAnonymous(str(out))
        assert assert_layers_equal(la, lc, ignore=("customLayerData",)) > 10
        # The same metadata but the run's provenance (the command line names the output; the time of the run).
        def settled(data):
            data = dict(data)
            data["patchRelax"] = {k: v for k, v in data["patchRelax"].items() if k not in ("commandLine", "time")}
            return data

        assert settled(lc.customLayerData) == settled(la.customLayerData)
    # Smaller than the text layer.
    assert c.stat().st_size < a.stat().st_size


def test_preview_over_usdc_output_composes_like_usda(cli, shot, out_dir):
    results = {}
    for ext in ("usda", "usdc"):
        out, preview = out_dir / f"o.{ext}", out_dir / f"p-{ext}.usda"
        cli.ok("relax", shot.shot, "-o", out, "--preview", preview)
        stage = Usd.Stage.Open(str(preview))
        pts = {}
        for prim in stage.Traverse():
            if prim.IsA(UsdGeom.Mesh):
                attr = UsdGeom.Mesh(prim).GetPointsAttr()
                pts[str(prim.GetPath())] = [np.asarray(attr.Get(t)) for t in attr.GetTimeSamples() or [Usd.TimeCode.Default()]]
        results[ext] = pts
    assert results["usda"].keys() == results["usdc"].keys() and results["usda"]
    for k, v in results["usda"].items():
        assert len(v) == len(results["usdc"][k])
        for x, y in zip(v, results["usdc"][k]):
            assert np.array_equal(x, y), k


def test_usdc_preview_refused(cli, shot, out_dir):
    out, preview = out_dir / "o.usdc", out_dir / "p.usdc"
    r = cli.run("relax", shot.shot, "-o", out, "--preview", preview)
    assert r.returncode != 0 and "p.usdc" in r.stderr and ".usda" in r.stderr
    assert list(out_dir.iterdir()) == []


# ------------------------------------------------ openusd's reader on Pixar-written crate files


def test_openusd_reads_pixar_written_short_int_arrays(convert, tmp_path):
    """Pixar stores int arrays of < 16 elements raw and longer ones compressed: openusd must read both."""
    src = all_types_layer(tmp_path / "src.usda")
    pixar = tmp_path / "pixar.usdc"
    assert Sdf.Layer.FindOrOpen(str(src)).Export(str(pixar))
    back = convert(pixar, tmp_path / "back.usda")
    assert assert_layers_equal(Sdf.Layer.OpenAsAnonymous(str(src)), Sdf.Layer.OpenAsAnonymous(str(back))) > 0


def strip_mesh(stage, path, quads):
    """A strip of `quads` quads (4 * quads face-vertex indices), bent and noisy so relaxing moves it."""
    n = quads + 1
    rest = [(float(i), float(j), 0.0) for j in (0, 1) for i in range(n)]
    rng = np.random.default_rng(quads)
    m = UsdGeom.Mesh.Define(stage, path)
    m.CreateFaceVertexCountsAttr([4] * quads)
    m.CreateFaceVertexIndicesAttr([v for i in range(quads) for v in (i, i + 1, n + i + 1, n + i)])
    m.CreatePointsAttr(vec3f(np.asarray(rest) + rng.normal(scale=0.1, size=(2 * n, 3))))
    return m


def test_relax_reads_pixar_written_usdc_with_short_int_arrays(cli, tmp_path, out_dir):
    outs = {}
    for ext in ("usda", "usdc"):
        stage = Usd.Stage.CreateNew(str(tmp_path / f"strips.{ext}"))
        for q in (1, 2, 3):  # 4, 8, 12 face-vertex indices: raw in Pixar's crate
            strip_mesh(stage, f"/S/q{q}", q)
        strip_mesh(stage, "/S/q5", 5)  # 20: compressed
        stage.Save()
        info = cli.ok("info", tmp_path / f"strips.{ext}").stdout
        assert all(f"/S/q{q}" in info for q in (1, 2, 3, 5)), info
        out = out_dir / f"r-{ext}.usda"
        prims = [a for q in (2, 3, 5) for a in ("--prim", f"/S/q{q}")]
        cli.ok("relax", tmp_path / f"strips.{ext}", "-o", out, "--rest-current", "--alpha", "0", *prims)
        outs[ext] = Sdf.Layer.OpenAsAnonymous(str(out))
    # customLayerData names the input file, which differs.
    assert assert_layers_equal(outs["usda"], outs["usdc"], ignore=("customLayerData",)) > 0


def test_every_layer_bench_writes_opens_in_pxr(cli, tmp_path):
    """`bench --keep` writes its generated input as `.usdc` beside the relaxed outputs: Pixar's USD opens every
    one (the input used to be written by openusd's crate writer unrepaired, which pxr refuses: "Invalid children
    found in primChildren field")."""
    keep = tmp_path / "bench"
    cli.ok("bench", "--vertices", "2000", "--frames", "3", "--iterations", "2", "--threads", "1", "--keep", keep)
    layers = sorted(p for p in keep.rglob("*") if p.suffix in (".usda", ".usdc"))
    assert {"bench.usdc", "bench.relaxed.usdc", "bench.relaxed.usda"} <= {p.name for p in layers}
    for p in layers:
        assert Sdf.Layer.OpenAsAnonymous(str(p)) is not None, p
    stage = Usd.Stage.Open(str(keep / "bench.usdc"))
    points = stage.GetAttributeAtPath("/Bench/Torus.points")
    assert len(points.GetTimeSamples()) == 3
    assert len(points.Get(points.GetTimeSamples()[0])) >= 2000

