"""Fixtures and scene builders for the end-to-end tests of the patchrelax CLI against Pixar's USD.

Scenes are written with pxr into pytest's tmp dir; they are tiny (a 5x5 quad grid) so that every CLI
call takes milliseconds. The binary comes from PATCHRELAX_BIN (scripts/test sets it).
"""

import hashlib
import json
import os
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
# The plugin path must be set before pxr is imported, or PatchRelaxAPI stays unregistered.
os.environ.setdefault("PXR_PLUGINPATH_NAME", str(REPO / "schemas"))

from pxr import Sdf, Usd, UsdGeom, UsdUtils, Vt  # noqa: E402

API = "PatchRelaxAPI"

# Schema property name -> (Sdf type, value kind); the names are the contract with the Rust processor.
SETTINGS = {
    "iterations": Sdf.ValueTypeNames.Int,
    "alpha": Sdf.ValueTypeNames.Double,
    "surfaceBlend": Sdf.ValueTypeNames.Double,
    "step": Sdf.ValueTypeNames.Double,
    "pinBoundary": Sdf.ValueTypeNames.Bool,
    "rotationMode": Sdf.ValueTypeNames.Token,
    "layout": Sdf.ValueTypeNames.Token,
    "restTime": Sdf.ValueTypeNames.Double,
    "restAttr": Sdf.ValueTypeNames.Token,
    "maskPrimvar": Sdf.ValueTypeNames.Token,
    "maskMode": Sdf.ValueTypeNames.Token,
    "pinSubset": Sdf.ValueTypeNames.Token,
    "envelope": Sdf.ValueTypeNames.Double,
    "tolerance": Sdf.ValueTypeNames.Double,
    "acceleration": Sdf.ValueTypeNames.Token,
    "maxFaceTurn": Sdf.ValueTypeNames.Double,
    "passBand": Sdf.ValueTypeNames.Double,
    "layoutPrefilter": Sdf.ValueTypeNames.Int,
    "boundaryWeights": Sdf.ValueTypeNames.Token,
    "rotationSmoothing": Sdf.ValueTypeNames.Bool,
    "weldSeams": Sdf.ValueTypeNames.Bool,
    "divergenceGuard": Sdf.ValueTypeNames.Bool,
    "transfer": Sdf.ValueTypeNames.Token,
    "holdRigid": Sdf.ValueTypeNames.Bool,
    "literal": Sdf.ValueTypeNames.Bool,
    "anchor": Sdf.ValueTypeNames.Token,
    "surfaceMode": Sdf.ValueTypeNames.Token,
}

# Real third-party meshes shipped with the repository (credits and licences in tests/data/README.md).
MESHES = REPO / "tests" / "data"


# ---------------------------------------------------------------- geometry


def grid_topology(n=5):
    """Counter-clockwise quads of an n x n vertex grid: (faceVertexCounts, faceVertexIndices)."""
    counts, indices = [], []
    for j in range(n - 1):
        for i in range(n - 1):
            v = j * n + i
            counts.append(4)
            indices += [v, v + 1, v + n + 1, v + n]
    return counts, indices


def grid_rest(n=5):
    """A gently bumped, unevenly spaced grid (uneven spans make span-aware weights matter)."""
    xs = np.cumsum(np.linspace(0.6, 1.4, n)) - 0.6
    ys = np.cumsum(np.linspace(1.2, 0.8, n)) - 1.2
    pts = [(x, y, 0.15 * np.sin(x) * np.cos(y)) for y in ys for x in xs]
    return np.asarray(pts, dtype=np.float32)


def grid_pose(rest, k):
    """Deterministic pose number k: a bend about the y axis growing with k plus seeded noise."""
    rng = np.random.default_rng(1000 + k)
    a = 0.08 * k * rest[:, 0]
    x, y, z = rest[:, 0], rest[:, 1], rest[:, 2]
    bent = np.stack([x * np.cos(a) - z * np.sin(a), y, x * np.sin(a) + z * np.cos(a)], axis=1)
    return (bent + rng.normal(scale=0.08, size=rest.shape)).astype(np.float32)


def vec3f(points):
    return Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, dtype=np.float32))


def as_np(value):
    """A Vt array (or None) as a float32 numpy array."""
    return None if value is None else np.asarray(value, dtype=np.float32)


# ---------------------------------------------------------------- authoring


def define_mesh(stage, path, points=None, samples=None, topology=None):
    """A Mesh with grid topology; points as a default and/or {time: points} samples."""
    counts, indices = topology or grid_topology()
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(indices)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    attr = mesh.CreatePointsAttr()
    if points is not None:
        attr.Set(vec3f(points))
    for t, p in (samples or {}).items():
        attr.Set(vec3f(p), Usd.TimeCode(t))
    return mesh


