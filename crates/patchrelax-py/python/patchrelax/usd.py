"""patchrelax.usd — relax a UsdGeom.Mesh prim through pxr and author the result as an `over` in a layer.

    layer = patchrelax.usd.relax_prim(prim, rest=0.0, times=range(1, 25), layer=stage.GetSessionLayer())

Topology and poses are read from the composed prim; relaxed points are written as time samples (or the default
value) of `points` on an over of the prim in `layer`, so anything that has `layer` stronger than the mesh's
opinions composes the relaxed result. `extent` and the authored normals (`normals`, `primvars:normals`) are
written at the same times, computed by the same Rust code as the `patchrelax relax` command
(`patchrelax::normals`): vertex normals recomputed smooth, faceVarying and uniform normals keeping the smoothing
groups of their authored values (hard edges stay hard), an indexed `primvars:normals` written unindexed with its
indices blocked, normals with an unknown interpolation blocked.
"""

from __future__ import annotations

from typing import Iterable, Optional, Union

import numpy as np

from . import Relaxer, _native

TimeLike = Union[float, int, "Usd.TimeCode"]


def _timecode(t):
    from pxr import Usd

    return t if isinstance(t, Usd.TimeCode) else Usd.TimeCode(float(t))


def relax_prim(
    prim,
    rest=None,
    times: Optional[Iterable[TimeLike]] = None,
    layer=None,
    relaxer: Optional[Relaxer] = None,
    **settings,
):
    """Relax the points of mesh `prim` at each of `times` and write them into `layer`; returns the layer.

    prim      a Usd.Prim of a UsdGeom.Mesh (faceVertexCounts/faceVertexIndices are read at the default time).
    rest      rest points: an (N, 3) array, or a time (number / Usd.TimeCode) at which `points` is the rest
              pose; None reads `primvars:rest` if authored, else `points` at the default time.
    times     times to relax (numbers or Usd.TimeCode); None = the authored time samples of `points`, or the
              default time when there are none.
    layer     the Sdf.Layer to author into (e.g. stage.GetSessionLayer() or a new layer that is then
              sublayered); None creates an anonymous layer.
    relaxer   an existing Relaxer to reuse (rest and topology are then not read); settings go to a new one.
    settings  Relaxer keyword settings (iterations, alpha, surface_blend, step, pin_boundary, rotation_mode, mask, ...).
    """
    from pxr import Sdf, Usd, UsdGeom, Vt

    mesh = UsdGeom.Mesh(prim)
    if not mesh:
        raise ValueError(f"{prim.GetPath()}: not a UsdGeom.Mesh")
    points_attr = mesh.GetPointsAttr()
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(), dtype=np.int32)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(), dtype=np.int32)
    if relaxer is None:
        relaxer = Relaxer(counts, indices, _rest_points(mesh, rest), **settings)
    elif settings:
        raise TypeError("pass settings either to the Relaxer or here, not both")

    if times is None:
        samples = points_attr.GetTimeSamples()
        codes = [Usd.TimeCode(t) for t in samples] if samples else [Usd.TimeCode.Default()]
    else:
        codes = [_timecode(t) for t in times]

    # Read every pose before authoring: once `layer` holds samples it may be the strongest opinion for the other
    # times too (held samples), and the composed value would then be an already relaxed pose.
    poses = []
    for code in codes:
        pose = points_attr.Get(code)
        if pose is None:
            raise ValueError(f"{prim.GetPath()}: points has no value at {code}")
        poses.append(np.asarray(pose, dtype=np.float32))

    if layer is None:
        layer = Sdf.Layer.CreateAnonymous("patchrelax")
    prim_spec = Sdf.CreatePrimInLayer(layer, prim.GetPath())  # overs for the prim and its ancestors
    normals = _authored_normals(mesh)
    left_handed = mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
    points_spec = _spec(prim_spec, "points", Sdf.ValueTypeNames.Point3fArray)
    extent_spec = _spec(prim_spec, "extent", Sdf.ValueTypeNames.Float3Array)
    normal_specs = []
    for name, type_name, interp, authored, indexed in normals:
        spec = _spec(prim_spec, name, type_name)
        if interp is None:
            spec.default = Sdf.ValueBlock()
        else:
            spec.SetInfo("interpolation", interp)
        if indexed:
            _spec(prim_spec, name + ":indices", Sdf.ValueTypeNames.IntArray).default = Sdf.ValueBlock()
        normal_specs.append((spec, interp, authored))

    def author(spec, code, array):
        value = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(array, dtype=np.float32))
        if code.IsDefault():
            spec.default = value
        else:
            layer.SetTimeSample(spec.path, code.GetValue(), value)

    for code, pose in zip(codes, poses):
        relaxed = np.asarray(relaxer.relax(pose), dtype=np.float32)
        author(points_spec, code, relaxed)
        author(extent_spec, code, _native.extent(relaxed))
        for spec, interp, authored in normal_specs:
            if interp is not None:
                author(spec, code, _native.normals(counts, indices, relaxed, interp, authored, left_handed))
    return layer


_INTERPOLATIONS = ("constant", "uniform", "varying", "vertex", "faceVarying")


def _spec(prim_spec, name, type_name):
    from pxr import Sdf

    spec = prim_spec.attributes.get(name)
    return spec if spec is not None else Sdf.AttributeSpec(prim_spec, name, type_name)


def _authored_normals(mesh):
    """[(name, type, interpolation or None, authored values for faceVarying/uniform or None, indexed)] of the
    normals the mesh authors; values are read like the relax command does (the earliest sample, else the
    default; indices expanded)."""
    from pxr import Usd, UsdGeom

    out = []
    earliest = Usd.TimeCode.EarliestTime()
    attr = mesh.GetNormalsAttr()
    if attr.HasAuthoredValue() and attr.Get(earliest) is not None:
        interp = attr.GetMetadata("interpolation") or UsdGeom.Tokens.vertex
        out.append(("normals", attr.GetTypeName(), interp, attr.Get(earliest), False))
    primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals")
    if primvar and primvar.HasAuthoredValue() and primvar.Get(earliest) is not None:
        attr = primvar.GetAttr()
        interp = attr.GetMetadata("interpolation") or UsdGeom.Tokens.constant
        out.append(("primvars:normals", attr.GetTypeName(), interp, primvar.ComputeFlattened(earliest),
                    primvar.IsIndexed()))
    result = []
    for name, type_name, interp, values, indexed in out:
        if interp not in _INTERPOLATIONS:
            interp = None
        keep = interp in ("faceVarying", "uniform") and values is not None
        authored = np.asarray(values, dtype=np.float32).reshape(-1, 3) if keep else None
        result.append((name, type_name, interp, authored, indexed))
    return result


def _rest_points(mesh, rest):
    from pxr import Usd, UsdGeom

    if rest is None:
        primvar = UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("rest")
        if primvar and primvar.HasAuthoredValue():
            return np.asarray(primvar.Get(), dtype=np.float32)
        rest = Usd.TimeCode.Default()
    if isinstance(rest, (int, float, Usd.TimeCode)):
        value = mesh.GetPointsAttr().Get(_timecode(rest))
        if value is None:
            raise ValueError(f"{mesh.GetPath()}: points has no value at {rest} for the rest pose")
        return np.asarray(value, dtype=np.float32)
    return rest
