"""Chunked output as value clips (`relax --chunk-frames`, `farm plan`, `farm assemble`), checked with Pixar's USD:
the clips composed by pxr equal a single run bit for bit at every stage time, also between samples, with a layer
offset and a non-integer frame rate in the input; bad input is refused in one line with nothing written.

The Slurm test runs only when scripts/test-farm has started a Slurm on localhost (PATCHRELAX_SLURM=1)."""

import json
import os
import shutil
import subprocess
import time

import numpy as np
import pytest
from conftest import (Sdf, Usd, UsdGeom, apply_patchrelax, define_mesh, grid_pose, grid_rest, grid_topology,
                      set_layer_metadata, vec3f)

ATTRS = ("points", "extent", "normals")


def build_anim(root):
    """shot.usda (tcps/fps 23.976) sublayers anim.usdc with offset 1000.5 and scale 0.3: /World/a has 12
    samples and faceVarying normals, /World/b has 5 samples at other times; both apply PatchRelaxAPI."""
    rest = grid_rest()
    s = Usd.Stage.CreateNew(str(root / "anim.usdc"))
    UsdGeom.Xform.Define(s, "/World")
    a = define_mesh(s, "/World/a", samples={k: grid_pose(rest, k) for k in range(1, 13)})
    a.CreateNormalsAttr([(0.0, 0.0, 1.0)] * 64)
    a.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    b = define_mesh(s, "/World/b", samples={k + 0.5: grid_pose(rest, 20 + k) for k in (2, 3, 5, 8, 9)})
    for m in (a, b):
        m.GetPrim().CreateAttribute("restPoints", Sdf.ValueTypeNames.Point3fArray).Set(vec3f(rest))
        apply_patchrelax(m.GetPrim(), iterations=3, layout="restAttr", restAttr="restPoints")
    s.Save()
    s = Usd.Stage.CreateNew(str(root / "shot.usda"))
    set_layer_metadata(s, 1000, 1005, tcps=23.976, fps=23.976)
    layer = s.GetRootLayer()
    layer.subLayerPaths.append("./anim.usdc")
    layer.subLayerOffsets[0] = Sdf.LayerOffset(1000.5, 0.3)
    s.Save()
    return root / "shot.usda"


@pytest.fixture
def anim(tmp_path):
    d = tmp_path / "anim"
    d.mkdir()
    return build_anim(d)


def composed(root, layer, shot):
    """A stage of `layer` over the input shot, in memory, with the shot's time codes per second (else USD would
    rescale the sublayers' times)."""
    sub = Sdf.Layer.CreateAnonymous(".usda")
    shot_layer = Sdf.Layer.FindOrOpen(str(shot))
    sub.timeCodesPerSecond = shot_layer.timeCodesPerSecond
    sub.framesPerSecond = shot_layer.framesPerSecond
    sub.subLayerPaths.append(str(layer))
    sub.subLayerPaths.append(str(shot))
    return Usd.Stage.Open(sub)


def probe_times(stage, prims):
    """Every sample time, the midpoints between them and a time before and after."""
    ts = sorted({t for p in prims for t in stage.GetPrimAtPath(p).GetAttribute("points").GetTimeSamples()})
    mids = [(x + y) / 2 for x, y in zip(ts, ts[1:])] + [(2 * x + y) / 3 for x, y in zip(ts, ts[1:])]
    return ts, sorted(ts + mids + [ts[0] - 1.0, ts[-1] + 1.0])


def assert_same(shot, single, top, prims=("/World/a", "/World/b")):
    a, b = composed(None, single, shot), composed(None, top, shot)
    samples, times = probe_times(a, prims)
    assert len(samples) >= 12
    checked = 0
    for p in prims:
        for name in ATTRS:
            x, y = a.GetPrimAtPath(p).GetAttribute(name), b.GetPrimAtPath(p).GetAttribute(name)
            if not x.HasValue():
                continue
            assert y.HasValue(), f"{p}.{name} has no value in the clips"
            assert x.GetMetadata("interpolation") == y.GetMetadata("interpolation")
            for t in times:
                u, v = np.asarray(x.Get(t)), np.asarray(y.Get(t))
                assert u.dtype == v.dtype and u.tobytes() == v.tobytes(), f"{p}.{name} differs at time {t!r}"
                checked += 1
    assert checked > 100


