"""The patchrelax file-format plugin in a Usd host: usd-core 26.8 (Pixar's monolithic wheel) loading the .so built
against the split 26.8 packages, its NEEDED entries rewritten to usd-core's libusd_ms by scripts/test-usd-plugin
(a rehearsal of a real Usd host such as usdview, which would build the plugin against its own USD). A preview stage
sublayering a recipe over the shot, with a layer offset, composes through UsdGeom.Mesh the points `patchrelax
relax` writes, bit for bit, at every stage time; PatchRelaxAPI settings (the talk's and those beyond it) change the
result as they change the CLI's;
`relax --live` writes a recipe whose preview composes the baked result; bad recipes are composition errors naming
the recipe and the reason, the stage composes without them, and the host keeps working.
"""

import array

import pytest
from conftest import cli, recipe
from pxr import Sdf, Usd, UsdGeom

OFFSET = 10.0
MESH = "/Demo/Tube"


def preview(folder, name, top, offset=OFFSET, under="demo.usda"):
    """NAME.usda sublayering TOP over UNDER (None: TOP alone), each shifted by OFFSET frames."""
    layer = Sdf.Layer.CreateNew(str(folder / f"{name}.usda"))
    layer.subLayerPaths.append(str(top))
    if under is not None:
        layer.subLayerPaths.append(str(folder / under))
    for i in range(len(layer.subLayerPaths)):
        layer.subLayerOffsets[i] = Sdf.LayerOffset(offset)
    layer.Save()
    return str(folder / f"{name}.usda")


def bits(values):
    if values is None:
        return None
    return array.array("f", [c for v in values for c in v]).tobytes()


def mesh_values(stage, times):
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(MESH))
    assert mesh, f"{MESH} is not a Mesh on {stage}"
    return {
        t: (bits(mesh.GetPointsAttr().Get(t)), bits(mesh.GetExtentAttr().Get(t)), bits(mesh.GetNormalsAttr().Get(t)))
        for t in times
    }


def stage_times(stage):
    times = UsdGeom.Mesh(stage.GetPrimAtPath(MESH)).GetPointsAttr().GetTimeSamples()
    assert len(times) == 5
    # The samples and the half frames between them (interpolated by USD from the same samples).
    return sorted(set(times) | {t + 0.5 for t in times[:-1]})


def test_preview_stage_composes_the_cli_points_bit_for_bit(shot):
    r = recipe(shot, "usd-bare", input="demo.usda")
    cli("relax", "demo.usda", "-o", "usd-cli.usdc", cwd=shot)
    live = Usd.Stage.Open(preview(shot, "usd-live", r))
    baked = Usd.Stage.Open(preview(shot, "usd-baked", shot / "usd-cli.usdc"))
    assert not live.GetCompositionErrors(), live.GetCompositionErrors()
    times = stage_times(live)
    assert times[0] == 1 + OFFSET, times
    got, want = mesh_values(live, times), mesh_values(baked, times)
    assert got == want
    # The plugin's samples are the CLI layer's, shifted by the offset, bit for bit.
    cli_layer = Sdf.Layer.FindOrOpen(str(shot / "usd-cli.usdc"))
    for t in UsdGeom.Mesh(live.GetPrimAtPath(MESH)).GetPointsAttr().GetTimeSamples():
        assert got[t][0] == bits(cli_layer.QueryTimeSample(f"{MESH}.points", t - OFFSET))
    # ... and relaxed: the input's own points differ.
    shot_stage = Usd.Stage.Open(preview(shot, "usd-input-only", shot / "demo.usda", under=None))
    assert mesh_values(shot_stage, times[:1]) != got and len(got) == len(times)


TUNED = {
    "talk": [
        ("patchRelax:alpha", Sdf.ValueTypeNames.Double, 0.3),
        ("patchRelax:iterations", Sdf.ValueTypeNames.Int, 6),
        ("patchRelax:surfaceBlend", Sdf.ValueTypeNames.Double, 0.7),
    ],
    # Beyond the talk: the recipe runs the same schema reader, so the plugin honours them too.
    "issue12": [
        ("patchRelax:acceleration", Sdf.ValueTypeNames.Token, "nesterov"),
        ("patchRelax:maxFaceTurn", Sdf.ValueTypeNames.Double, 45.0),
        ("patchRelax:boundaryWeights", Sdf.ValueTypeNames.Token, "mirrored"),
        ("patchRelax:rotationSmoothing", Sdf.ValueTypeNames.Bool, False),
        ("patchRelax:layoutPrefilter", Sdf.ValueTypeNames.Int, 2),
    ],
}


