"""`farm plan` / `farm assemble` do what their help says, checked with Pixar's USD: a clip relaxed with other settings
is refused, a re-plan with --force leaves no top layer naming gone clips, --live is refused, --preview is honoured
(written with the top layer), -o is documented as the .usda top layer it must be, and the output folder is
created."""

import subprocess

from pxr import Usd
from test_clips import anim, assert_same  # noqa: F401 (the fixture)


def plan(cli, anim, top, *flags, engine="slurm"):  # noqa: F811
    return cli.run("farm", "plan", anim, "-o", top, "--chunk-frames", 6, "--engine", engine, *flags)


def run_tasks(top):
    tasks = sorted((top.parent / f"{top.stem}.farm" / "tasks").iterdir())
    for t in tasks:
        subprocess.run(["sh", str(t)], check=True, capture_output=True)
    return tasks


def test_a_clip_relaxed_with_other_settings_is_refused(cli, anim, tmp_path):  # noqa: F811
    top = tmp_path / "farm.usda"
    assert plan(cli, anim, top, "--iterations", 3).returncode == 0
    tasks = run_tasks(top)
    # Rerun chunk 1 by hand with another iteration count, into its clip.
    words = tasks[1].read_text().splitlines()[-1].split()
    assert "--iterations" in words
    words[words.index("--iterations") + 1] = "7"
    subprocess.run(words[1:], check=True, capture_output=True)
    r = cli.run("farm", "assemble", top)
    assert r.returncode == 1 and "chunk 1" in r.stderr and "other settings" in r.stderr, r.stderr
    assert "iterations" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not top.exists()
    subprocess.run(["sh", str(tasks[1])], check=True, capture_output=True)
    cli.ok("farm", "assemble", top)


def test_replanning_with_force_leaves_no_stale_top_layer(cli, anim, tmp_path):  # noqa: F811
    top = tmp_path / "farm.usda"
    assert plan(cli, anim, top).returncode == 0
    run_tasks(top)
    cli.ok("farm", "assemble", top)
    assert top.exists()
    r = cli.run("farm", "plan", anim, "-o", top, "--chunk-frames", 4, "--engine", "slurm", "--force")
    assert r.returncode == 0, r.stderr
    # The old top layer named clips of 6 samples, which the new plan replaced.
    assert not top.exists(), "a top layer naming the replaced clips was left"
    run_tasks(top)
    cli.ok("farm", "assemble", top)
    stage = Usd.Stage.Open(str(top))
    assert stage is not None
    paths = stage.GetPrimAtPath("/World/a").GetMetadata("clips")["default"]["assetPaths"]
    assert all((tmp_path / p.path).is_file() for p in paths)


def test_live_is_refused(cli, anim, tmp_path):  # noqa: F811
    top = tmp_path / "farm.usda"
    r = plan(cli, anim, top, "--live")
    assert r.returncode != 0 and "--live" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim"]


def test_preview_is_written_with_the_top_layer(cli, anim, tmp_path):  # noqa: F811
    top, preview = tmp_path / "farm.usda", tmp_path / "farm.preview.usda"
    single = tmp_path / "single.usda"
    cli.ok("relax", anim, "-o", single, "--iterations", 3)
    r = cli.run("farm", "plan", anim, "-o", top, "--chunk-frames", 5, "--engine", "local", "--iterations", 3,
                "--preview", preview)
    assert r.returncode == 0, r.stderr
    assert preview.is_file()
    stage = Usd.Stage.Open(str(preview))
    layers = [layer.realPath for layer in stage.GetLayerStack()]
    assert str(top) in layers and str(anim) in layers
    assert_same(anim, single, top)


def test_help_lists_only_what_plan_accepts(cli):
    text = cli.ok("farm", "plan", "--help").stdout
    for flag in ("--live", "--report", "--keep-going", "--clip "):
        assert f"  {flag}" not in text, flag
    assert "--preview" in text
    out = text.split("-o, --output <OUTPUT>")[1].split("\n\n")[0]
    assert ".usda" in out and ".usdc or .usd (binary crate)" not in out, out
    r = cli.run("farm", "plan", "x.usda", "-o", "y.usdc", "--chunk-frames", 2, "--engine", "slurm")
    assert r.returncode != 0 and ".usda" in r.stderr


def test_the_output_folder_is_created(cli, anim, tmp_path):  # noqa: F811
    top = tmp_path / "new" / "deeper" / "farm.usda"
    r = plan(cli, anim, top)
    assert r.returncode == 0, r.stderr
    assert (top.parent / "farm.farm" / "plan.json").is_file() and (top.parent / "farm.clips").is_dir()
    # A refused plan does not leave the folder it would have created.
    r = plan(cli, anim, tmp_path / "other" / "two" / "farm.usda", "--live")
    assert r.returncode != 0 and not (tmp_path / "other").exists()
    r = plan(cli, tmp_path / "missing.usda", tmp_path / "other2" / "x" / "farm.usda")
    assert r.returncode != 0 and not (tmp_path / "other2").exists(), r.stderr
