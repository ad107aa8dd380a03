"""Layer metadata round-trips exactly through `relax` in Pixar's USD: strings with backslashes, quotes and control
characters (in the input's `customLayerData` and in the recorded command line), `string[]` staying `string[]`,
`-0.0` keeping its sign, for `.usda` and `.usdc` inputs and outputs; preview sublayer paths keep backslashes."""

import math

import pytest
from conftest import build_simple, grid_pose, grid_rest
from pxr import Sdf, Usd, Vt

TRICKY = [
    r"C:\shots\new\tree.ma",
    "line one\nline two",
    "carriage\rreturn and\ttab",
    'both "double" and \'single\' quotes',
    "a \\\" backslash before a quote",
    "bell \x07 and escape \x1b",
    "unicode é ✓",
    '"""',
]


def tricky_input(tmp_path, ext):
    rest = grid_rest()
    src = build_simple(tmp_path / "base.usda", samples={1: grid_pose(rest, 2)}, layout="current", alpha=0.0, iterations=2)
    layer = Sdf.Layer.FindOrOpen(str(src))
    data = dict(layer.customLayerData)
    data.update({f"s{i}": s for i, s in enumerate(TRICKY)})
    data["strings"] = Vt.StringArray(TRICKY)
    data["tokens"] = Vt.TokenArray(["a", "b"])
    data["negzero"] = -0.0
    data["nested"] = {"path": r"D:\a\b", "neg": -0.0}
    layer.customLayerData = data
    out = tmp_path / f"in.{ext}"
    layer.Export(str(out))
    return out


def check(data):
    for i, s in enumerate(TRICKY):
        assert data[f"s{i}"] == s, (i, data[f"s{i}"], s)
    assert list(data["strings"]) == TRICKY
    assert math.copysign(1.0, data["negzero"]) == -1.0 and data["negzero"] == 0.0
    assert data["nested"]["path"] == r"D:\a\b"
    assert math.copysign(1.0, data["nested"]["neg"]) == -1.0


def value_type(layer_path, key):
    # The type the layer stores for a customLayerData entry, as pxr reads it.
    layer = Sdf.Layer.FindOrOpen(str(layer_path))
    return type(layer.customLayerData[key]).__name__


@pytest.mark.parametrize("src_ext", ["usda", "usdc"])
@pytest.mark.parametrize("out_ext", ["usda", "usdc"])
def test_custom_layer_data_round_trips_exactly(cli, tmp_path, out_dir, src_ext, out_ext):
    src = tricky_input(tmp_path, src_ext)
    check(Sdf.Layer.FindOrOpen(str(src)).customLayerData)  # the input holds them as meant
    out = out_dir / f"o.{out_ext}"
    cli.ok("relax", src, "-o", out, "--preview", out_dir / "p.usda")
    layer = Sdf.Layer.OpenAsAnonymous(str(out))
    assert layer is not None
    check(layer.customLayerData)
    assert value_type(out, "strings") == value_type(src, "strings")
    assert value_type(out, "tokens") == value_type(src, "tokens")
    preview = Sdf.Layer.OpenAsAnonymous(str(out_dir / "p.usda"))
    assert preview is not None


def test_command_line_with_control_characters_is_recorded_exactly(cli, tmp_path, out_dir):
    src = tricky_input(tmp_path, "usda")
    for out_ext in ("usda", "usdc"):
        weird = out_dir / f"we\\ird\r{out_ext}.{out_ext}"
        cli.ok("relax", src, "-o", weird)
        layer = Sdf.Layer.OpenAsAnonymous(str(weird))
        assert layer is not None, f"pxr cannot open the layer written to {weird!r}"
        assert str(weird) in layer.customLayerData["patchRelax"]["commandLine"]


def test_preview_keeps_backslashes_in_sublayer_paths(cli, tmp_path, out_dir):
    src = tricky_input(tmp_path, "usda")
    out = out_dir / "a\\b.usda"
    preview = out_dir / "p.usda"
    cli.ok("relax", src, "-o", out, "--preview", preview)
    layer = Sdf.Layer.FindOrOpen(str(preview))
    assert list(layer.subLayerPaths)[0] == "./a\\b.usda"
    stage = Usd.Stage.Open(str(preview))
    assert len(stage.GetLayerStack()) >= 3  # the relaxed layer was found under its own name
