"""Authored normals keep their structure through `patchrelax relax`, checked with Pixar's USD: faceVarying and
uniform normals are recomputed per smoothing group (corners whose authored normals were equal stay equal, split
ones stay split, flat faces get their relaxed face normal); vertex normals are recomputed smooth."""

import json

import numpy as np
from conftest import (
    MESHES, as_np, define_mesh, grid_pose, grid_rest, grid_topology, open_prim, vec3f,
)
from pxr import Sdf, Usd, UsdGeom, Vt
from test_cli import relax

BLENDER = MESHES / "suzanne_cc1_blender.usdc"
SUZANNE = "/root/Suzanne/Suzanne"


def face_normals(counts, indices, points):
    """Unit Newell normal of every face (float64)."""
    p = np.asarray(points, dtype=np.float64)
    out, start = [], 0
    for c in counts:
        ring = p[indices[start:start + c]]
        n = np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
        out.append(n / np.linalg.norm(n))
        start += c
    return np.asarray(out)


def corner_faces(counts):
    return np.repeat(np.arange(len(counts)), counts)


def pairs(keys):
    """Every pair (i, j), i < j, of positions with the same key."""
    order = np.argsort(keys, kind="stable")
    out = []
    k = np.asarray(keys)[order]
    start = 0
    for end in range(1, len(k) + 1):
        if end == len(k) or k[end] != k[start]:
            group = order[start:end]
            out += [(a, b) for i, a in enumerate(group) for b in group[i + 1:]]
            start = end
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)


def deformed_blender(tmp_path):
    """A root layer over the Blender Suzanne: points pushed by a smooth wave, the original points as primvars:rest
    (so the output differs from the input and its normals must be recomputed)."""
    stage = Usd.Stage.Open(str(BLENDER))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(SUZANNE))
    rest = as_np(mesh.GetPointsAttr().Get())
    root = tmp_path / "deformed.usda"
    layer = Sdf.Layer.CreateNew(str(root))
    layer.subLayerPaths.append(str(BLENDER))
    over = Usd.Stage.Open(layer)
    prim = over.GetPrimAtPath(SUZANNE)
    pose = rest + 0.08 * np.sin(3.0 * rest[:, [1, 2, 0]]).astype(np.float32)
    prim.GetAttribute("points").Set(vec3f(pose))
    UsdGeom.PrimvarsAPI(prim).CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray,
                                            UsdGeom.Tokens.vertex).Set(vec3f(rest))
    layer.Save()
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
    authored = as_np(mesh.GetNormalsAttr().Get())
    assert mesh.GetNormalsInterpolation() == UsdGeom.Tokens.faceVarying and len(authored) == len(indices)
    return root, counts, indices, authored, pose


def test_blender_flat_shaded_hard_edges_survive(cli, tmp_path, out_dir):
    src, counts, indices, authored, pose = deformed_blender(tmp_path)

    out, preview, report = out_dir / "o.usda", out_dir / "p.usda", out_dir / "r.json"
    relax(cli, src, out, "--prim", SUZANNE, "--rest-attr", "primvars:rest", "--iterations", 3,
          "--preview", preview, "--report", report)
    relaxed = UsdGeom.Mesh(open_prim(preview, SUZANNE))
    assert relaxed.GetNormalsInterpolation() == UsdGeom.Tokens.faceVarying
    points = as_np(relaxed.GetPointsAttr().Get())
    got = as_np(relaxed.GetNormalsAttr().Get())
    assert len(got) == len(indices)
    assert not np.allclose(points, pose) and not np.allclose(got, authored, atol=1e-3), "nothing was relaxed"

    faces = corner_faces(counts)
    # Corners of one face: equal in the input (flat shading) -> equal in the output.
    same_face = pairs(faces)
    was_equal = (authored[same_face[:, 0]] == authored[same_face[:, 1]]).all(axis=1)
    assert was_equal.mean() > 0.99, "the Blender export is expected to be flat shaded"
    eq = same_face[was_equal]
    np.testing.assert_array_equal(got[eq[:, 0]], got[eq[:, 1]])
    # ... and that one value is the relaxed face's own normal.
    fn = face_normals(counts, indices, points)
    np.testing.assert_allclose(got, fn[faces], atol=2e-5)
    # Corners around one vertex: split in the input (hard edges) -> still split.
    at_vertex = pairs(indices)
    split = np.degrees(np.arccos(np.clip((authored[at_vertex[:, 0]] * authored[at_vertex[:, 1]]).sum(1), -1, 1))) > 1
    assert split.sum() > 1000
    sp = at_vertex[split]
    angle = np.degrees(np.arccos(np.clip((got[sp[:, 0]] * got[sp[:, 1]]).sum(1), -1, 1)))
    assert (angle > 0.1).all(), f"{(angle <= 0.1).sum()} hard-edge corners were merged"
    entry = json.loads(report.read_text())["prims"][0]["normals"]
    assert entry == ["normals (faceVarying, recomputed keeping %d smoothing groups)" % len(counts)], entry


