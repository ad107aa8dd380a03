"""PatchRelaxAPI is a codeless schema that Pixar's USD registers from schemas/ (PXR_PLUGINPATH_NAME)."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import API, REPO, SETTINGS, build_simple, grid_pose, grid_rest, grid_topology, vec3f
from pxr import Plug, Sdf, Usd, UsdGeom

SCHEMAS = REPO / "schemas"

# The documented fallbacks; the Rust processor hard-codes the same values.
FALLBACKS = {
    "iterations": 200,
    "alpha": 1.0,
    "surfaceBlend": 0.0,
    "step": 0.5,
    "pinBoundary": False,
    "rotationMode": "frames",
    "layout": "restPrim",
    "restTime": None,  # no fallback: the earliest sample
    "restAttr": "primvars:rest",
    "maskPrimvar": "",
    "maskMode": "blend",
    "pinSubset": "",
    "tolerance": 0.001,
    # beyond the talk: the core's defaults
    "acceleration": "auto",
    "maxFaceTurn": 0.0,  # off
    "passBand": 0.0,  # off
    "layoutPrefilter": 0,  # off
    "boundaryWeights": "curled",
    "rotationSmoothing": True,
    "weldSeams": True,
    "divergenceGuard": True,
    "transfer": "spokes",
    "holdRigid": True,
    "literal": False,  # the stabilised method; true: the talk's
    "anchor": "tangential",
    "surfaceMode": "tangent",
}


@pytest.fixture
def stage():
    s = Usd.Stage.CreateInMemory()
    UsdGeom.Mesh.Define(s, "/mesh")
    UsdGeom.Xform.Define(s, "/xform")
    return s


def test_plugin_is_loaded_from_schemas_folder():
    plugin = Plug.Registry().GetPluginWithName("patchRelax")
    assert plugin is not None and plugin.isLoaded
    assert Path(plugin.path).resolve() == SCHEMAS.resolve()
    assert plugin.isResource


def test_registry_knows_single_apply_api():
    assert Usd.SchemaRegistry.GetSchemaKind(API) == Usd.SchemaKind.SingleApplyAPI
    assert Usd.SchemaRegistry.IsAppliedAPISchema(API)
    assert not Usd.SchemaRegistry.IsMultipleApplyAPISchema(API)
    assert Usd.SchemaRegistry.GetAPISchemaCanOnlyApplyToTypeNames(API) == ["Mesh"]
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(API)
    names = set(definition.GetPropertyNames())
    assert names == {f"patchRelax:{n}" for n in SETTINGS} | {"patchRelax:restPrim"}


def test_apply_to_mesh_sets_has_api(stage):
    prim = stage.GetPrimAtPath("/mesh")
    assert prim.CanApplyAPI(API)
    assert prim.ApplyAPI(API)
    assert prim.HasAPI(API)
    assert API in prim.GetAppliedSchemas()
    # Applying writes only the apiSchemas list, no property opinions.
    spec = stage.GetRootLayer().GetPrimAtPath("/mesh")
    assert list(spec.GetInfo("apiSchemas").prependedItems) == [API]
    assert not any(p.name.startswith("patchRelax:") for p in spec.properties)


@pytest.mark.parametrize("name", sorted(FALLBACKS))
def test_fallbacks_come_through_get(stage, name):
    prim = stage.GetPrimAtPath("/mesh")
    prim.ApplyAPI(API)
    attr = prim.GetAttribute(f"patchRelax:{name}")
    assert attr.IsDefined() and not attr.IsAuthored()
    assert attr.GetTypeName() == SETTINGS[name]
    assert attr.GetVariability() == Sdf.VariabilityUniform
    assert attr.Get() == FALLBACKS[name]


def test_allowed_tokens(stage):
    prim = stage.GetPrimAtPath("/mesh")
    prim.ApplyAPI(API)
    assert list(prim.GetAttribute("patchRelax:rotationMode").GetMetadata("allowedTokens")) == [
        "frames", "fit"]
    assert list(prim.GetAttribute("patchRelax:layout").GetMetadata("allowedTokens")) == [
        "current", "restPrim", "restTime", "restAttr"]
    assert list(prim.GetAttribute("patchRelax:acceleration").GetMetadata("allowedTokens")) == [
        "auto", "off", "nesterov"]
    assert list(prim.GetAttribute("patchRelax:transfer").GetMetadata("allowedTokens")) == ["spokes", "offset"]
    assert list(prim.GetAttribute("patchRelax:boundaryWeights").GetMetadata("allowedTokens")) == [
        "curled", "mirrored", "halfdisk"]
    assert list(prim.GetAttribute("patchRelax:maskMode").GetMetadata("allowedTokens")) == ["blend", "step"]


def test_rest_prim_is_a_relationship(stage):
    prim = stage.GetPrimAtPath("/mesh")
    prim.ApplyAPI(API)
    rel = prim.GetRelationship("patchRelax:restPrim")
    assert rel.IsValid() and rel.GetTargets() == []


def test_authored_value_overrides_fallback(stage):
    prim = stage.GetPrimAtPath("/mesh")
    prim.ApplyAPI(API)
    prim.GetAttribute("patchRelax:iterations").Set(7)
    assert prim.GetAttribute("patchRelax:iterations").Get() == 7


def test_can_apply_refuses_non_mesh(stage):
    prim = stage.GetPrimAtPath("/xform")
    ok = prim.CanApplyAPI(API)
    assert not ok
    assert "Mesh" in ok.whyNot


def test_generated_schema_matches_source():
    """generatedSchema.usda (scripts/gen-schema) agrees with schema.usda on every property."""
    layers = [Sdf.Layer.FindOrOpen(str(SCHEMAS / n)) for n in ("schema.usda", "generatedSchema.usda")]
    src, gen = (layer.GetPrimAtPath("/PatchRelaxAPI") for layer in layers)
    assert src.customData["apiSchemaType"] == "singleApply"
    assert list(src.customData["apiSchemaCanOnlyApplyTo"]) == ["Mesh"]
    assert set(src.properties.keys()) == set(gen.properties.keys())
    for name, prop in src.properties.items():
        other = gen.properties[name]
        assert prop.documentation, f"{name} has no doc string"
        if isinstance(prop, Sdf.AttributeSpec):
            assert (prop.typeName, prop.variability) == (other.typeName, other.variability), name
            assert prop.default == other.default, name
            assert prop.GetInfo("allowedTokens") == other.GetInfo("allowedTokens"), name


# ---------------------------------------------------------------- options beyond the talk: the attribute = its flag

# Schema attribute -> (authored value, the `relax` flags that say the same, the `core` settings that say the
# same, whether the attribute changes this scene's result). The scene: a noisy, bent 5x5 grid restored to the
# rest in primvars:rest (alpha 1), or smoothed in modeling mode (alpha 0, for the pass band and the prefilter).
ISSUE12 = {
    # The default is auto (Nesterov at alpha 1): authoring "off" changes the result.
    "acceleration": ("off", ["--acceleration", "off"], {"acceleration": "off"}, True),
    "maxFaceTurn": (45.0, ["--max-face-turn", "45"], {"maxFaceTurn": 45.0}, True),
    # Modeling mode: the other modeling fallbacks (schema.rs MODELING) apply to what is not authored.
    "passBand": (0.1, ["--pass-band", "0.1"], {"passBand": 0.1, "layoutPrefilter": 20, "tolerance": None}, True),
    "layoutPrefilter": (3, ["--layout-prefilter", "3"], {"layoutPrefilter": 3, "passBand": 0.05, "tolerance": None},
                        True),
    "boundaryWeights": ("mirrored", ["--boundary-weights", "mirrored"], {"boundaryWeights": "mirrored"}, True),
    "rotationSmoothing": (False, ["--rotation-smoothing", "false"], {"rotationSmoothing": False}, True),
    # No seams and no divergence on this grid: the result cannot show them, the report must.
    "weldSeams": (False, ["--weld-seams", "false"], {"weldSeams": False}, False),
    "divergenceGuard": (False, ["--divergence-guard", "false"], {"divergenceGuard": False}, False),
    "transfer": ("offset", ["--transfer", "offset"], {"transfer": "offset"}, True),
    # Shaken hard everywhere: no patch of this pose is rigid, so the hold holds nothing here.
    "holdRigid": (False, ["--hold-rigid", "false"], {"holdRigid": False}, False),
}
MODELING = {"passBand", "layoutPrefilter"}


def issue12_scene(path, modeling, **settings):
    """A grid whose two frames are the rest bent and shaken hard (faces turn past 45 degrees), the rest in
    primvars:rest; `modeling`: layout current and alpha 0 instead."""
    rest = grid_rest()
    rng = np.random.default_rng(7)
    samples = {t: (grid_pose(rest, 3 * t) + rng.normal(scale=0.35, size=rest.shape)).astype(np.float32)
               for t in (1, 2)}
    layout = {"layout": "current", "alpha": 0.0} if modeling else {"layout": "restAttr"}
    src = build_simple(path, samples=samples, iterations=12, **layout, **settings)
    if not modeling:
        stage = Usd.Stage.Open(str(src))
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Root/grid"))
        UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex).Set(vec3f(rest))
        stage.Save()
    return src, rest, samples


def relaxed_samples(cli, src, out, *flags):
    cli.ok("relax", src, "-o", out, "--report", out.with_suffix(".json"), *flags)
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    path = Sdf.Path("/Root/grid.points")
    got = {t: np.asarray(layer.QueryTimeSample(path, t), dtype=np.float32)
           for t in layer.ListTimeSamplesForPath(path)}
    report = json.loads(out.with_suffix(".json").read_text())
    return got, report["prims"][0]["settings"]


@pytest.mark.parametrize("name", sorted(ISSUE12))
def test_issue12_attribute_gives_the_points_of_its_flag(cli, tmp_path, name):
    value, flags, core_settings, visible = ISSUE12[name]
    modeling = name in MODELING
    authored, rest, samples = issue12_scene(tmp_path / "authored.usda", modeling, **{name: value})
    plain, _, _ = issue12_scene(tmp_path / "plain.usda", modeling)
    out = tmp_path / "out"
    out.mkdir()
    from_schema, recorded = relaxed_samples(cli, authored, out / "schema.usda")
    default, _ = relaxed_samples(cli, plain, out / "default.usda")
    assert sorted(from_schema) == [1.0, 2.0]
    assert recorded[name] == value, recorded  # the report records the authored value
    from_flag, flagged = relaxed_samples(cli, plain, out / "flag.usda", *flags)
    assert flagged[name] == value, flagged
    for t in from_schema:
        np.testing.assert_array_equal(from_schema[t], from_flag[t])  # bit for bit
    counts, indices = grid_topology()
    for t, pose in samples.items():
        want = cli.core(counts, indices, pose if modeling else rest, pose, iterations=12,
                        alpha=0.0 if modeling else 1.0, **core_settings)
        np.testing.assert_allclose(from_schema[t], want, rtol=1e-6, atol=1e-6 * float(np.abs(want).max()))
        if visible:
            assert np.abs(from_schema[t] - default[t]).max() > 1e-4, f"{name} changed nothing"


@pytest.mark.parametrize("name, bad, words", [
    ("acceleration", "chebyshev", ['unknown acceleration "chebyshev"', '"auto", "off", "nesterov"']),
    ("boundaryWeights", "halfDisk", ['unknown boundary weights "halfDisk"', '"halfdisk"']),
    ("maxFaceTurn", -45.0, ["-45 must lie in (0, 180] degrees"]),
    ("passBand", 1.0, ["1 must lie in [0, 0.1]"]),
    ("layoutPrefilter", -2, ["-2 is not a valid number of smoothing pairs"]),
])
def test_issue12_bad_attribute_is_refused_naming_prim_and_attribute(cli, tmp_path, name, bad, words):
    src, _, _ = issue12_scene(tmp_path / "bad.usda", False, **{name: bad})
    out = tmp_path / "out.usda"
    r = cli.run("relax", src, "-o", out)
    assert r.returncode != 0 and not out.exists()
    line = r.stderr.strip()
    assert "\n" not in line and f"/Root/grid.patchRelax:{name}: " in line, line
    for w in words:
        assert w in line, line
    # The flag for the same setting wins: the bad authored value is not read.
    flag = {"acceleration": ["--acceleration", "off"], "boundaryWeights": ["--boundary-weights", "curled"],
            "maxFaceTurn": ["--max-face-turn", "90"], "passBand": ["--pass-band", "0"],
            "layoutPrefilter": ["--layout-prefilter", "0"]}[name]
    cli.ok("relax", src, "-o", out, *flag)


def test_literal_flag_does_not_read_the_stabilisation_attributes(cli, tmp_path):
    """--literal is the talk's method: authored boundaryWeights/rotationSmoothing/weldSeams/divergenceGuard are
    not read (the literal values apply), the other attributes beyond the talk are."""
    stab = {"boundaryWeights": "mirrored", "rotationSmoothing": True, "weldSeams": True, "divergenceGuard": True}
    src, rest, samples = issue12_scene(tmp_path / "a.usda", False, maxFaceTurn=60.0, **stab)
    plain, _, _ = issue12_scene(tmp_path / "b.usda", False)
    got, recorded = relaxed_samples(cli, src, tmp_path / "a_out.usda", "--literal")
    want, _ = relaxed_samples(cli, plain, tmp_path / "b_out.usda", "--literal", "--max-face-turn", "60")
    assert recorded["maxFaceTurn"] == 60.0 and recorded["boundaryWeights"] is None, recorded
    for t in got:
        np.testing.assert_array_equal(got[t], want[t])
    # A flag still names one fix on top of --literal, over the authored value.
    src, _, _ = issue12_scene(tmp_path / "c.usda", False, rotationSmoothing=False)
    got, recorded = relaxed_samples(cli, src, tmp_path / "c_out.usda", "--literal", "--rotation-smoothing", "true")
    assert recorded["rotationSmoothing"] is True and recorded["literal"] is True, recorded
    counts, indices = grid_topology()
    for t, pose in samples.items():
        want = cli.core(counts, indices, rest, pose, iterations=12, anchor="first", surfaceMode="lift",
                        boundaryWeights="halfdisk", weldSeams=False, divergenceGuard=False, rotationSmoothing=True,
                        transfer="offset", holdRigid=False, acceleration="off", tolerance=None)
        np.testing.assert_allclose(got[t], want, rtol=1e-6, atol=1e-6 * float(np.abs(want).max()))
