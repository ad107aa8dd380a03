"""Authored `velocities` and `accelerations` describe the input's motion, not the relaxed one: the output blocks
them (with a warning), so Pixar's USD resolves none on the preview and motion blur follows the relaxed points."""

import numpy as np
import pytest
from conftest import as_np, vec3f
from pxr import Sdf, Usd, UsdGeom
from test_cli import settings_scene

GRID = "/Root/grid"


def with_motion(src):
    stage = Usd.Stage.Open(str(src))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(GRID))
    n = len(mesh.GetPointsAttr().Get(1.0))
    for t in (1.0, 2.0):
        mesh.CreateVelocitiesAttr().Set(vec3f(np.full((n, 3), 24.0 * t)), t)
        mesh.CreateAccelerationsAttr().Set(vec3f(np.full((n, 3), 3.0)), t)
    stage.Save()
    return src


@pytest.mark.parametrize("out_name,flags", [("o.usda", []), ("o.usdc", []), ("o.usda", ["--chunk-frames", "1"])])
def test_velocities_and_accelerations_are_blocked_with_a_warning(cli, tmp_path, out_dir, out_name, flags):
    src = with_motion(settings_scene(tmp_path, iterations=3))
    preview = out_dir / "p.usda"
    r = cli.ok("relax", src, "-o", out_dir / out_name, "--preview", preview, *flags)
    warnings = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and GRID in warnings[0] and "velocities and accelerations blocked" in warnings[0]
    stage, src_stage = Usd.Stage.Open(str(preview)), Usd.Stage.Open(str(src))
    mesh, src_mesh = UsdGeom.Mesh(stage.GetPrimAtPath(GRID)), UsdGeom.Mesh(src_stage.GetPrimAtPath(GRID))
    for t in (1.0, 1.5, 2.0):
        assert src_mesh.GetVelocitiesAttr().Get(t) is not None  # the input has them
        assert mesh.GetVelocitiesAttr().Get(t) is None, f"stale velocities at {t}"
        assert mesh.GetAccelerationsAttr().Get(t) is None, f"stale accelerations at {t}"
    relaxed = as_np(mesh.GetPointsAttr().Get(2.0))
    assert not np.allclose(relaxed, as_np(src_mesh.GetPointsAttr().Get(2.0)))  # the points are relaxed


def test_no_warning_without_motion_attributes(cli, tmp_path, out_dir):
    r = cli.ok("relax", settings_scene(tmp_path, iterations=3), "-o", out_dir / "o.usda")
    assert "warning" not in r.stderr
    layer = Sdf.Layer.FindOrOpen(str(out_dir / "o.usda"))
    assert not layer.GetAttributeAtPath(f"{GRID}.velocities")
