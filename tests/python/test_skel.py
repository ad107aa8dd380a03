"""UsdSkel characters, with Pixar's USD as the oracle: the posed points patchrelax reads for a skinned mesh equal
`UsdSkel.BakeSkinning`'s at every frame, the relaxed layer turns skinning off for the relaxed meshes only (so the
composed stage shows the relaxed points, not skinned twice), and bad bindings fail in one line with nothing written.
The asset (a limb of three joints, mixed 1-4 influences, a blend shape, a layer offset) is built by skel_assets.py."""

import json

import numpy as np
import pytest
import skel_assets as sa
from conftest import as_np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt
from test_cli import assert_fails, out_samples, relax

ARM, FORE = "/Shot/Limb/Arm", "/Shot/Limb/Fore"
MESHES = [ARM, FORE]


@pytest.fixture
def shot(tmp_path):
    d = tmp_path / "asset"
    d.mkdir()
    limb = sa.author_limb(d / "limb.usda")
    return sa.author_shot(d / "shot.usda", limb)


def prims_flags(*meshes):
    return [a for m in meshes for a in ("--prim", m)]


def test_the_oracles_agree_and_the_asset_moves(shot):
    """BakeSkinning and SkinningQuery.ComputeSkinnedPoints agree where no blend shape acts (Fore), and the asset
    really is posed: every frame after the first (the bind pose) moves it, and the blend shape moves the arm."""
    baked = sa.baked_points(shot, MESHES)
    queried = sa.skinned_points(shot, FORE, sa.stage_times())
    stage = Usd.Stage.Open(str(shot))
    for t in sa.stage_times():
        np.testing.assert_array_equal(baked[FORE][t], queried[t])
        for m in MESHES if t > sa.stage_times()[0] else []:
            bind = as_np(UsdGeom.Mesh(stage.GetPrimAtPath(m)).GetPointsAttr().Get())
            assert np.abs(baked[m][t] - bind).max() > 0.2
    no_shape = sa.skinned_points(shot, ARM, sa.stage_times())
    assert np.abs(no_shape[sa.stage_times()[-1]] - baked[ARM][sa.stage_times()[-1]]).max() > 0.01


def test_envelope_zero_gives_the_baked_skinning(cli, shot, tmp_path):
    """--envelope 0 writes the skinned input: BakeSkinning's points at every stage time (layer offset applied)."""
    out = tmp_path / "o.usda"
    layer = relax(cli, shot, out, *prims_flags(*MESHES), "--envelope", "0")
    baked = sa.baked_points(shot, MESHES)
    for m in MESHES:
        got = {t: as_np(v) for t, v in out_samples(layer, m).items()}
        assert sorted(got) == sa.stage_times()
        for t in sa.stage_times():
            np.testing.assert_array_equal(got[t], baked[m][t], err_msg=f"{m} at {t}")


def bindings(stage):
    """{mesh: skeleton} of every mesh UsdSkel.Cache skins on the stage."""
    cache = UsdSkel.Cache()
    out = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Root):
            root = UsdSkel.Root(prim)
            cache.Populate(root, Usd.PrimDefaultPredicate)
            for b in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate):
                for q in b.GetSkinningTargets():
                    out[str(q.GetPrim().GetPath())] = str(b.GetSkeleton().GetPrim().GetPath())
    return out


