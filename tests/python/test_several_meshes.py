"""Several meshes in one job, checked with Pixar's USD: one rest prim per mesh (`--rest-prim` once per `--prim`, in
the same order), ambiguous counts refused."""

import json

import numpy as np
from conftest import API, as_np, define_mesh, grid_pose, grid_rest, open_prim
from pxr import Sdf, Usd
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


def test_keep_going_relaxes_the_others_and_reports_the_failures(cli, tmp_path, out_dir):
    src = two_meshes(tmp_path)
    stage = Usd.Stage.Open(str(src))
    stage.GetPrimAtPath("/Root/b").CreateAttribute("patchRelax:iterations", Sdf.ValueTypeNames.Int).Set(0)
    stage.Save()
    out, report = out_dir / "o.usda", out_dir / "r.json"
    args = ["relax", src, "-o", out, "--rest-prim", "/Root/ra", "--prim", "/Root/a", "--prim", "/Root/b",
            "--rest-prim", "/Root/ra", "--prim", "/Root/missing", "--rest-prim", "/Root/ra"]
    # Without --keep-going the first failure stops the job and nothing is written.
    assert_fails(cli.run(*args), out, "/Root/missing")
    r = cli.run(*args, "--keep-going", "--report", report)
    assert r.returncode == 1, r.stderr
    lines = r.stderr.splitlines()
    assert any("/Root/b" in line and "iterations is 0" in line for line in lines), r.stderr
    assert any("/Root/missing" in line for line in lines), r.stderr
    assert "2 of 3 meshes not relaxed" in lines[-1], r.stderr
    data = json.loads(report.read_text())
    assert [p["path"] for p in data["prims"]] == ["/Root/a"]
    assert sorted(f["path"] for f in data["failed"]) == ["/Root/b", "/Root/missing"]
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    assert layer.GetPrimAtPath("/Root/a") and not layer.GetPrimAtPath("/Root/b")
    prim = open_prim(src, "/Root/a")
    rest = as_np(open_prim(src, "/Root/ra").GetAttribute("points").Get())
    assert_points_equal(as_np(out_samples(layer, "/Root/a")[1.0]), expected_points(cli, prim, 1.0, rest=rest))


def test_keep_going_with_nothing_relaxable_fails_and_writes_nothing(cli, tmp_path, out_dir):
    src = two_meshes(tmp_path)
    out = out_dir / "o.usda"
    r = cli.run("relax", src, "-o", out, "--prim", "/Root/x", "--prim", "/Root/y", "--keep-going", "--rest-current",
                "--alpha", 0)
    assert_fails(r, out, "none of the 2 meshes", "/Root/x")


def test_keep_going_skips_an_instanced_mesh(cli, shot, out_dir):
    s = Usd.Stage.Open(str(shot.shot))
    inst = s.DefinePrim("/World/Inst")
    inst.GetReferences().AddReference("./asset.usdc")
    inst.SetInstanceable(True)
    s.Save()
    proxy = "/World/Inst/Geo/grid"
    assert open_prim(shot.shot, proxy).HasAPI(API)
    out = out_dir / "o.usda"
    assert_fails(cli.run("relax", shot.shot, "-o", out), out, proxy)  # one instanced mesh stops the job
    r = cli.run("relax", shot.shot, "-o", out, "--keep-going")
    assert r.returncode == 1 and proxy in r.stderr, r.stderr
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    assert layer.GetPrimAtPath(shot.grid) and not layer.GetPrimAtPath(proxy)
