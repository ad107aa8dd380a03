"""UsdSkel test assets authored with Pixar's USD: a limb (a tube of quads) bound to a three-joint skeleton, posed by
a SkelAnimation over a few frames, with a blend shape, referenced into a shot with a layer offset.

What it covers: the animation's joint order differs from the skeleton's, one mesh has its own `skel:joints` order,
each mesh mixes vertices with 1 to 4 influences (elementSize 4, zero-padded; elementSize 2 on the second), a
non-identity `geomBindTransform`, a sparse blend shape driven by the animation, `skel:skeleton` inherited from the
SkelRoot by one mesh and authored on the other, and an offset-and-scale reference.
"""

import math
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

REPO_DATA = Path(__file__).resolve().parents[1] / "data" / "skel"
JOINTS = ["root", "root/elbow", "root/elbow/wrist"]
ANIM_JOINTS = ["root/elbow/wrist", "root", "root/elbow"]  # another order: the animation is remapped by name
ARM_JOINTS = ["root/elbow", "root", "root/elbow/wrist"]  # the arm's own skel:joints order
TIMES = [1.0, 2.0, 3.0, 4.0, 5.0]
OFFSET, SCALE = 100.0, 2.0  # the shot references the limb with this layer offset: stage time = 100 + 2 t
RINGS, AROUND = 13, 8
LENGTH, RADIUS = 3.0, 0.3
GEOM_BIND = (0.25, 0.0, 0.0)  # the arm's points are authored 0.25 short of skeleton space along x


def tube(rings=RINGS, around=AROUND, length=LENGTH, radius=RADIUS):
    """Points and quads of an open tube along +x (unevenly spaced rings)."""
    xs = length * (np.linspace(0, 1, rings) ** 1.1)
    pts = []
    for x in xs:
        for k in range(around):
            a = 2 * math.pi * k / around
            pts.append((x, radius * math.cos(a), radius * math.sin(a)))
    counts, indices = [], []
    for r in range(rings - 1):
        for k in range(around):
            a, b = r * around + k, r * around + (k + 1) % around
            counts.append(4)
            indices += [a, b, b + around, a + around]
    return np.asarray(pts, dtype=np.float32), counts, indices


def weights_along(x):
    """Skeleton-order weights of the three joints at distance x along the limb: rigid near each joint, blended
    around the elbow (x=1.5) and the wrist (x=2.5), and a little of all three near the wrist blend."""
    w = np.zeros(3)
    if x < 1.1:
        w[0] = 1.0
    elif x < 1.9:
        t = (x - 1.1) / 0.8
        w[0], w[1] = 1 - t, t
    elif x < 2.2:
        w[1] = 1.0
    elif x < 2.8:
        t = (x - 2.2) / 0.6
        w[0], w[1], w[2] = 0.1 * (1 - abs(2 * t - 1)), (1 - t), t
        w /= w.sum()
    else:
        w[2] = 1.0
    return w


def influences(points, skel_x, element_size, order, four=None):
    """jointIndices/jointWeights (zero-padded to element_size, strongest first) in the binding's joint `order`.
    `four`: vertex indices that get a fourth influence (a tiny weight on the root)."""
    remap = [order.index(j) for j in JOINTS]
    idx, wts = [], []
    for v, x in enumerate(skel_x):
        w = weights_along(x)
        pairs = [(remap[j], w[j]) for j in range(3) if w[j] > 0]
        if four is not None and v in four:
            pairs = [(i, 0.97 * ww) for i, ww in pairs] + [(remap[0], 0.03)]
        pairs.sort(key=lambda p: -p[1])
        pairs = pairs[:element_size]
        s = sum(p[1] for p in pairs)
        pairs = [(i, ww / s) for i, ww in pairs]
        pairs += [(0, 0.0)] * (element_size - len(pairs))
        idx += [p[0] for p in pairs]
        wts += [float(p[1]) for p in pairs]
    return idx, wts


def translate(x, y=0.0, z=0.0):
    return Gf.Matrix4d().SetTranslate(Gf.Vec3d(x, y, z))


