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
