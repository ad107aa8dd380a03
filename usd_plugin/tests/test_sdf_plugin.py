"""The patchrelax file-format plugin built against OpenUSD 26.8's split pxr-*-dev wheels, loaded by their runtime
wheels (pxr-sdf, pxr-pcp, pxr-plug): a recipe opens, through Sdf.Layer.FindOrOpen, as the layer `patchrelax relax`
writes for the same job, value for value; a Pcp.Cache composes a reference to it; it exports as usda; bad recipes
give a USD error naming the recipe and the reason, and the process keeps working.
"""

import pytest
from conftest import RUN_SPECIFIC, cli, recipe
from pxr import Pcp, Sdf, Tf


def without_run_specific(custom):
    custom = dict(custom)
    ours = dict(custom.get("patchRelax", {}))
    for key in RUN_SPECIFIC:
        ours.pop(key, None)
    custom["patchRelax"] = ours
    return custom


def specs(layer):
    paths = []
    layer.Traverse(Sdf.Path.absoluteRootPath, paths.append)
    return sorted(paths, key=str)


def layer_values(layer):
    """Every spec of a layer with every field, time samples included, as plain comparable values."""
    out = {}
    for path in specs(layer):
        spec = layer.GetObjectAtPath(path)
        fields = {}
        for key in spec.ListInfoKeys():
            value = spec.GetInfo(key)
            if key == "customLayerData":
                value = without_run_specific(value)
            fields[key] = value
        times = layer.ListTimeSamplesForPath(path)
        fields["<timeSamples>"] = [(t, layer.QueryTimeSample(path, t)) for t in times]
        if path.IsPrimPath() or path == Sdf.Path.absoluteRootPath:
            fields["<specifier>"] = getattr(spec, "specifier", None)
        out[str(path)] = fields
    return out


def assert_layers_equal(got, want):
    a, b = layer_values(got), layer_values(want)
    assert sorted(a) == sorted(b), "the two layers have different specs"
    for path in a:
        assert sorted(a[path]) == sorted(b[path]), f"{path}: different fields"
        for key in a[path]:
            assert a[path][key] == b[path][key], f"{path} {key} differs"


def open_recipe(path):
    layer = Sdf.Layer.FindOrOpen(str(path))
    assert layer is not None
    assert layer.GetFileFormat().formatId == "patchrelax"
    return layer


@pytest.mark.parametrize("ext", ["usda", "usdc"])
def test_a_bare_recipe_is_the_cli_layer_value_for_value(shot, ext):
    r = recipe(shot, "bare", input="demo.usda")
    cli("relax", "demo.usda", "-o", f"cli-bare.{ext}", cwd=shot)
    got, want = open_recipe(r), Sdf.Layer.FindOrOpen(str(shot / f"cli-bare.{ext}"))
    points = got.GetAttributeAtPath("/Demo/Tube.points")
    assert points is not None and len(got.ListTimeSamplesForPath("/Demo/Tube.points")) == 5
    assert got.GetAttributeAtPath("/Demo/Tube.normals") is not None
    assert_layers_equal(got, want)


def test_recipe_settings_are_the_cli_flags(shot):
    r = recipe(
        shot,
        "flags",
        input="demo.usda",
        prims=["/Demo/Tube"],
        frames=[2, 4],
        settings={"restCurrent": True, "alpha": 0.25, "iterations": 7, "surfaceBlend": 0.5, "pinBoundary": True},
    )
    cli(
        "relax", "demo.usda", "-o", "cli-flags.usda", "--prim", "/Demo/Tube", "--frames", "2:4", "--rest-current",
        "--alpha", "0.25", "--iterations", "7", "--surface-blend", "0.5", "--pin-boundary", cwd=shot,
    )  # fmt: skip
    got = open_recipe(r)
    assert_layers_equal(got, Sdf.Layer.FindOrOpen(str(shot / "cli-flags.usda")))
    # ... and they matter: the bare recipe's points differ.
    bare = open_recipe(recipe(shot, "bare2", input="demo.usda"))
    p = "/Demo/Tube.points"
    assert got.QueryTimeSample(p, 3) != bare.QueryTimeSample(p, 3)


def test_the_comparison_can_fail(shot):
    """A one-ulp change of one point coordinate must be caught by the value-for-value comparison."""
    cli("relax", "demo.usda", "-o", "cli-nudge.usda", cwd=shot)
    got = open_recipe(recipe(shot, "nudge", input="demo.usda"))
    want = Sdf.Layer.FindOrOpen(str(shot / "cli-nudge.usda"))
    path = "/Demo/Tube.points"
    pts = want.QueryTimeSample(path, 3)
    import struct

    x = pts[7][0]
    bits = struct.unpack("<I", struct.pack("<f", x))[0]
    pts[7] = (struct.unpack("<f", struct.pack("<I", bits + 1))[0], pts[7][1], pts[7][2])
    want.SetTimeSample(path, 3, pts)
    with pytest.raises(AssertionError, match="timeSamples"):
        assert_layers_equal(got, want)


