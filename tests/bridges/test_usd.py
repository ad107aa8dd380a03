"""Tests of patchrelax.usd.relax_prim: reads a mesh through pxr, writes an over with points samples that composes."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

import patchrelax
import patchrelax.usd
from conftest import make_mesh, reference_commands

pxr = pytest.importorskip("pxr")
from pxr import Sdf, Usd, UsdGeom, Vt  # noqa: E402


def make_stage(path=None):
    counts, indices, rest, pose = make_mesh(6)
    stage = Usd.Stage.CreateNew(str(path)) if path else Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/World")
    mesh = UsdGeom.Mesh.Define(stage, "/World/Mesh")
    mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(counts))
    mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(indices))
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(rest))  # default = rest pose
    poses = {t: pose + np.float32(0.02 * t) * rest[:, [1, 2, 0]] for t in (1.0, 2.0, 3.0)}
    for t, p in poses.items():
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(p.astype(np.float32)), t)
    return stage, (counts, indices, rest, poses)


def test_relax_prim_session_layer_composes(reference):
    stage, (counts, indices, rest, poses) = make_stage()
    prim = stage.GetPrimAtPath("/World/Mesh")
    layer = patchrelax.usd.relax_prim(prim, rest=Usd.TimeCode.Default(), times=[1, 2, 3], layer=stage.GetSessionLayer())
    assert layer is stage.GetSessionLayer()
    spec = layer.GetPrimAtPath("/World/Mesh")
    assert spec.specifier == Sdf.SpecifierOver
    assert layer.GetPrimAtPath("/World").specifier == Sdf.SpecifierOver
    assert sorted(layer.ListTimeSamplesForPath("/World/Mesh.points")) == [1.0, 2.0, 3.0]
    attr = UsdGeom.Mesh(prim).GetPointsAttr()
    for t, pose in poses.items():
        composed = np.asarray(attr.Get(t), dtype=np.float32)
        want = reference(counts, indices, rest, pose, {})
        assert np.max(np.abs(composed - want)) <= 1e-6
    # The root layer keeps the unrelaxed poses.
    root = stage.GetRootLayer().GetAttributeAtPath("/World/Mesh.points")
    assert np.array_equal(np.asarray(root.GetInfo("timeSamples")[2.0], np.float32), poses[2.0])


def test_relax_prim_new_layer_sublayered(tmp_path):
    stage, (counts, indices, rest, poses) = make_stage(tmp_path / "shot.usda")
    stage.GetRootLayer().Save()
    prim = stage.GetPrimAtPath("/World/Mesh")
    relaxed = Sdf.Layer.CreateNew(str(tmp_path / "relaxed.usda"))
    settings = {"iterations": 10, "rotation_mode": "fit", "pin_boundary": True}
    patchrelax.usd.relax_prim(prim, layer=relaxed, **settings)  # times = all samples
    relaxed.Save()
    assert "over" in relaxed.ExportToString() and "def " not in relaxed.ExportToString()

    top = Sdf.Layer.CreateNew(str(tmp_path / "top.usda"))
    top.subLayerPaths.append("relaxed.usda")
    top.subLayerPaths.append("shot.usda")
    top.Save()
    composed_stage = Usd.Stage.Open(str(tmp_path / "top.usda"))
    attr = UsdGeom.Mesh(composed_stage.GetPrimAtPath("/World/Mesh")).GetPointsAttr()
    relaxer = patchrelax.Relaxer(counts, indices, rest, **settings)
    for t, pose in poses.items():
        got = np.asarray(attr.Get(t), dtype=np.float32)
        assert np.array_equal(got, relaxer.relax(pose))
        assert np.max(np.abs(got - pose)) > 1e-3


def test_relax_prim_rest_primvar_reuse_and_errors():
    stage, (counts, indices, rest, poses) = make_stage()
    prim = stage.GetPrimAtPath("/World/Mesh")
    shifted = rest + np.float32(0.5)
    UsdGeom.PrimvarsAPI(prim).CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray).Set(Vt.Vec3fArray.FromNumpy(shifted))
    layer = patchrelax.usd.relax_prim(prim, times=[2])  # rest from primvars:rest; new anonymous layer
    got = np.asarray(layer.GetAttributeAtPath("/World/Mesh.points").GetInfo("timeSamples")[2.0], np.float32)
    assert np.array_equal(got, patchrelax.Relaxer(counts, indices, shifted).relax(poses[2.0]))

    relaxer = patchrelax.Relaxer(counts, indices, rest, alpha=0.5)
    layer = patchrelax.usd.relax_prim(prim, times=[Usd.TimeCode(1.0)], relaxer=relaxer)
    got = np.asarray(layer.GetAttributeAtPath("/World/Mesh.points").GetInfo("timeSamples")[1.0], np.float32)
    assert np.array_equal(got, relaxer.relax(poses[1.0]))

    with pytest.raises(ValueError, match="not a UsdGeom.Mesh"):
        patchrelax.usd.relax_prim(stage.GetPrimAtPath("/World"))
    with pytest.raises(ValueError, match="^face 0 corner 2 refers to point 8, but the mesh has 3 points$"):
        patchrelax.usd.relax_prim(prim, rest=rest[:3])


def face_normals(counts, indices, points):
    p = np.asarray(points, dtype=np.float64)
    out, start = [], 0
    for c in counts:
        ring = p[indices[start:start + c]]
        n = np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
        out.append(n / np.linalg.norm(n))
        start += c
    return np.asarray(out)


def flat_shaded_stage(path=None):
    """make_stage with flat-shaded faceVarying `normals` and an indexed uniform `primvars:normals` (one value per
    row of faces) as a Blender or Maya export would author them."""
    stage, data = make_stage(path)
    counts, indices, rest, poses = data
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Mesh"))
    fn = face_normals(counts, indices, rest).astype(np.float32)
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.repeat(fn, counts, axis=0)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.uniform)
    rows = np.minimum(np.arange(len(counts)) // 6, 5)
    pv.Set(Vt.Vec3fArray([(0.0, 0.1 * r, 1.0) for r in range(6)]))
    pv.SetIndices(Vt.IntArray(rows.tolist()))
    return stage, data, rows


def test_relax_prim_authors_extent_and_normals_keeping_hard_edges():
    stage, (counts, indices, rest, poses), rows = flat_shaded_stage()
    prim = stage.GetPrimAtPath("/World/Mesh")
    layer = patchrelax.usd.relax_prim(prim, rest=Usd.TimeCode.Default(), times=[1, 2])
    for t in (1.0, 2.0):
        points = np.asarray(layer.QueryTimeSample("/World/Mesh.points", t), np.float32)
        extent = np.asarray(layer.QueryTimeSample("/World/Mesh.extent", t), np.float32)
        np.testing.assert_array_equal(extent, [points.min(axis=0), points.max(axis=0)])
        # faceVarying flat shading: every corner carries its relaxed face's normal (one value per face).
        normals = np.asarray(layer.QueryTimeSample("/World/Mesh.normals", t), np.float32)
        fn = face_normals(counts, indices, points)
        np.testing.assert_allclose(normals, np.repeat(fn, counts, axis=0), atol=2e-5)
        assert not np.allclose(normals, np.repeat(face_normals(counts, indices, poses[t]), counts, axis=0), atol=1e-4)
        # Indexed uniform primvar: one normal per row of faces (its smoothing group), written unindexed.
        pv = np.asarray(layer.QueryTimeSample("/World/Mesh.primvars:normals", t), np.float32)
        assert len(pv) == len(counts)
        for r in range(6):
            assert (pv[rows == r] == pv[rows == r][0]).all()
        assert len({tuple(v) for v in pv}) == 6
    spec = layer.GetAttributeAtPath("/World/Mesh.primvars:normals")
    assert spec.GetInfo("interpolation") == "uniform"
    assert isinstance(layer.GetAttributeAtPath("/World/Mesh.primvars:normals:indices").default, Sdf.ValueBlock)
    # The composed stage (layer as session layer) sees unindexed values.
    stage.GetSessionLayer().TransferContent(layer)
    flat = UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals")
    assert not flat.IsIndexed() and len(flat.ComputeFlattened(1.0)) == len(counts)


def test_relax_prim_normals_equal_the_relax_command(tmp_path):
    """The same definitions as `patchrelax relax`: with the same rest and settings, the Python and the command
    line outputs agree bit for bit on points, extent and both normals attributes."""
    stage, (counts, indices, rest, poses), _ = flat_shaded_stage(tmp_path / "shot.usda")
    prim = stage.GetPrimAtPath("/World/Mesh")
    UsdGeom.PrimvarsAPI(prim).CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray,
                                            UsdGeom.Tokens.vertex).Set(Vt.Vec3fArray.FromNumpy(rest))
    stage.GetRootLayer().Save()
    layer = patchrelax.usd.relax_prim(prim)  # rest from primvars:rest, every sample
    out = tmp_path / "cli.usda"
    cli = dict(reference_commands()).get("cli")
    if cli is None:
        pytest.fail("the patchrelax binary is needed (PATCHRELAX_BIN or target/release/patchrelax)")
    r = subprocess.run([cli[0], "relax", str(tmp_path / "shot.usda"), "-o", str(out), "--prim", "/World/Mesh",
                        "--rest-attr", "primvars:rest"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cli = Sdf.Layer.FindOrOpen(str(out))
    for name in ("points", "extent", "normals", "primvars:normals"):
        path = f"/World/Mesh.{name}"
        for t in (1.0, 2.0, 3.0):
            mine, theirs = layer.QueryTimeSample(path, t), cli.QueryTimeSample(path, t)
            assert mine is not None and theirs is not None, f"{name} at {t} not written"
            np.testing.assert_array_equal(np.asarray(mine), np.asarray(theirs), err_msg=f"{name} at {t}")