def file_digests(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("ext", ["usda", "usdc"])
def test_the_composed_stage_shows_the_relaxed_points_not_skinned_again(cli, shot, out_dir, ext):
    """The preview composes the relaxed layer over the shot: pxr's UsdSkel.Cache no longer skins the relaxed mesh
    (its skel:skeleton is blocked), the composed points are the relaxed ones at every frame, BakeSkinning of the
    preview leaves them alone, the mesh that was not relaxed stays skinned, and the inputs are untouched."""
    before = file_digests(shot.parent)
    out, preview, report = out_dir / f"arm.{ext}", out_dir / "preview.usda", out_dir / "r.json"
    layer = relax(cli, shot, out, "--prim", ARM, "--iterations", "10", "--preview", preview, "--report", report)
    assert file_digests(shot.parent) == before
    rel = layer.GetRelationshipAtPath(ARM + ".skel:skeleton")
    assert rel is not None and rel.targetPathList.isExplicit and list(rel.targetPathList.explicitItems) == []
    assert bindings(Usd.Stage.Open(str(shot))) == {ARM: "/Shot/Limb/Skel", FORE: "/Shot/Limb/Skel"}
    stage = Usd.Stage.Open(str(preview))
    assert bindings(stage) == {FORE: "/Shot/Limb/Skel"}
    relaxed = {t: as_np(v) for t, v in out_samples(layer, ARM).items()}
    baked = sa.baked_points(shot, MESHES)
    arm = UsdGeom.Mesh(stage.GetPrimAtPath(ARM))
    moved = 0.0
    for t in sa.stage_times():
        np.testing.assert_array_equal(as_np(arm.GetPointsAttr().Get(t)), relaxed[t])
        moved = max(moved, np.abs(relaxed[t] - baked[ARM][t]).max())
        assert np.abs(relaxed[t] - baked[ARM][t]).max() < 0.2  # relaxed, not thrown elsewhere
    assert moved > 1e-3  # and really relaxed
    # A consumer that bakes the preview's skinning skins Fore and leaves the relaxed arm as it is.
    rebaked = sa.baked_points(preview, MESHES)
    for t in sa.stage_times():
        np.testing.assert_array_equal(rebaked[ARM][t], relaxed[t])
        np.testing.assert_array_equal(rebaked[FORE][t], baked[FORE][t])
    rep = json.loads(report.read_text())["prims"][0]
    assert rep["skinned"]["skeleton"] == "/Shot/Limb/Skel" and rep["skinned"]["animation"] == "/Shot/Limb/Anim"
    assert "bind pose" in rep["rest"]
    assert 0 < rep["skinned"]["rigidVertices"] < rep["points"]


def test_a_relaxed_preview_is_not_skinned_again_when_relaxed_again(cli, shot, out_dir):
    """Relaxing the preview of a skinned run reads the relaxed points (the mesh is no longer bound)."""
    out, preview = out_dir / "a.usda", out_dir / "p.usda"
    first = relax(cli, shot, out, "--prim", ARM, "--iterations", "5", "--preview", preview)
    again = relax(cli, preview, out_dir / "b.usda", "--prim", ARM, "--envelope", "0", "--rest-time", "102")
    a = {t: as_np(v) for t, v in out_samples(first, ARM).items()}
    b = {t: as_np(v) for t, v in out_samples(again, ARM).items()}
    assert sorted(a) == sorted(b)
    for t in a:
        np.testing.assert_array_equal(a[t], b[t])


def edit_limb(shot, fn):
    """Author `fn(stage)` into the limb asset (the layer the shot references)."""
    stage = Usd.Stage.Open(str(shot.parent / "limb.usda"))
    fn(stage)
    stage.Save()


def arm_binding(stage):
    return UsdSkel.BindingAPI(stage.GetPrimAtPath("/Limb/Arm"))


def test_weights_not_summing_to_one_are_normalised_as_usdskel_does(cli, tmp_path, out_dir):
    """Weights scaled off 1 are normalised (UsdSkel.NormalizeWeights): the skinned input equals BakeSkinning of
    the same asset with pxr-normalised weights; the report counts the vertices. (BakeSkinning of the raw weights
    skins them as authored, which is not a pose.)"""
    d = tmp_path / "asset"
    d.mkdir()
    shot = sa.author_shot(d / "shot.usda", sa.author_limb(d / "limb.usda", normalised=False))
    fixed_dir = tmp_path / "fixed"
    fixed_dir.mkdir()
    fixed = sa.author_shot(fixed_dir / "shot.usda", sa.author_limb(fixed_dir / "limb.usda", normalised=False))
    stage = Usd.Stage.Open(str(fixed_dir / "limb.usda"))
    attr = arm_binding(stage).GetJointWeightsAttr()
    weights = Vt.FloatArray(attr.Get())
    assert UsdSkel.NormalizeWeights(weights, 4)
    attr.Set(weights)
    stage.Save()
    report = out_dir / "r.json"
    layer = relax(cli, shot, out_dir / "o.usda", "--prim", ARM, "--envelope", "0", "--report", report)
    want = sa.baked_points(fixed, [ARM])[ARM]
    raw = sa.baked_points(shot, [ARM])[ARM]
    for t, v in out_samples(layer, ARM).items():
        np.testing.assert_allclose(as_np(v), want[t], rtol=0, atol=1e-6)
        assert np.abs(as_np(v) - raw[t]).max() > 0.1
    skinned = json.loads(report.read_text())["prims"][0]["skinned"]
    assert skinned["normalisedWeights"] > 0


def animate(attr, value):
    for t in (1.0, 2.0):
        attr.Set(value * t, t)


BAD = {
    "joint index beyond the joints": (
        lambda s: arm_binding(s).GetJointIndicesAttr().Set(
            [7 if i == 41 else v for i, v in enumerate(arm_binding(s).GetJointIndicesAttr().Get())]),
        [ARM + ".primvars:skel:jointIndices", "= 7", "vertex 10", "3 joints"],
    ),
    "mismatched elementSize": (
        lambda s: arm_binding(s).GetJointIndicesAttr().SetMetadata("elementSize", 3),
        [ARM + ".primvars:skel:jointIndices", "elementSize 3"],
    ),
    "weights and indices of different lengths": (
        lambda s: arm_binding(s).GetJointWeightsAttr().Set(list(arm_binding(s).GetJointWeightsAttr().Get())[:-4]),
        [ARM + ".primvars:skel:jointWeights"],
    ),
    "no animation source": (
        lambda s: s.GetPrimAtPath("/Limb/Skel").GetRelationship("skel:animationSource").ClearTargets(True),
        ["/Shot/Limb/Skel.skel:animationSource", "not authored"],
    ),
    "an animation source that does not exist": (
        lambda s: s.GetPrimAtPath("/Limb/Skel").GetRelationship("skel:animationSource").SetTargets(["/Limb/Nope"]),
        ["/Shot/Limb/Skel.skel:animationSource", "/Shot/Limb/Nope", "not a SkelAnimation"],
    ),
    "animation arrays of the wrong length": (
        lambda s: UsdSkel.Animation(s.GetPrimAtPath("/Limb/Anim")).GetTranslationsAttr().Set(
            Vt.Vec3fArray([Gf.Vec3f(0)] * 2), 3.0),
        ["/Shot/Limb/Anim.translations", "2 values", "time 106", "3 joints"],
    ),
    "dual-quaternion skinning": (
        lambda s: arm_binding(s).CreateSkinningMethodAttr("dualQuaternion"),
        [ARM + ".primvars:skel:skinningMethod", "dual-quaternion"],
    ),
    "an animated mesh transform": (
        lambda s: animate(UsdGeom.Xformable(s.GetPrimAtPath("/Limb/Arm")).AddTranslateOp(), Gf.Vec3d(1, 0, 0)),
        [ARM + ".xformOp:translate", "animated"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_bindings_fail_in_one_line_writing_nothing(cli, shot, out_dir, case):
    edit, names = BAD[case]
    edit_limb(shot, edit)
    out = out_dir / "o.usda"
    result = cli.run("relax", shot, "-o", out, "--prim", ARM, "--preview", out_dir / "p.usda")
    assert_fails(result, out, "shot.usda", *names)


def test_info_lists_skeletons_animations_and_bound_meshes(cli, shot):
    r = cli.ok("info", shot)
    assert "skinned by /Shot/Limb/Skel (SkelRoot /Shot/Limb), posed by /Shot/Limb/Anim at 5 time samples" in r.stdout
    assert "/Shot/Limb/Skel  3 joints, animation /Shot/Limb/Anim" in r.stdout
    assert "/Shot/Limb/Anim  3 joints, 1 blend shapes, 5 time samples: 102, 104, 106, 108, 110" in r.stdout
    info = json.loads(cli.ok("info", "--json", shot).stdout)
    assert info["skeletons"] == [{"path": "/Shot/Limb/Skel", "joints": 3, "animation": "/Shot/Limb/Anim"}]
    assert info["animations"][0]["timeSamples"] == sa.stage_times()
    skinned = {m["path"]: m["skinned"] for m in info["meshes"]}
    assert skinned[ARM]["skeleton"] == "/Shot/Limb/Skel" and skinned[FORE]["timeSamples"] == sa.stage_times()


def test_patchrelaxapi_on_a_skinned_mesh_selects_and_sets_it(cli, shot, out_dir):
    """PatchRelaxAPI applied on the skinned mesh (in the shot) selects it with its settings, as on any mesh."""
    stage = Usd.Stage.Open(str(shot))
    prim = stage.GetPrimAtPath(ARM)
    prim.AddAppliedSchema("PatchRelaxAPI")
    prim.CreateAttribute("patchRelax:iterations", Sdf.ValueTypeNames.Int, custom=False).Set(3)
    stage.Save()
    report = out_dir / "r.json"
    layer = relax(cli, shot, out_dir / "o.usda", "--report", report)
    rep = json.loads(report.read_text())["prims"]
    assert [p["path"] for p in rep] == [ARM] and rep[0]["settings"]["iterations"] == 3
    assert sorted(out_samples(layer, ARM)) == sa.stage_times()
    explicit = relax(cli, shot, out_dir / "e.usda", "--prim", ARM, "--iterations", "3")
    for t, v in out_samples(explicit, ARM).items():
        np.testing.assert_array_equal(as_np(v), as_np(out_samples(layer, ARM)[t]))


@pytest.mark.parametrize("farm", [False, True])
def test_chunked_and_farm_runs_of_a_skinned_mesh_equal_a_single_run(cli, shot, tmp_path, farm):
    """Value clips cut the animation's samples; the top layer blocks skel:skeleton (clips carry values only), so the
    preview shows the clips' relaxed points, equal to a single run's at every frame."""
    flags = [*prims_flags(*MESHES), "--iterations", "4"]
    single = relax(cli, shot, tmp_path / "single.usda", *flags)
    out = tmp_path / "out"
    out.mkdir()
    top, preview = out / "top.usda", out / "view.usda"
    if farm:
        cli.ok("farm", "plan", shot, "-o", top, "--chunk-frames", 2, "--engine", "local", "--workers", 1, *flags)
        root = Sdf.Layer.CreateNew(str(preview))
        root.subLayerPaths = [str(top), str(shot)]
        root.Save()
    else:
        cli.ok("relax", shot, "-o", top, "--chunk-frames", 2, "--preview", preview, *flags)
    clips = sorted(p.name for p in (out / "top.clips").iterdir() if p.suffix == ".usdc")
    assert len(clips) == 3, clips
    layer = Sdf.Layer.FindOrOpen(str(top))
    for m in MESHES:
        rel = layer.GetRelationshipAtPath(m + ".skel:skeleton")
        assert rel is not None and list(rel.targetPathList.explicitItems) == []
    stage = Usd.Stage.Open(str(preview))
    assert bindings(stage) == {}
    for m in MESHES:
        want = out_samples(single, m)
        pts = UsdGeom.Mesh(stage.GetPrimAtPath(m)).GetPointsAttr()
        for t in sa.stage_times():
            assert as_np(pts.Get(t)).tobytes() == as_np(want[t]).tobytes(), (m, t)


def test_a_rigidly_deformed_mesh_gets_the_baked_rigid_transform(cli, shot, out_dir):
    """Constant-interpolation influences (rigid deformation): BakeSkinning bakes a transform onto the mesh; the
    points patchrelax reads are the bind points through it, to float precision (measured: 4.4e-7)."""
    def rigid(stage):
        b = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Limb/Fore"))
        b.CreateJointIndicesPrimvar(True, 2).Set([1, 0])
        b.CreateJointWeightsPrimvar(True, 2).Set([0.7, 0.3])
    edit_limb(shot, rigid)
    layer = relax(cli, shot, out_dir / "o.usda", "--prim", FORE, "--envelope", "0")
    stage = Usd.Stage.Open(str(shot))
    stage.SetEditTarget(stage.GetSessionLayer())
    assert UsdSkel.BakeSkinning(stage.Traverse(), Gf.Interval(sa.stage_times()[0], sa.stage_times()[-1]))
    fore = stage.GetPrimAtPath(FORE)
    bind = UsdGeom.Mesh(fore).GetPointsAttr().Get()
    for t, v in out_samples(layer, FORE).items():
        xf = UsdGeom.Xformable(fore).ComputeLocalToWorldTransform(t)
        want = np.array([xf.Transform(Gf.Vec3d(*map(float, p))) for p in bind], dtype=np.float32)
        np.testing.assert_allclose(as_np(v), want, rtol=0, atol=1e-6)
        if t > sa.stage_times()[0]:
            assert np.abs(as_np(v) - as_np(bind)).max() > 0.1


BLENDER = sa.REPO_DATA / "limb_blender.usda"
CYLINDER = "/root/Rig/Tube/Cylinder"


def test_blenders_usd_export_is_skinned_as_pxr_bakes_it_and_shows_relaxed(cli, tmp_path):
    """An armature-rigged tube written by Blender 5.0.1's USD exporter (tests/data/skel/blender_limb.py; nobody here
    wrote the exporter): the skinned input equals BakeSkinning bit for bit at its 6 frames, and the preview shows the
    relaxed mesh, no longer bound."""
    src = tmp_path / "limb_blender.usda"
    src.write_bytes(BLENDER.read_bytes())
    out = tmp_path / "out"
    out.mkdir()
    zero = relax(cli, src, out / "zero.usda", "--prim", CYLINDER, "--envelope", "0")
    stage = Usd.Stage.Open(str(src))
    stage.SetEditTarget(stage.GetSessionLayer())
    assert UsdSkel.BakeSkinning(stage.Traverse(), Gf.Interval(1, 6))
    baked = UsdGeom.Mesh(stage.GetPrimAtPath(CYLINDER)).GetPointsAttr()
    got = out_samples(zero, CYLINDER)
    assert sorted(got) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    for t, v in got.items():
        np.testing.assert_array_equal(as_np(v), as_np(baked.Get(t)), err_msg=f"time {t}")
    preview = out / "view.usda"
    layer = relax(cli, src, out / "relaxed.usdc", "--prim", CYLINDER, "--preview", preview)
    view = Usd.Stage.Open(str(preview))
    assert bindings(Usd.Stage.Open(str(src))) == {CYLINDER: "/root/Rig/Armature"}
    assert bindings(view) == {}
    mesh = UsdGeom.Mesh(view.GetPrimAtPath(CYLINDER))
    edges = mesh_edges(mesh.GetFaceVertexCountsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get())
    bind = as_np(UsdGeom.Mesh(stage.GetPrimAtPath(CYLINDER)).GetPointsAttr().Get())
    for t, v in out_samples(layer, CYLINDER).items():
        np.testing.assert_array_equal(as_np(mesh.GetPointsAttr().Get(t)), as_np(v))
        if t > 1:  # frame 1 is the bind pose: nothing to relax
            skinned, relaxed = stretch(as_np(baked.Get(t)), bind, edges), stretch(as_np(v), bind, edges)
            print(f"frame {t:g}: edge stretch {skinned:.4f} skinned, {relaxed:.4f} relaxed")


def mesh_edges(counts, indices):
    edges, k = set(), 0
    for c in counts:
        face = indices[k:k + c]
        k += c
        edges.update(tuple(sorted((face[i], face[(i + 1) % c]))) for i in range(c))
    return np.asarray(sorted(edges))


def stretch(points, rest, edges):
    """Mean relative change of the edge lengths from `rest`."""
    length = lambda p: np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1)
    return float(np.mean(np.abs(length(points) / length(rest) - 1)))


def test_transformed_meshes_and_skeletons_are_skinned_into_the_mesh_space(cli, shot, out_dir):
    """A mesh and a skeleton with their own (different) transforms below the SkelRoot: the skinned points are moved
    from skeleton space into the mesh's space, as BakeSkinning does (float precision: 1e-5 on points up to 6)."""
    def transforms(stage):
        arm = UsdGeom.Xformable(stage.GetPrimAtPath("/Limb/Arm"))
        arm.AddTranslateOp().Set(Gf.Vec3d(1.0, -0.5, 0.25))
        arm.AddRotateXYZOp().Set(Gf.Vec3f(10, 20, 30))
        arm.AddScaleOp(opSuffix="s").Set(Gf.Vec3f(1.5, 1.5, 1.5))
        skel = UsdGeom.Xformable(stage.GetPrimAtPath("/Limb/Skel"))
        skel.AddOrientOp().Set(Gf.Quatf(0.9238795, 0, 0.3826834, 0))
        skel.AddTranslateOp(opSuffix="t").Set(Gf.Vec3d(0, 1, 0))
        skel.AddTransformOp(opSuffix="m", isInverseOp=False).Set(Gf.Matrix4d().SetScale(Gf.Vec3d(2, 1, 1)))
    edit_limb(shot, transforms)
    layer = relax(cli, shot, out_dir / "o.usda", *prims_flags(*MESHES), "--envelope", "0")
    baked = sa.baked_points(shot, MESHES)
    for m in MESHES:
        for t, v in out_samples(layer, m).items():
            np.testing.assert_allclose(as_np(v), baked[m][t], rtol=0, atol=1e-5, err_msg=f"{m} at {t}")


def test_inbetween_shapes_blend_as_usdskel_does(cli, shot, out_dir):
    """Two inbetweens (weights -0.3 and 0.4) on the arm's blend shape, driven at 0, 0.3, 0.6, 0.9, 1.2: below,
    between and beyond the breakpoints; the skinned input equals BakeSkinning's bit for bit."""
    def inbetweens(stage):
        shape = UsdSkel.BlendShape(stage.GetPrimAtPath("/Limb/Arm/bulge"))
        offsets = np.asarray(shape.GetOffsetsAttr().Get())
        for name, w, scale in (("pinch", -0.3, (0.0, -1.0, 0.5)), ("mid", 0.4, (0.3, 2.0, -1.0))):
            b = shape.CreateInbetween(name)
            b.SetWeight(w)
            b.SetOffsets(Vt.Vec3fArray.FromNumpy((offsets * np.asarray(scale, dtype=np.float32)[None, :]) + 0.01))
    edit_limb(shot, inbetweens)
    layer = relax(cli, shot, out_dir / "o.usda", "--prim", ARM, "--envelope", "0")
    baked = sa.baked_points(shot, [ARM])[ARM]
    plain = sa.skinned_points(shot, ARM, sa.stage_times())
    for t, v in out_samples(layer, ARM).items():
        np.testing.assert_array_equal(as_np(v), baked[t], err_msg=f"time {t}")
        if t > sa.stage_times()[0]:
            assert np.abs(baked[t] - plain[t]).max() > 0.01  # the shapes act


def test_frames_outside_the_range_are_the_skinned_points(cli, shot, out_dir):
    """With --frames, the other samples are written as UsdSkel skins them (the block turns skinning off at every
    time), so the composed stage shows the skinned pose there and the relaxed one inside the range."""
    report = out_dir / "r.json"
    layer = relax(cli, shot, out_dir / "o.usda", "--prim", ARM, "--frames", "104:106", "--report", report)
    baked = sa.baked_points(shot, [ARM])[ARM]
    got = out_samples(layer, ARM)
    assert sorted(got) == sa.stage_times()
    for t, v in got.items():
        if 104 <= t <= 106:
            assert np.abs(as_np(v) - baked[t]).max() > 1e-4
        else:
            np.testing.assert_array_equal(as_np(v), baked[t])
    rep = json.loads(report.read_text())["prims"][0]
    assert rep["frames"] == [104.0, 106.0] and rep["copiedFrames"] == [102.0, 108.0, 110.0]