@pytest.mark.parametrize("chunk", [1, 7, 100])
def test_chunked_output_equals_a_single_run_at_every_time(cli, anim, tmp_path, chunk):
    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single)
    top = tmp_path / "out" / "shot.relaxed.usda"
    top.parent.mkdir()
    preview = tmp_path / "out" / "view.usda"
    cli.ok("relax", anim, "-o", top, "--chunk-frames", chunk, "--preview", preview)
    clips = sorted(p.name for p in (tmp_path / "out" / "shot.relaxed.clips").iterdir())
    union = 17  # 12 + 5 distinct sample times
    assert len([c for c in clips if c.endswith(".usdc")]) == -(-union // chunk), clips
    assert "shot.relaxed.manifest.usda" in clips
    # Paths in the top layer are relative; it carries the provenance and the input layer's metadata.
    layer = Sdf.Layer.FindOrOpen(str(top))
    assert layer.timeCodesPerSecond == pytest.approx(23.976)
    clip_set = layer.GetPrimAtPath("/World/a").GetInfo("clips")["default"]
    assert all(str(p.path).startswith("./shot.relaxed.clips/") for p in clip_set["assetPaths"])
    assert layer.customLayerData["patchRelax"]["frames"].startswith("all (value clips")
    assert_same(anim, single, top)
    # The preview composes the clips too.
    view = Usd.Stage.Open(str(preview))
    single_stage = composed(None, single, anim)
    for t in (1000.8, 1002.95):
        got = np.asarray(view.GetPrimAtPath("/World/a").GetAttribute("points").Get(t))
        want = np.asarray(single_stage.GetPrimAtPath("/World/a").GetAttribute("points").Get(t))
        assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize("chunk", [None, 7])
def test_hollow_input_reads_equal_full_reads(cli, anim, tmp_path, chunk):
    """`--hollow-above 0` reads the input's .usdc hollow (points samples read from the file one at a time, as for
    layers of 16 MiB and more): the output equals that of a full read bit for bit at every time, single or
    chunked, through the sublayer offset and scale."""
    full = tmp_path / "full.usda"
    cli.ok("relax", anim, "-o", full)
    hollow = tmp_path / "hollow.usda"
    cli.ok("relax", anim, "-o", hollow, "--hollow-above", 0, *(["--chunk-frames", chunk] if chunk else []))
    assert_same(anim, full, hollow)


def test_hollow_clip_layers_fall_back_to_a_full_read(cli, anim, tmp_path):
    """An input whose points come from value clips that are read hollow (here our own chunked output, re-relaxed):
    the clips' samples are not where openusd's own samples would come from, so the value comes from a full read
    of the stage; the output equals that of a run without hollow reads."""
    top = tmp_path / "c" / "top.usda"
    top.parent.mkdir()
    cli.ok("relax", anim, "-o", top, "--chunk-frames", 5)
    topo = Sdf.Layer.CreateNew(str(tmp_path / "c" / "topo.usda"))
    topo.TransferContent(Sdf.Layer.FindOrOpen(str(anim.parent / "anim.usdc")))
    for p in ("/World/a", "/World/b"):
        path = topo.GetAttributeAtPath(p + ".points").path
        for t in list(topo.ListTimeSamplesForPath(path)):
            topo.EraseTimeSample(path, t)
    topo.Save()
    root = Sdf.Layer.CreateNew(str(tmp_path / "c" / "root.usda"))
    root.timeCodesPerSecond = root.framesPerSecond = 23.976
    root.subLayerPaths.append("./top.usda")
    root.subLayerPaths.append("./topo.usda")
    root.subLayerOffsets[1] = Sdf.LayerOffset(1000.5, 0.3)
    root.Save()
    outs = []
    for name, extra in (("full", []), ("hollow", ["--hollow-above", 0])):
        out = tmp_path / f"{name}.usda"
        cli.ok("relax", tmp_path / "c" / "root.usda", "-o", out, "--prim", "/World/a", *extra)
        outs.append(Sdf.Layer.FindOrOpen(str(out)))
    path = Sdf.Path("/World/a.points")
    times = outs[0].ListTimeSamplesForPath(path)
    assert len(times) == 12 and times == outs[1].ListTimeSamplesForPath(path)
    for t in times:
        a, b = (np.asarray(layer.QueryTimeSample(path, t)) for layer in outs)
        assert a.size == 75 and a.tobytes() == b.tobytes(), t


def test_clips_over_weaker_samples_are_refused_naming_both_layers(cli, anim, tmp_path):
    """A chunked run's `--preview` sublayers its clips over the input's samples. Pixar's USD shows the clips (its
    resolve info says value clips); openusd 0.6.0 takes local timeSamples before clips, so it would read the
    input's points. Relaxing that stage is refused naming both layers, instead of relaxing points usdview does not
    show; the flattened stage relaxes."""
    top = tmp_path / "c" / "top.usda"
    top.parent.mkdir()
    preview = tmp_path / "c" / "view.usda"
    cli.ok("relax", anim, "-o", top, "--chunk-frames", 5, "--preview", preview)
    view = Usd.Stage.Open(str(preview))
    attr = view.GetPrimAtPath("/World/a").GetAttribute("points")
    assert attr.GetResolveInfo(attr.GetTimeSamples()[0]).GetSource() == Usd.ResolveInfoSourceValueClips
    again = tmp_path / "again.usda"
    r = cli.run("relax", preview, "-o", again)
    assert r.returncode == 1, r.stderr
    assert "value clips authored on /World/" in r.stderr and "top.usda" in r.stderr, r.stderr
    assert "anim.usdc" in r.stderr and "usdcat --flatten" in r.stderr, r.stderr
    assert not again.exists()
    flat = tmp_path / "flat.usda"
    view.Export(str(flat))
    cli.ok("relax", flat, "-o", again)


def test_the_check_can_fail(cli, anim, tmp_path):
    """The equality check sees a one-ulp change in one clip sample."""
    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single)
    top = tmp_path / "shot.relaxed.usda"
    cli.ok("relax", anim, "-o", top, "--chunk-frames", 7)
    clip = sorted((tmp_path / "shot.relaxed.clips").glob("*.usdc"))[1]
    layer = Sdf.Layer.FindOrOpen(str(clip))
    attr = layer.GetAttributeAtPath("/World/a.points")
    t = sorted(layer.ListTimeSamplesForPath(attr.path))[2]
    pts = np.asarray(layer.QueryTimeSample(attr.path, t)).copy()
    pts[3, 1] = np.nextafter(pts[3, 1], np.float32(np.inf))
    layer.SetTimeSample(attr.path, t, pts)
    layer.Save()
    with pytest.raises(AssertionError, match="differs at time"):
        assert_same(anim, single, top)


