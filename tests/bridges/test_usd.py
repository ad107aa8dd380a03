"""Tests of patchrelax.usd.relax_prim: reads a mesh through pxr, writes an over with points samples that composes."""

from __future__ import annotations

import numpy as np
import pytest

import patchrelax
import patchrelax.usd
from conftest import make_mesh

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
