"""PatchRelaxAPI is a codeless schema that Pixar's USD registers from schemas/ (PXR_PLUGINPATH_NAME)."""

from pathlib import Path

import pytest
from conftest import API, REPO, SETTINGS
from pxr import Plug, Sdf, Usd, UsdGeom

SCHEMAS = REPO / "schemas"

# The documented fallbacks; the Rust processor hard-codes the same values.
FALLBACKS = {
    "iterations": 20,
    "alpha": 1.0,
    "surfaceBlend": 0.0,
    "step": 0.5,
    "pinBoundary": False,
    "rotationMode": "frames",
    "layout": "restPrim",
    "restTime": None,  # no fallback: the earliest sample
    "restAttr": "primvars:rest",
    "maskPrimvar": "",
    "pinSubset": "",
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