def test_local_farm_equals_a_single_run(cli, anim, tmp_path):
    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single, "--iterations", 5)
    top = tmp_path / "farm.usda"
    r = cli.ok("farm", "plan", anim, "-o", top, "--chunk-frames", 4, "--engine", "local", "--workers", 2,
               "--iterations", 5)
    assert "assembled 5 clips" in r.stdout
    tasks = sorted((tmp_path / "farm.farm" / "tasks").iterdir())
    assert len(tasks) == 5
    assert "--clip" in tasks[0].read_text() and "--iterations 5" in tasks[0].read_text()
    plan = json.loads((tmp_path / "farm.farm" / "plan.json").read_text())
    assert plan["chunkFrames"] == 4 and len(plan["chunks"]) == 5
    assert_same(anim, single, top)


def test_a_missing_or_corrupt_chunk_is_named_and_nothing_written(cli, anim, tmp_path):
    top = tmp_path / "farm.usda"
    cli.ok("farm", "plan", anim, "-o", top, "--chunk-frames", 6, "--engine", "slurm")
    tasks = sorted((tmp_path / "farm.farm" / "tasks").iterdir())
    assert len(tasks) == 3
    for t in tasks[:2]:
        subprocess.run(["sh", str(t)], check=True, capture_output=True)
    r = cli.run("farm", "assemble", top)
    assert r.returncode == 1 and "chunk 2" in r.stderr and "missing" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not top.exists()
    subprocess.run(["sh", str(tasks[2])], check=True, capture_output=True)
    clip = sorted((tmp_path / "farm.clips").glob("*.usdc"))[1]
    good = clip.read_bytes()
    clip.write_bytes(good[: len(good) // 2])
    r = cli.run("farm", "assemble", top)
    assert r.returncode == 1 and "chunk 1" in r.stderr and clip.name in r.stderr, r.stderr
    assert not top.exists() and not (tmp_path / "farm.clips" / "farm.manifest.usda").exists()
    # A clip of another chunk in its place: the samples do not match.
    shutil.copy(sorted((tmp_path / "farm.clips").glob("*.usdc"))[0], clip)
    r = cli.run("farm", "assemble", top)
    assert r.returncode == 1 and "chunk 1" in r.stderr and "no sample at time" in r.stderr, r.stderr
    assert not top.exists()
    clip.write_bytes(good)
    cli.ok("farm", "assemble", top)
    assert top.exists()


def test_chunk_size_zero_refused(cli, anim, tmp_path):
    for args in (["relax", anim, "-o", tmp_path / "o.usda"], ["farm", "plan", anim, "-o", tmp_path / "o.usda",
                                                              "--engine", "local"]):
        r = cli.run(*args, "--chunk-frames", 0)
        assert r.returncode == 2 and "at least 1" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == [tmp_path / "anim"]


def test_a_frame_range_without_samples_refused(cli, anim, tmp_path):
    r = cli.run("relax", anim, "-o", tmp_path / "c.usdc", "--frames", "2000:2001", "--clip")
    assert r.returncode == 1 and "no points samples" in r.stderr and "2000:2001" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == [tmp_path / "anim"]


def test_an_existing_clip_folder_needs_force_and_is_replaced_whole(cli, anim, tmp_path):
    top = tmp_path / "o.usda"
    cli.ok("relax", anim, "-o", top, "--chunk-frames", 5)
    folder = tmp_path / "o.clips"
    (folder / "stray.txt").write_text("from another run")
    before = sorted(p.name for p in folder.iterdir())
    r = cli.run("relax", anim, "-o", top, "--chunk-frames", 3)
    assert r.returncode == 1 and "o.clips" in r.stderr and "--force" in r.stderr, r.stderr
    assert sorted(p.name for p in folder.iterdir()) == before
    r = cli.run("farm", "plan", anim, "-o", top, "--chunk-frames", 3, "--engine", "slurm")
    assert r.returncode == 1 and "--force" in r.stderr, r.stderr
    cli.ok("relax", anim, "-o", top, "--chunk-frames", 3, "--force")
    names = sorted(p.name for p in folder.iterdir())
    assert "stray.txt" not in names and len([n for n in names if n.endswith(".usdc")]) == 6
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], list(tmp_path.iterdir())


def test_a_top_layer_that_is_an_input_refused(cli, anim, tmp_path):
    before = anim.read_bytes()
    r = cli.run("relax", anim, "-o", anim, "--chunk-frames", 4)
    assert r.returncode == 1 and "input" in r.stderr, r.stderr
    r = cli.run("farm", "plan", anim, "-o", anim, "--chunk-frames", 4, "--engine", "local")
    assert r.returncode == 1 and "input" in r.stderr, r.stderr
    assert anim.read_bytes() == before
    assert not (anim.parent / "shot.clips").exists() and not (anim.parent / "shot.farm").exists()


def test_a_binary_top_layer_refused(cli, anim, tmp_path):
    r = cli.run("relax", anim, "-o", tmp_path / "o.usdc", "--chunk-frames", 4)
    assert r.returncode == 1 and ".usda" in r.stderr, r.stderr


def peak_kib(cmd):
    """VmHWM of a child process, from the kernel's rusage of the waited child."""
    code = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    r = subprocess.run(["python3", "-c", code, *map(str, cmd)], capture_output=True, text=True, check=True)
    return int(r.stdout)


def test_peak_memory_does_not_grow_with_the_shot(cli, tmp_path):
    """Coarse, the issue's shape: 8x the frames in chunks of 8 peaks within 1.5x of the 8-frame job (whole peaks,
    nothing subtracted). The 64-frame input (30 MB) is read hollow (its points samples one at a time, never the
    whole layer); the same shot in one piece holds every frame and breaks the bound, so the test can fail."""
    from conftest import grid_topology

    n = 200  # 40000 vertices
    counts, indices = grid_topology(n)
    rest = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="xy"), -1).reshape(-1, 2).astype(np.float32)
    rest = np.concatenate([rest, np.zeros((n * n, 1), np.float32)], 1)
    paths = {}
    for frames in (8, 64):
        s = Usd.Stage.CreateNew(str(tmp_path / f"in{frames}.usdc"))
        m = define_mesh(s, "/m", topology=(counts, indices))
        rng = np.random.default_rng(frames)
        for t in range(frames):
            m.GetPointsAttr().Set((rest + rng.normal(scale=0.1, size=rest.shape)).astype(np.float32), t)
        m.GetPrim().CreateAttribute("restPoints", Sdf.ValueTypeNames.Point3fArray).Set(vec3f(rest))
        apply_patchrelax(m.GetPrim(), iterations=1, layout="restAttr", restAttr="restPoints")
        s.Save()
        paths[frames] = tmp_path / f"in{frames}.usdc"
    b = cli.binary
    job8 = peak_kib([b, "relax", paths[8], "-o", tmp_path / "a.usdc", "--threads", 1])
    chunked = peak_kib([b, "relax", paths[64], "-o", tmp_path / "b.usda", "--chunk-frames", 8, "--threads", 1])
    whole = peak_kib([b, "relax", paths[64], "-o", tmp_path / "c.usdc", "--threads", 1])
    bound = 1.5 * job8
    print(f"peak KiB: job8 {job8} chunked64 {chunked} whole64 {whole} bound {bound:.0f}")
    assert chunked <= bound, (job8, chunked)
    assert whole > bound, (job8, whole)