def author_limb(path, normalised=True):
    """The limb asset: SkelRoot /Limb with Skel, Anim, Arm (inheriting skel:skeleton, 1-4 influences, blend shape,
    geomBindTransform) and Fore (its own skel:skeleton, elementSize 2). Returns the path."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetMetadata("timeCodesPerSecond", 24)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdSkel.Root.Define(stage, "/Limb")
    stage.SetDefaultPrim(root.GetPrim())
    UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets(["/Limb/Skel"])

    skel = UsdSkel.Skeleton.Define(stage, "/Limb/Skel")
    skel.CreateJointsAttr(JOINTS)
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([translate(0), translate(1.5), translate(2.5)]))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([translate(0), translate(1.5), translate(1.0)]))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(["/Limb/Anim"])

    anim = UsdSkel.Animation.Define(stage, "/Limb/Anim")
    anim.CreateJointsAttr(ANIM_JOINTS)
    anim.CreateBlendShapesAttr(["bulge"])
    tr, ro, sc, bw = (anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr(),
                      anim.CreateBlendShapeWeightsAttr())
    for k, t in enumerate(TIMES):
        def rot(deg, axis):
            q = Gf.Rotation(Gf.Vec3d(*axis), deg).GetQuat()
            return Gf.Quatf(q.GetReal(), Gf.Vec3f(q.GetImaginary()))
        local = {  # joint -> (translation, rotation, scale), local to the parent joint
            "root": ((0.1 * k, 0.05 * k, 0.0), rot(5.0 * k, (0, 1, 0)), (1, 1, 1)),
            "root/elbow": ((1.5, 0, 0), rot(18.0 * k, (0, 0, 1)), (1, 1, 1)),
            "root/elbow/wrist": ((1.0, 0, 0), rot(-12.0 * k, (0, 1, 1)), (1, 1 + 0.02 * k, 1)),
        }
        tr.Set(Vt.Vec3fArray([Gf.Vec3f(*local[j][0]) for j in ANIM_JOINTS]), t)
        ro.Set(Vt.QuatfArray([local[j][1] for j in ANIM_JOINTS]), t)
        sc.Set(Vt.Vec3hArray([Gf.Vec3h(*local[j][2]) for j in ANIM_JOINTS]), t)
        bw.Set(Vt.FloatArray([0.3 * k]), t)

    pts, counts, indices = tube()
    arm = UsdGeom.Mesh.Define(stage, "/Limb/Arm")
    local = pts - np.asarray(GEOM_BIND, dtype=np.float32)
    arm.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(local))
    arm.CreateFaceVertexCountsAttr(counts)
    arm.CreateFaceVertexIndicesAttr(indices)
    binding = UsdSkel.BindingAPI.Apply(arm.GetPrim())
    binding.CreateJointsAttr(ARM_JOINTS)
    four = {v for v in range(len(pts)) if 2.2 < pts[v][0] < 2.8 and v % 2 == 0}
    idx, wts = influences(pts, pts[:, 0], 4, ARM_JOINTS, four)
    if not normalised:
        wts = [w * (1.5 if (i // 4) % 3 == 0 else 0.7) for i, w in enumerate(wts)]
    binding.CreateJointIndicesPrimvar(False, 4).Set(idx)
    binding.CreateJointWeightsPrimvar(False, 4).Set(wts)
    binding.CreateGeomBindTransformAttr(translate(*GEOM_BIND))
    binding.CreateBlendShapesAttr(["bulge"])
    binding.CreateBlendShapeTargetsRel().SetTargets(["/Limb/Arm/bulge"])
    shape = UsdSkel.BlendShape.Define(stage, "/Limb/Arm/bulge")
    near = [v for v in range(len(pts)) if 1.2 < pts[v][0] < 1.9]
    offsets = [Gf.Vec3f(0.0, 0.15 * float(pts[v][1]), 0.15 * float(pts[v][2])) for v in near]
    shape.CreateOffsetsAttr(offsets)
    shape.CreatePointIndicesAttr(near)

    fpts, fcounts, findices = tube(rings=7, around=6, length=1.2, radius=0.2)
    fpts = fpts + np.asarray([1.6, 0.0, 0.0], dtype=np.float32)
    fore = UsdGeom.Mesh.Define(stage, "/Limb/Fore")
    fore.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(fpts))
    fore.CreateFaceVertexCountsAttr(fcounts)
    fore.CreateFaceVertexIndicesAttr(findices)
    fb = UsdSkel.BindingAPI.Apply(fore.GetPrim())
    fb.CreateSkeletonRel().SetTargets(["/Limb/Skel"])
    idx, wts = influences(fpts, fpts[:, 0], 2, JOINTS)
    fb.CreateJointIndicesPrimvar(False, 2).Set(idx)
    fb.CreateJointWeightsPrimvar(False, 2).Set(wts)
    stage.Save()
    return path


def author_shot(path, limb):
    """The shot: /Shot/Limb references the limb asset with layer offset (OFFSET, SCALE)."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetMetadata("timeCodesPerSecond", 24)
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    stage.SetDefaultPrim(shot.GetPrim())
    prim = stage.DefinePrim("/Shot/Limb")
    prim.GetReferences().AddReference(Sdf.Reference(limb.name, "/Limb", Sdf.LayerOffset(OFFSET, SCALE)))
    stage.Save()
    return path


def stage_times():
    return [OFFSET + SCALE * t for t in TIMES]


def baked_points(stage_path, meshes):
    """UsdSkel.BakeSkinning's points of `meshes` at every stage time, baked into an in-memory copy of the stage
    (the files are untouched): {mesh: {time: array}}."""
    stage = Usd.Stage.Open(str(stage_path))
    stage.SetEditTarget(stage.GetSessionLayer())
    times = stage_times()
    assert UsdSkel.BakeSkinning(stage.Traverse(), Gf.Interval(times[0], times[-1]))
    return {m: {t: np.asarray(UsdGeom.Mesh(stage.GetPrimAtPath(m)).GetPointsAttr().Get(t)) for t in times}
            for m in meshes}


def skinned_points(stage_path, mesh, times):
    """UsdSkel.SkinningQuery.ComputeSkinnedPoints at `times` (no blend shapes): {time: array}."""
    stage = Usd.Stage.Open(str(stage_path))
    cache = UsdSkel.Cache()
    prim = stage.GetPrimAtPath(mesh)
    root = UsdSkel.Root.Find(prim)
    cache.Populate(root, Usd.PrimDefaultPredicate)
    query = cache.GetSkinningQuery(prim)
    skel = UsdSkel.BindingAPI(prim).GetInheritedSkeleton()
    skel_query = cache.GetSkelQuery(skel)
    out = {}
    for t in times:
        xforms = skel_query.ComputeSkinningTransforms(t)
        pts = UsdGeom.Mesh(prim).GetPointsAttr().Get(t)
        assert query.ComputeSkinnedPoints(xforms, pts, t)
        out[t] = np.asarray(pts)
    return out