def apply_patchrelax(prim, rest_prim=None, **settings):
    """Apply PatchRelaxAPI and author the given settings (schema names without the namespace)."""
    prim.ApplyAPI(API)
    for name, value in settings.items():
        attr = prim.CreateAttribute(
            f"patchRelax:{name}", SETTINGS[name], custom=False, variability=Sdf.VariabilityUniform
        )
        attr.Set(value)
    if rest_prim is not None:
        prim.CreateRelationship("patchRelax:restPrim", custom=False).SetTargets([rest_prim])
    return prim


def set_layer_metadata(stage, start, end, up="Z", mpu=0.01, tcps=24.0, fps=24.0):
    stage.SetStartTimeCode(start)
    stage.SetEndTimeCode(end)
    stage.SetTimeCodesPerSecond(tcps)
    stage.SetFramesPerSecond(fps)
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)


def build_shot(root):
    """The main scene, written into folder `root`:

    shot.usda   root layer (tcps/fps 24, frames 12..23, Z up, cm), sublayers fx.usda with offset 20,
                /World/Char references asset.usdc with offset 10 and scale 2, /World/Prop is a plain mesh
    asset.usdc  /Asset/Geo/grid (PatchRelaxAPI, layout restPrim -> /Asset/Rest, samples at 1, 2, 3)
                /Asset/Rest references rest.usda (the rest prim lives in another file)
    fx.usda     overrides the grid's iterations (4) and defines /World/Extra (PatchRelaxAPI, layout
                restTime without a restTime: the earliest sample is the rest; samples at 1, 2, 3)
    """
    root = Path(root)
    rest = grid_rest()

    s = Usd.Stage.CreateNew(str(root / "rest.usda"))
    s.SetDefaultPrim(define_mesh(s, "/RestGrid", points=rest).GetPrim())
    s.Save()

    s = Usd.Stage.CreateNew(str(root / "asset.usdc"))
    asset = UsdGeom.Xform.Define(s, "/Asset").GetPrim()
    s.SetDefaultPrim(asset)
    UsdGeom.Xform.Define(s, "/Asset/Geo")
    grid = define_mesh(s, "/Asset/Geo/grid", samples={k: grid_pose(rest, k) for k in (1, 2, 3)})
    s.DefinePrim("/Asset/Rest").GetReferences().AddReference("./rest.usda")
    apply_patchrelax(grid.GetPrim(), rest_prim="/Asset/Rest", iterations=3, layout="restPrim")
    s.Save()

    s = Usd.Stage.CreateNew(str(root / "fx.usda"))
    over = s.OverridePrim("/World/Char/Geo/grid")
    over.CreateAttribute(
        "patchRelax:iterations", Sdf.ValueTypeNames.Int, custom=False, variability=Sdf.VariabilityUniform
    ).Set(4)
    extra = define_mesh(s, "/World/Extra", samples={k: grid_pose(rest, 10 + k) for k in (1, 2, 3)})
    apply_patchrelax(extra.GetPrim(), iterations=2, alpha=0.5, layout="restTime")
    s.Save()

    s = Usd.Stage.CreateNew(str(root / "shot.usda"))
    set_layer_metadata(s, 12, 23)
    layer = s.GetRootLayer()
    layer.subLayerPaths.append("./fx.usda")
    layer.subLayerOffsets[0] = Sdf.LayerOffset(20, 1)
    world = UsdGeom.Xform.Define(s, "/World").GetPrim()
    s.SetDefaultPrim(world)
    char = s.DefinePrim("/World/Char")
    char.GetReferences().AddReference("./asset.usdc", Sdf.LayerOffset(10, 2))
    define_mesh(s, "/World/Prop", points=rest + np.float32(5))
    layer.customLayerData = {"studio": "test"}
    s.Save()

    return SimpleNamespace(
        dir=root,
        shot=root / "shot.usda",
        inputs=[root / n for n in ("shot.usda", "asset.usdc", "fx.usda", "rest.usda")],
        grid="/World/Char/Geo/grid",
        grid_times=[12.0, 14.0, 16.0],  # 10 + 2 * (1, 2, 3)
        rest_prim="/World/Char/Rest",
        extra="/World/Extra",
        extra_times=[21.0, 22.0, 23.0],  # 20 + (1, 2, 3)
        prop="/World/Prop",
        rest=rest,
    )