@pytest.mark.skipif(os.environ.get("PATCHRELAX_SLURM") != "1",
                    reason="no Slurm on localhost: scripts/test-farm starts one and runs this test")
def test_slurm_array_job_equals_local_and_single_runs(cli, anim, tmp_path):
    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single)
    local = tmp_path / "local.usda"
    cli.ok("farm", "plan", anim, "-o", local, "--chunk-frames", 5, "--engine", "local")
    top = tmp_path / "slurm.usda"
    cli.ok("farm", "plan", anim, "-o", top, "--chunk-frames", 5, "--engine", "slurm")
    r = subprocess.run(["sh", str(tmp_path / "slurm.farm" / "submit-slurm.sh")], capture_output=True, text=True,
                       check=True)
    array, final = r.stdout.split()
    deadline = time.time() + 120
    state = ""
    while time.time() < deadline:
        out = subprocess.run(["scontrol", "show", "job", final], capture_output=True, text=True).stdout
        state = next((w.split("=", 1)[1] for w in out.split() if w.startswith("JobState=")), "")
        if state in ("COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY"):
            break
        time.sleep(0.5)
    logs = tmp_path / "slurm.farm" / "logs"
    assert state == "COMPLETED", (state, {p.name: p.read_text() for p in logs.iterdir()})
    assert len(list(logs.glob("task-*.log"))) == 4
    assert_same(anim, single, top)
    assert_same(anim, local, top)