def test_exports_as_usda(shot, tmp_path):
    layer = open_recipe(recipe(shot, "export", input="demo.usda"))
    text = layer.ExportToString()
    assert text.startswith("#usda 1.0") and "over \"Tube\"" in text
    again = Sdf.Layer.CreateAnonymous("again.usda")
    assert again.ImportFromString(text)
    assert_layers_equal(again, layer)
    out = tmp_path / "exported.usda"
    assert layer.Export(str(out))
    assert_layers_equal(Sdf.Layer.FindOrOpen(str(out)), layer)


def test_a_forced_reload_reruns_the_recipe(shot):
    r = recipe(shot, "reload", input="demo.usda")
    layer = open_recipe(r)
    before = layer.QueryTimeSample("/Demo/Tube.points", 3)
    recipe(shot, "reload", input="demo.usda", settings={"alpha": 0.2})
    assert layer.Reload(force=True)
    assert layer.QueryTimeSample("/Demo/Tube.points", 3) != before
    assert layer.customLayerData["patchRelax"]["prims"]["/Demo/Tube"]["alpha"] == 0.2


def test_pcp_composes_a_reference_to_a_recipe(shot):
    r = recipe(shot, "ref", input="demo.usda")
    cli("relax", "demo.usda", "-o", "cli-ref.usda", cwd=shot)
    root = Sdf.Layer.CreateAnonymous("root.usda")
    prim = Sdf.CreatePrimInLayer(root, "/Shot")
    prim.specifier = Sdf.SpecifierDef
    prim.referenceList.Prepend(Sdf.Reference(str(r), "/Demo", Sdf.LayerOffset(100)))
    cache = Pcp.Cache(Pcp.LayerStackIdentifier(root))
    index, errors = cache.ComputePrimIndex("/Shot/Tube")
    assert not errors, errors
    layers = [spec.layer.identifier for spec in index.primStack]
    assert str(r) in layers
    props, errors = cache.ComputePropertyIndex("/Shot/Tube.points")
    assert not errors, errors
    strongest = props.propertyStack[0]
    assert strongest.layer.identifier == str(r)
    want = Sdf.Layer.FindOrOpen(str(shot / "cli-ref.usda"))
    for t in want.ListTimeSamplesForPath("/Demo/Tube.points"):
        assert strongest.layer.QueryTimeSample(strongest.path, t) == want.QueryTimeSample("/Demo/Tube.points", t)


BAD = [
    ("missing-input", {"input": "nowhere.usda"}, "nowhere.usda: no such file"),
    ("unknown-prim", {"input": "demo.usda", "prims": ["/Demo/Nope"]}, "/Demo/Nope"),
    ("bad-setting", {"input": "demo.usda", "settings": {"alpha": 3}}, "alpha = 3 is invalid: must lie in [0, 1]"),
    ("bad-type", {"input": "demo.usda", "settings": {"iterations": "many"}}, "\"settings.iterations\" must be"),
]


def bad_recipes(shot):
    out = [(name, recipe(shot, name, **fields), want) for name, fields, want in BAD]
    malformed = shot / "malformed.patchrelax"
    malformed.write_text('{"patchrelax": 1, "input": ')
    out.append(("malformed", malformed, "not a JSON recipe"))
    return out


def test_bad_recipes_are_usd_errors_naming_recipe_and_reason(shot):
    for name, path, want in bad_recipes(shot):
        with pytest.raises(Tf.ErrorException) as e:
            Sdf.Layer.FindOrOpen(str(path))
        text = str(e.value)
        assert f"cannot relax recipe @{path}@" in text and want in text, f"{name}: {text}"
        assert Sdf.Layer.Find(str(path)) is None, f"{name}: a failed recipe left a layer behind"
    # The process keeps working: a good recipe still opens.
    assert open_recipe(recipe(shot, "after-bad", input="demo.usda")).GetAttributeAtPath("/Demo/Tube.points")


def test_a_bad_recipe_in_a_layer_stack_is_a_composition_error(shot):
    for name, path, want in bad_recipes(shot):
        root = Sdf.Layer.CreateAnonymous("root.usda")
        root.subLayerPaths.append(str(path))
        root.subLayerPaths.append(str(shot / "demo.usda"))
        cache = Pcp.Cache(Pcp.LayerStackIdentifier(root))
        stack, errors = cache.ComputeLayerStack(cache.GetLayerStackIdentifier())
        messages = " ".join(str(e) for e in errors)
        assert f"@{path}@" in messages and want in messages, f"{name}: {messages}"
        # Nothing of the recipe is composed: the input's points are the strongest opinion.
        assert [layer.identifier for layer in stack.layers][1:] == [str(shot / "demo.usda")], name