def build_simple(path, samples=None, points=None, prim="/Root/grid", api=True, **settings):
    """A single-layer scene with one grid mesh under an Xform, with PatchRelaxAPI (and the given
    settings) applied unless api is False."""
    s = Usd.Stage.CreateNew(str(path))
    times = sorted(samples or {})
    set_layer_metadata(s, times[0] if times else 0, times[-1] if times else 0)
    UsdGeom.Xform.Define(s, str(Sdf.Path(prim).GetParentPath()))
    mesh = define_mesh(s, prim, points=points, samples=samples)
    s.SetDefaultPrim(s.GetPrimAtPath(prim).GetParent())
    if api:
        apply_patchrelax(mesh.GetPrim(), **settings)
    s.Save()
    return Path(path)


def build_usdz(root):
    """asset.usdz packaging a mesh with PatchRelaxAPI, layout restAttr (primvars:rest) and samples 1..3."""
    root = Path(root)
    rest = grid_rest()
    src = root / "pkg" / "model.usdc"
    src.parent.mkdir()
    s = Usd.Stage.CreateNew(str(src))
    set_layer_metadata(s, 1, 3)
    UsdGeom.Xform.Define(s, "/Model")
    mesh = define_mesh(s, "/Model/grid", samples={k: grid_pose(rest, 20 + k) for k in (1, 2, 3)})
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex
    )
    pv.Set(vec3f(rest))
    apply_patchrelax(mesh.GetPrim(), iterations=3, layout="restAttr")
    s.SetDefaultPrim(s.GetPrimAtPath("/Model"))
    s.Save()
    usdz = root / "asset.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(src)), str(usdz))
    return SimpleNamespace(path=usdz, prim="/Model/grid", times=[1.0, 2.0, 3.0], rest=rest)


_open_stages = []


def open_prim(path, prim_path):
    """A prim of a freshly opened stage; the stage (which a prim does not keep alive) is held until
    the test ends."""
    stage = Usd.Stage.Open(str(path))
    assert stage, f"pxr cannot open {path}"
    _open_stages.append(stage)
    return stage.GetPrimAtPath(str(prim_path))


@pytest.fixture(autouse=True)
def _release_stages():
    yield
    _open_stages.clear()


# ---------------------------------------------------------------- running the CLI


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def hashes(paths):
    return {str(p): sha256(p) for p in paths}


class Cli:
    """Runs the patchrelax binary; every call is bounded in time."""

    def __init__(self, binary, tmp):
        self.binary = binary
        self.tmp = tmp
        self._n = 0

    def run(self, *args, timeout=60):
        return subprocess.run(
            [str(self.binary), *map(str, args)], capture_output=True, text=True, timeout=timeout
        )

    def ok(self, *args):
        """Run and require exit 0."""
        r = self.run(*args)
        assert r.returncode == 0, f"patchrelax {' '.join(map(str, args))} -> {r.returncode}\n{r.stderr}"
        return r

    def core(self, counts, indices, rest, pose, **settings):
        """The core relaxation of one pose through `patchrelax core` (float32 points in and out)."""
        full = {
            "iterations": 200, "alpha": 1.0, "surfaceBlend": 0.0, "step": 0.5,
            "pinBoundary": False, "rotationMode": "frames", "mask": None,
        }
        full.update(settings)
        self._n += 1
        src, dst = self.tmp / f"core_in_{self._n}.json", self.tmp / f"core_out_{self._n}.json"
        src.write_text(json.dumps({
            "faceVertexCounts": [int(c) for c in counts],
            "faceVertexIndices": [int(i) for i in indices],
            "rest": np.asarray(rest, dtype=np.float32).tolist(),
            "pose": np.asarray(pose, dtype=np.float32).tolist(),
            "settings": full,
        }))
        self.ok("core", src, "-o", dst)
        return np.asarray(json.loads(dst.read_text())["points"], dtype=np.float64).astype(np.float32)


@pytest.fixture(scope="session")
def binary():
    path = Path(os.environ.get("PATCHRELAX_BIN", REPO / "target" / "release" / "patchrelax"))
    if not path.is_file():
        pytest.fail(f"patchrelax binary not found at {path} (set PATCHRELAX_BIN)")
    return path


@pytest.fixture
def cli(binary, tmp_path):
    return Cli(binary, tmp_path)


@pytest.fixture
def shot(tmp_path):
    d = tmp_path / "shot"
    d.mkdir()
    return build_shot(d)


@pytest.fixture
def usdz(tmp_path):
    return build_usdz(tmp_path)


@pytest.fixture
def out_dir(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d