@pytest.mark.parametrize("which", sorted(TUNED))
def test_patchrelaxapi_settings_change_the_result_like_the_cli(shot, which):
    tuned_usda = f"tuned-{which}.usda"
    stage = Usd.Stage.CreateNew(str(shot / tuned_usda))
    stage.GetRootLayer().subLayerPaths.append("./demo.usda")
    prim = stage.OverridePrim(MESH)
    assert prim.HasAPI("PatchRelaxAPI"), "PatchRelaxAPI is not registered (schema plugInfo.json not installed?)"
    for name, type_name, value in TUNED[which]:
        prim.CreateAttribute(name, type_name, False, Sdf.VariabilityUniform).Set(value)
    stage.GetRootLayer().Save()
    cli("relax", tuned_usda, "-o", f"usd-tuned-cli-{which}.usdc", cwd=shot)
    cli("relax", "demo.usda", "-o", f"usd-default-cli-{which}.usdc", cwd=shot)
    tuned_recipe = recipe(shot, f"tuned-{which}", input=tuned_usda)
    tuned = Usd.Stage.Open(preview(shot, f"usd-tuned-{which}", tuned_recipe, under=tuned_usda))
    default = Usd.Stage.Open(preview(shot, f"usd-default-{which}", recipe(shot, f"default-{which}", input="demo.usda")))
    tuned_cli = Usd.Stage.Open(
        preview(shot, f"usd-tuned-baked-{which}", shot / f"usd-tuned-cli-{which}.usdc", under=tuned_usda)
    )
    default_cli = Usd.Stage.Open(preview(shot, f"usd-default-baked-{which}", shot / f"usd-default-cli-{which}.usdc"))
    times = stage_times(tuned)
    assert mesh_values(tuned, times) == mesh_values(tuned_cli, times)
    assert mesh_values(default, times) == mesh_values(default_cli, times)
    assert mesh_values(tuned, times) != mesh_values(default, times)


def test_relax_live_writes_a_recipe_the_preview_composes(shot):
    cli("relax", "demo.usda", "-o", "live.patchrelax", "--live", "--preview", "live-preview.usda", "--alpha", "0.5",
        "--iterations", "9", cwd=shot)  # fmt: skip
    cli("relax", "demo.usda", "-o", "live-baked.usda", "--preview", "live-baked-preview.usda", "--alpha", "0.5",
        "--iterations", "9", cwd=shot)  # fmt: skip
    assert '"alpha": 0.5' in (shot / "live.patchrelax").read_text()
    live, baked = Usd.Stage.Open(str(shot / "live-preview.usda")), Usd.Stage.Open(str(shot / "live-baked-preview.usda"))
    assert live.GetRootLayer().subLayerPaths[0] == "./live.patchrelax"
    times = stage_times(live)
    assert mesh_values(live, times) == mesh_values(baked, times)


def test_relax_live_refuses_a_failing_job_and_writes_nothing(shot):
    r = cli("relax", "demo.usda", "-o", "live-bad.patchrelax", "--live", "--prim", "/Demo/Nope", cwd=shot, check=False)
    assert r.returncode == 1 and "/Demo/Nope" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (shot / "live-bad.patchrelax").exists()


BAD = [
    ("usd-missing-input", {"input": "nowhere.usda"}, "nowhere.usda: no such file"),
    ("usd-unknown-prim", {"input": "demo.usda", "prims": ["/Demo/Nope"]}, "/Demo/Nope"),
    ("usd-bad-setting", {"input": "demo.usda", "settings": {"envelope": 2}}, "envelope 2 is outside [0, 1]"),
]


def test_bad_recipes_are_composition_errors_and_the_host_keeps_working(shot):
    input_only = Usd.Stage.Open(preview(shot, "usd-plain", shot / "demo.usda", under=None))
    malformed = shot / "usd-malformed.patchrelax"
    malformed.write_text("patchrelax: yes")
    cases = [(name, recipe(shot, name, **fields), want) for name, fields, want in BAD]
    cases.append(("usd-malformed", malformed, "not a JSON recipe"))
    for name, path, want in cases:
        stage = Usd.Stage.Open(preview(shot, f"{name}-preview", path))
        errors = " ".join(str(e) for e in stage.GetCompositionErrors())
        assert f"cannot relax recipe @{path}@" in errors and want in errors, f"{name}: {errors}"
        # The stage composes without the recipe: the points are the shot's own.
        times = stage_times(stage)
        assert mesh_values(stage, times) == mesh_values(input_only, times), name
    # The host keeps working: a good recipe composes afterwards in the same process.
    good = Usd.Stage.Open(preview(shot, "usd-after-bad", recipe(shot, "usd-after-bad", input="demo.usda")))
    assert not good.GetCompositionErrors()
    assert mesh_values(good, stage_times(good)) != mesh_values(input_only, stage_times(good))


def test_usd_knows_the_format():
    fmt = Sdf.FileFormat.FindByExtension("patchrelax")
    assert fmt is not None and fmt.formatId == "patchrelax" and "patchrelax" in fmt.GetFileExtensions()
