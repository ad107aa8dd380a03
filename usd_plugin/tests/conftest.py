"""Shared fixtures of the USD file-format plugin tests (scripts/test-usd-plugin runs them in two venvs: the split
pxr-* 26.8 runtime wheels for test_sdf_plugin.py, usd-core 26.8 for test_usd_plugin.py). The plugin is found through
PXR_PLUGINPATH_NAME (set by the script before Python starts), the CLI through PATCHRELAX_BIN. Scenes come from
`patchrelax demo` (a skinned tube applying PatchRelaxAPI with a rest prim, points and normals at 5 time samples).
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

BIN = os.environ.get("PATCHRELAX_BIN", "")

# Provenance entries of customLayerData["patchRelax"] that differ between two runs by construction: the UTC time of
# the run, the command line (a recipe has none) and the input as given (the CLI's argument, the recipe's resolved
# path). Everything else must be equal value for value.
RUN_SPECIFIC = {"time", "commandLine", "inputLayer"}


def cli(*args, cwd=None, check=True):
    if not BIN or not Path(BIN).is_file():
        pytest.skip(f"PATCHRELAX_BIN is not set to the patchrelax binary (got {BIN!r}); run scripts/test-usd-plugin")
    r = subprocess.run([BIN, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"patchrelax {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r


@pytest.fixture(scope="session")
def shot(tmp_path_factory):
    """A folder with demo.usda (the input stage) from `patchrelax demo`."""
    d = tmp_path_factory.mktemp("shot")
    cli("demo", d)
    assert (d / "demo.usda").is_file()
    return d


def recipe(folder, name, **fields):
    """Write NAME.patchrelax in FOLDER with `"patchrelax": 1` and FIELDS; returns its path."""
    path = Path(folder) / f"{name}.patchrelax"
    path.write_text(json.dumps({"patchrelax": 1, **fields}))
    return path
