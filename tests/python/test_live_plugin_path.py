"""`relax --live` warns when `PXR_PLUGINPATH_NAME` does not reach the patchrelax file-format plugin: without it
Pixar's USD cannot open the recipe and shows the `--preview` unrelaxed (checked here in pxr)."""

import os
import subprocess
from pathlib import Path

from conftest import REPO
from pxr import Usd, UsdGeom
from test_cli import settings_scene


def run_live(binary, src, out_dir, plugin_path):
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    if plugin_path is not None:
        env["PXR_PLUGINPATH_NAME"] = plugin_path
    args = [binary, "relax", src, "-o", out_dir / "r.patchrelax", "--live", "--preview", out_dir / "p.usda"]
    r = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0, r.stderr
    return r


def fake_install(root):
    """The plugin's install layout (`DIR/lib/usd/plugInfo.json` including `*/resources/`)."""
    usd = root / "lib" / "usd"
    (usd / "patchrelax" / "resources").mkdir(parents=True)
    (usd / "plugInfo.json").write_text((REPO / "usd_plugin/plugin/plugInfo.root.json").read_text())
    template = (REPO / "usd_plugin/plugin/plugInfo.json.in").read_text()
    (usd / "patchrelax/resources/plugInfo.json").write_text(
        template.replace("@PATCHRELAX_PLUGIN_LIBRARY_PATH@", "../../usdPatchRelax.so"))
    return usd


def test_warns_when_the_plugin_is_not_reached_and_the_preview_is_unrelaxed(binary, tmp_path, out_dir):
    src = settings_scene(tmp_path, iterations=3)
    r = run_live(binary, src, out_dir, os.environ.get("PXR_PLUGINPATH_NAME", ""))  # the schema only
    warnings = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "PXR_PLUGINPATH_NAME" in warnings[0] and "unrelaxed" in warnings[0], r.stderr
    assert "the preview shows relaxed points only there" in r.stdout
    # What the warning says is what pxr does here: the preview's points are the input's.
    preview, inp = Usd.Stage.Open(str(out_dir / "p.usda")), Usd.Stage.Open(str(src))
    got = UsdGeom.Mesh(preview.GetPrimAtPath("/Root/grid")).GetPointsAttr().Get(2.0)
    assert list(got) == list(UsdGeom.Mesh(inp.GetPrimAtPath("/Root/grid")).GetPointsAttr().Get(2.0))


def test_warns_without_the_variable(binary, tmp_path, out_dir):
    r = run_live(binary, settings_scene(tmp_path, iterations=3), out_dir, None)
    assert "PXR_PLUGINPATH_NAME is not set" in r.stderr


def test_no_warning_when_the_install_folder_is_on_the_path(binary, tmp_path, out_dir):
    usd = fake_install(tmp_path / "inst")
    r = run_live(binary, settings_scene(tmp_path, iterations=3), out_dir, f"{tmp_path / 'nothing'}:{usd}")
    assert "warning" not in r.stderr, r.stderr
