"""Several meshes in one job, checked with Pixar's USD: one rest prim per mesh (`--rest-prim` once per `--prim`, in
the same order), ambiguous counts refused."""

import numpy as np
from conftest import API, as_np, define_mesh, grid_pose, grid_rest, open_prim
from pxr import Usd
from test_cli import assert_fails, assert_points_equal, expected_points, out_samples, relax


def two_meshes(tmp_path):
    """/Root/a and /Root/b (PatchRelaxAPI, samples at 1 and 2) with rests /Root/ra and /Root/rb that differ."""
    src = tmp_path / "two.usda"
    stage = Usd.Stage.CreateNew(str(src))
    rest = grid_rest()
    for name, k in (("a", 2), ("b", 5)):
        mesh = define_mesh(stage, f"/Root/{name}", samples={1: grid_pose(rest, k), 2: grid_pose(rest, k + 1)})
        mesh.GetPrim().ApplyAPI(API)
    define_mesh(stage, "/Root/ra", points=rest)
    define_mesh(stage, "/Root/rb", points=rest * np.float32([1.3, 0.8, 1.0]))
    stage.Save()
    return src


def test_one_rest_prim_per_prim_in_order(cli, tmp_path, out_dir):
    src = two_meshes(tmp_path)
    stage = Usd.Stage.Open(str(src))
    rests = {r: as_np(stage.GetPrimAtPath(r).GetAttribute("points").Get()) for r in ("/Root/ra", "/Root/rb")}
    layer = relax(cli, src, out_dir / "o.usda", "--prim", "/Root/a", "--prim", "/Root/b",
                  "--rest-prim", "/Root/ra", "--rest-prim", "/Root/rb")
    for prim_path, rest in (("/Root/a", "/Root/ra"), ("/Root/b", "/Root/rb")):
        prim = open_prim(src, prim_path)
        got = out_samples(layer, prim_path)
        for t in (1.0, 2.0):
            assert_points_equal(as_np(got[t]), expected_points(cli, prim, t, rest=rests[rest]))
    # Swapped order: the pairing follows the order, so the result changes.
    swapped = relax(cli, src, out_dir / "s.usda", "--prim", "/Root/a", "--prim", "/Root/b",
                    "--rest-prim", "/Root/rb", "--rest-prim", "/Root/ra")
    assert not np.allclose(as_np(out_samples(swapped, "/Root/a")[1.0]), as_np(out_samples(layer, "/Root/a")[1.0]))


def test_ambiguous_rest_prim_counts_refused(cli, tmp_path, out_dir):
    src = two_meshes(tmp_path)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", src, "-o", out, "--prim", "/Root/a", "--prim", "/Root/b",
                         "--rest-prim", "/Root/ra"), out, "--rest-prim", "ambiguous")
    assert_fails(cli.run("relax", src, "-o", out, "--prim", "/Root/a", "--rest-prim", "/Root/ra",
                         "--rest-prim", "/Root/rb"), out, "--rest-prim given 2 times for 1 --prim")
    # Without --prim the schema selects both meshes: one rest prim for both is ambiguous too.
    assert_fails(cli.run("relax", src, "-o", out, "--rest-prim", "/Root/ra"), out,
                 "/Root/a", "/Root/b", "ambiguous", "--rest-prim")
