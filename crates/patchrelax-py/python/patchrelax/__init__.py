"""patchrelax — Pixar's Patch-based Surface Relaxation, Python bridge over the Rust core.

    relaxer = patchrelax.Relaxer(counts, indices, rest, iterations=20, rotation_mode="frames")
    relaxed = relaxer.relax(points)          # (N, 3) float32/float64 in, same dtype out

`patchrelax.usd.relax_prim` relaxes a UsdGeom.Mesh through pxr and writes an over into a layer.
Invalid input raises ValueError carrying the core's one-line message. `SETTINGS` lists the keywords of the core's
settings table as (keyword, kind, names): kind "count", "number", "bool" or "name" (one of names); 0 or None is off
for tolerance and max_face_turn.
"""

from ._native import SETTINGS, Relaxer

__all__ = ["Relaxer", "SETTINGS"]