def test_vertex_and_smooth_face_varying_normals_recomputed_smooth(cli, tmp_path, out_dir):
    counts, indices = grid_topology()
    rest = grid_rest()
    src = tmp_path / "s.usda"
    stage = Usd.Stage.CreateNew(str(src))
    m = define_mesh(stage, "/Root/grid", points=grid_pose(rest, 3))
    UsdGeom.PrimvarsAPI(m).CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex).Set(
        vec3f(rest))
    # Smooth faceVarying normals: every corner of a vertex carries that vertex's (here arbitrary) normal.
    fv = np.tile(np.float32([0, 0, 1]), (len(indices), 1)) + 0.01 * np.asarray(indices)[:, None]
    fv /= np.linalg.norm(fv, axis=1, keepdims=True)
    m.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(fv.astype(np.float32)))
    m.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    stage.Save()
    out, preview = out_dir / "o.usda", out_dir / "p.usda"
    relax(cli, src, out, "--prim", "/Root/grid", "--rest-attr", "primvars:rest", "--preview", preview)
    relaxed = UsdGeom.Mesh(open_prim(preview, "/Root/grid"))
    got = as_np(relaxed.GetNormalsAttr().Get())
    points = as_np(relaxed.GetPointsAttr().Get())
    # Equal corners around each vertex stay equal, and equal the area-weighted vertex normal.
    for a, b in pairs(np.asarray(indices)):
        np.testing.assert_array_equal(got[a], got[b])
    acc = np.zeros((len(points), 3))
    start = 0
    for c in counts:
        ring = points[indices[start:start + c]].astype(np.float64)
        acc[indices[start:start + c]] += np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
        start += c
    vn = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    np.testing.assert_allclose(got, vn[indices], atol=2e-5)


def test_indexed_primvar_normals_keep_groups_and_uniform_keeps_equal_neighbours(cli, tmp_path, out_dir):
    counts, indices = grid_topology()
    rest = grid_rest()
    src = tmp_path / "s.usda"
    stage = Usd.Stage.CreateNew(str(src))
    m = define_mesh(stage, "/Root/grid", points=grid_pose(rest, 3))
    UsdGeom.PrimvarsAPI(m).CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex).Set(
        vec3f(rest))
    faces = corner_faces(counts)
    # Indexed faceVarying primvar: two values, left half of the grid (faces of column < 2) and right half:
    # a crease down the middle column of vertices.
    column = np.arange(len(counts)) % 4
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray,
                                              UsdGeom.Tokens.faceVarying)
    pv.Set(Vt.Vec3fArray([(0, 0, 1), (0, 0.6, 0.8)]))
    pv.SetIndices(Vt.IntArray((column[faces] >= 2).astype(int).tolist()))
    # Uniform normals: equal on the four faces of the first row, distinct elsewhere.
    uni = [(0, 0, 1) if f < 4 else (0, 0.1 * f, 1) for f in range(len(counts))]
    m.CreateNormalsAttr(Vt.Vec3fArray(uni))
    m.SetNormalsInterpolation(UsdGeom.Tokens.uniform)
    stage.Save()
    out, preview = out_dir / "o.usda", out_dir / "p.usda"
    layer = relax(cli, src, out, "--prim", "/Root/grid", "--rest-attr", "primvars:rest", "--preview", preview)
    relaxed = open_prim(preview, "/Root/grid")
    # Written unindexed, indices blocked.
    ipath = Sdf.Path("/Root/grid").AppendProperty("primvars:normals:indices")
    assert isinstance(layer.GetAttributeAtPath(ipath).default, Sdf.ValueBlock)
    got = as_np(UsdGeom.PrimvarsAPI(relaxed).GetPrimvar("normals").ComputeFlattened())
    assert len(got) == len(indices)
    points = as_np(relaxed.GetAttribute("points").Get())
    fn = face_normals(counts, indices, points)
    for side in (column[faces] < 2, column[faces] >= 2):
        # One group per side (equal values joined through shared vertices and faces): one normal per side,
        # the normalised area-weighted sum of the side's faces.
        assert (got[side] == got[side][0]).all()
        side_faces = np.unique(faces[side])
        start = np.concatenate([[0], np.cumsum(counts)])
        acc = np.zeros(3)
        for f in side_faces:
            ring = points[indices[start[f]:start[f + 1]]].astype(np.float64)
            acc += np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
        np.testing.assert_allclose(got[side][0], acc / np.linalg.norm(acc), atol=2e-5)
    assert not np.allclose(got[column[faces] < 2][0], got[column[faces] >= 2][0], atol=1e-3)
    uniform = as_np(UsdGeom.Mesh(relaxed).GetNormalsAttr().Get())
    assert len(uniform) == len(counts)
    assert (uniform[:4] == uniform[0]).all(), "equal neighbouring faces stay equal"
    np.testing.assert_allclose(uniform[4:], fn[4:], atol=2e-5)
    assert len({tuple(n) for n in uniform[3:]}) == len(counts) - 3, "distinct faces stay distinct"
