"""Fixtures of the bridge tests: a deterministic test mesh and the Rust core's reference answer.

The reference is computed by a command with the `patchrelax core IN.json -o OUT.json` contract: the CLI
(PATCHRELAX_BIN, else target/release/patchrelax, else target/bridges/release/patchrelax) and/or the bridge
crate's example (PATCHRELAX_REFERENCE, else <target>/release/examples/reference). Tests run against every one
found; at least one must exist (scripts/test-bridges builds the example).
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def reference_commands() -> list[tuple[str, list[str]]]:
    found = []
    cli = [os.environ.get("PATCHRELAX_BIN", "")] + [str(REPO / d / "release/patchrelax") for d in ("target", "target/bridges")]
    for path in cli:
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            found.append(("cli", [path, "core"]))
            break
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    ref = [os.environ.get("PATCHRELAX_REFERENCE", ""), str(Path(target) / "release/examples/reference")]
    for path in ref:
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            found.append(("example", [path]))
            break
    return found


def make_mesh(n: int = 6):
    """n×n grid, last row of quads split into triangles; rest gently curved; pose bent, twisted and jittered."""
    w = n + 1
    counts, indices = [], []
    for j in range(n):
        for i in range(n):
            a = j * w + i
            b, c, d = a + 1, a + w + 1, a + w
            if j == n - 1:
                counts += [3, 3]
                indices += [a, b, c, a, c, d]
            else:
                counts.append(4)
                indices += [a, b, c, d]
    jj, ii = np.meshgrid(np.arange(w), np.arange(w), indexing="ij")
    x, y = ii.ravel().astype(np.float64), jj.ravel().astype(np.float64)
    z = 0.3 * np.sin(0.7 * x) * np.cos(0.5 * y)
    rest = np.stack([x, y, z], axis=1).astype(np.float32)
    rng = np.random.default_rng(7)
    angle = 0.08 * y
    pose = np.stack(
        [np.cos(angle) * x - np.sin(angle) * z, y, np.sin(angle) * x + np.cos(angle) * z + 0.05 * x * x], axis=1
    )
    pose = (pose + rng.uniform(-0.1, 0.1, pose.shape)).astype(np.float32)
    return np.array(counts, np.int32), np.array(indices, np.int32), rest, pose


SETTINGS = {
    "defaults": {},
    "fit+mask+pin": {
        "iterations": 12,
        "alpha": 0.7,
        "surface_blend": 0.3,
        "step": 0.8,
        "pin_boundary": True,
        "rotation_mode": "fit",
        "mask": [0.0 if v % 5 == 0 else 0.25 + 0.75 * (v % 3) / 2 for v in range(49)],
    },
    "smoothing": {"alpha": 0.0, "iterations": 30},
    # The mask's meaning (blend is the default, "fit+mask+pin" above): the step meaning by keyword.
    "step mask": {"iterations": 15, "mask_mode": "step", "mask": [0.0 if v % 7 == 0 else 0.5 for v in range(49)]},
    # The options beyond the talk and the stabilisation switches, reached by keyword and checked against the core.
    "options": {"acceleration": "nesterov", "max_face_turn": 60.0, "iterations": 30, "weld_seams": False},
    "shape": {"alpha": 0.0, "pass_band": 0.05, "layout_prefilter": 5, "iterations": 10, "divergence_guard": False},
}

CAMEL = {
    "surface_blend": "surfaceBlend",
    "pin_boundary": "pinBoundary",
    "rotation_mode": "rotationMode",
    "max_face_turn": "maxFaceTurn",
    "mask_mode": "maskMode",
    "weld_seams": "weldSeams",
    "pass_band": "passBand",
    "layout_prefilter": "layoutPrefilter",
    "divergence_guard": "divergenceGuard",
}


@pytest.fixture(scope="session", params=[name for name, _ in reference_commands()] or ["none"])
def reference(request, tmp_path_factory):
    """reference(counts, indices, rest, pose, settings) -> float32 (N, 3) from the Rust core."""
    commands = dict(reference_commands())
    if request.param not in commands:
        pytest.fail("no reference command: build `cargo build --release -p patchrelax-cxx --example reference`")
    command = commands[request.param]
    workdir = tmp_path_factory.mktemp(f"reference-{request.param}")
    count = [0]

    def run(counts, indices, rest, pose, settings):
        count[0] += 1
        case = {
            "faceVertexCounts": [int(c) for c in counts],
            "faceVertexIndices": [int(i) for i in indices],
            "rest": np.asarray(rest, np.float32).tolist(),
            "pose": np.asarray(pose, np.float32).tolist(),
            "settings": {CAMEL.get(k, k): v for k, v in settings.items()},
        }
        src, dst = workdir / f"case{count[0]}.json", workdir / f"out{count[0]}.json"
        src.write_text(json.dumps(case))
        subprocess.run(command + [str(src), "-o", str(dst)], check=True, capture_output=True)
        return np.array(json.loads(dst.read_text())["points"], dtype=np.float32)

    return run


@pytest.fixture()
def mesh():
    return make_mesh(6)
