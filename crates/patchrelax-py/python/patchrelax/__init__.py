"""patchrelax — Pixar's Patch-based Surface Relaxation, Python bridge over the Rust core.

    relaxer = patchrelax.Relaxer(counts, indices, rest, iterations=20, rotation_mode="frames")
    relaxed = relaxer.relax(points)          # (N, 3) float32/float64 in, same dtype out

`patchrelax.usd.relax_prim` relaxes a UsdGeom.Mesh through pxr and writes an over into a layer.
Invalid input raises ValueError carrying the core's one-line message.
"""

from ._native import Relaxer

__all__ = ["Relaxer"]