@pytest.mark.skipif(not os.environ.get("PATCHRELAX_OPENCUE_PYTHON"),
                    reason="no Python with opencue-pyoutline: scripts/test-farm makes one and runs this test")
def test_opencue_job_file_runs_every_chunk_then_assembles(cli, anim, tmp_path):
    """The pyoutline job serialised without a Cuebot: a relax layer of one frame per chunk (range, chunk 1, the
    task command with #IFRAME#) and an assemble layer depending on it. Its commands, dispatched here frame by frame
    as Cuebot would, give the single run's result."""
    import xml.etree.ElementTree as ET

    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single)
    top = tmp_path / "cue.usda"
    cli.ok("farm", "plan", anim, "-o", top, "--chunk-frames", 6, "--engine", "opencue")
    env = dict(os.environ, OUTLINE_OUTLINE_SESSION_DIR=str(tmp_path / "sessions"))
    r = subprocess.run([os.environ["PATCHRELAX_OPENCUE_PYTHON"], str(tmp_path / "cue.farm" / "opencue-job.py"),
                        "--serialize"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    spec = ET.fromstring(r.stdout[r.stdout.index("<spec>"):])
    layers = {layer.get("name"): layer for layer in spec.iter("layer")}
    assert list(layers) == ["relax", "assemble"]
    relax = layers["relax"]
    assert relax.findtext("range") == "0-2" and relax.findtext("chunk") == "1"
    assert "#IFRAME#" in relax.findtext("cmd")
    depend = spec.find("depends/depend")
    assert depend.get("type") == "LAYER_ON_LAYER"
    assert (depend.findtext("deplayer"), depend.findtext("onlayer")) == ("assemble", "relax")
    first, last = map(int, relax.findtext("range").split("-"))
    for frame in range(first, last + 1):
        subprocess.run(relax.findtext("cmd").replace("#IFRAME#", str(frame)).split(), check=True,
                       capture_output=True)
    assert not top.exists()
    subprocess.run(layers["assemble"].findtext("cmd").split(), check=True, capture_output=True)
    assert_same(anim, single, top)


def test_clips_declared_only_through_their_manifest_are_read(cli, tmp_path):
    """A mesh whose `points` and `normals` no layer of the stage declares, their values in value clips whose
    manifest declares them: Pixar's USD reads the clips (openusd 0.6.0 alone reads nothing: "has no value").
    Relaxed like the flattened stage, bit for bit, normals recomputed, and the input is not modified."""
    rest = grid_rest()
    clip_paths = []
    for k in (1, 2):
        clip = Usd.Stage.CreateNew(str(tmp_path / f"clip{k}.usdc"))
        clip_mesh = UsdGeom.Mesh.Define(clip, "/World/a")
        clip_mesh.CreatePointsAttr().Set(vec3f(grid_pose(rest, k)), Usd.TimeCode(k))
        clip_mesh.CreateNormalsAttr().Set([(0.0, 0.0, 1.0)] * 25, Usd.TimeCode(k))
        clip.Save()
        clip_paths.append(Sdf.AssetPath(f"./clip{k}.usdc"))
    manifest = Sdf.Layer.CreateNew(str(tmp_path / "manifest.usda"))
    spec = Sdf.CreatePrimInLayer(manifest, "/World/a")
    spec.specifier = Sdf.SpecifierOver
    Sdf.AttributeSpec(spec, "points", Sdf.ValueTypeNames.Point3fArray)
    Sdf.AttributeSpec(spec, "normals", Sdf.ValueTypeNames.Normal3fArray)
    manifest.Save()
    shot = tmp_path / "shot.usda"
    s = Usd.Stage.CreateNew(str(shot))
    set_layer_metadata(s, 1, 2)
    UsdGeom.Xform.Define(s, "/World")
    mesh = UsdGeom.Mesh.Define(s, "/World/a")
    counts, indices = grid_topology()
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(indices)
    mesh.GetPrim().CreateAttribute("restPoints", Sdf.ValueTypeNames.Point3fArray).Set(vec3f(rest))
    apply_patchrelax(mesh.GetPrim(), iterations=3, layout="restAttr", restAttr="restPoints")
    clips = Usd.ClipsAPI(mesh.GetPrim())
    clips.SetClipAssetPaths(clip_paths)
    clips.SetClipPrimPath("/World/a")
    clips.SetClipActive([(1, 0), (2, 1)])
    clips.SetClipTimes([(1, 1), (2, 2)])
    clips.SetClipManifestAssetPath(Sdf.AssetPath("./manifest.usda"))
    s.Save()
    del s
    before = shot.read_bytes()
    composed_stage = Usd.Stage.Open(str(shot))
    attr = composed_stage.GetPrimAtPath("/World/a").GetAttribute("points")
    assert attr.GetTimeSamples() == [1.0, 2.0]  # Pixar's USD reads the clips
    assert not composed_stage.GetRootLayer().GetAttributeAtPath("/World/a.points")
    assert "2 time samples: 1, 2" in cli.ok("info", shot).stdout
    out, flat_out = tmp_path / "o.usda", tmp_path / "flat_o.usda"
    cli.ok("relax", shot, "-o", out)
    flat = tmp_path / "flat.usda"
    composed_stage.Export(str(flat))
    cli.ok("relax", flat, "-o", flat_out)
    got, want = Sdf.Layer.FindOrOpen(str(out)), Sdf.Layer.FindOrOpen(str(flat_out))
    for name in ("points", "normals"):
        path = Sdf.Path(f"/World/a.{name}")
        assert got.ListTimeSamplesForPath(path) == want.ListTimeSamplesForPath(path) == [1.0, 2.0], name
        for t in (1.0, 2.0):
            np.testing.assert_array_equal(np.asarray(got.QueryTimeSample(path, t)),
                                          np.asarray(want.QueryTimeSample(path, t)))
    relaxed = np.asarray(got.QueryTimeSample(Sdf.Path("/World/a.points"), 2.0))
    assert not np.array_equal(relaxed, np.asarray(grid_pose(rest, 2), np.float32))  # it did relax
    assert shot.read_bytes() == before
