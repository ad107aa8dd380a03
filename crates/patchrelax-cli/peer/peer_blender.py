"""Time Blender's Corrective Smooth modifier on a mesh written by `patchrelax bench --peer-blender PYTHON`.

    PYTHON peer_blender.py MESH ITERATIONS THREADS [REPEATS]

PYTHON is an interpreter that can `import bpy` (Blender as a Python module, e.g. `pip install bpy` in a venv of the
Python version the bpy wheel is built for). The bench embeds this file and runs it from its temporary folder; it is
never part of scripts/test. Run by hand it needs a MESH file as the bench writes it (`patchrelax bench --keep DIR
--peer-blender PYTHON` leaves DIR/peer-mesh.bin and DIR/peer_blender.py), little endian:

    b"PRPEER01", u32 points, u32 faces, u32 face-vertex indices,
    i32 face vertex counts[faces], i32 face vertex indices[indices], f32 rest[points * 3], f32 pose[points * 3]

The mesh is built at the rest shape (its vertex positions, which the modifier's rest source ORCO reads); the pose is a
shape key at value 1, so the modifier's input is the pose and its rest is the rest. The Corrective Smooth modifier
runs with factor 0.5 (patchrelax's step 1/2), ITERATIONS iterations, scale 1, use_only_smooth False, no vertex group,
smooth_type SIMPLE and then LENGTH_WEIGHTED. Each timed sample tags the object's data and times
`depsgraph.update()` (wall clock and this process's CPU time over all threads); the best of REPEATS samples, less
the best of the same evaluation with the modifier switched off (shape key and mesh copy), is the modifier's time.
The rest deltas are cached by Blender after the first (untimed) evaluation, as they are in playback.

THREADS limits the CPUs this process may run on (sched_setaffinity, before bpy starts its TBB pool) and sets the
scene's render threads to FIXED THREADS; 0 leaves both alone. Prints one JSON line on stdout: Blender's and Python's
versions, the settings, CPUs and render threads used, the baseline (modifier off) and per smooth type in "modes" the
best wall_s / cpu_s with the modifier, modifier_wall_s / modifier_cpu_s (less the baseline), mvits_wall / mvits_cpu
(M vertex-iterations/s = points * ITERATIONS / modifier seconds / 1e6) and mean_distance_to_pose (how far the
modifier moved the points). Errors go to stderr with a non-zero exit.
"""

import json
import os
import platform
import struct
import sys
import time

MAGIC = b"PRPEER01"


def read_mesh(path, np):
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != MAGIC:
        sys.exit(f"{path}: not a patchrelax peer mesh (bad magic)")
    n, nf, ni = struct.unpack_from("<III", data, 8)
    if len(data) != 20 + 4 * (nf + ni) + 24 * n:
        sys.exit(f"{path}: truncated or oversized peer mesh")
    o = 20
    counts = np.frombuffer(data, np.int32, nf, o)
    o += 4 * nf
    indices = np.frombuffer(data, np.int32, ni, o)
    o += 4 * ni
    rest = np.frombuffer(data, np.float32, 3 * n, o)
    o += 12 * n
    pose = np.frombuffer(data, np.float32, 3 * n, o)
    return counts, indices, rest, pose


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit("usage: peer_blender.py MESH ITERATIONS THREADS [REPEATS]")
    path, iterations, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    repeats = int(sys.argv[4]) if len(sys.argv) == 5 else 5
    if threads > 0 and hasattr(os, "sched_setaffinity"):
        allowed = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, allowed[:threads])
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()

    import numpy as np

    try:
        import bpy
    except Exception as e:  # noqa: BLE001 - any import failure is reported the same way
        sys.exit(f"cannot import bpy: {type(e).__name__}: {e}")

    counts, indices, rest, pose = read_mesh(path, np)
    n = len(rest) // 3

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if threads > 0:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = threads

    mesh = bpy.data.meshes.new("peer")
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", rest)
    mesh.loops.add(len(indices))
    mesh.loops.foreach_set("vertex_index", indices)
    mesh.polygons.add(len(counts))
    mesh.polygons.foreach_set("loop_start", (np.cumsum(counts) - counts).astype(np.int32))
    mesh.update(calc_edges=True)
    if mesh.validate():
        sys.exit(f"{path}: Blender had to correct the mesh (mesh.validate), so it is not the bench's topology")
    obj = bpy.data.objects.new("peer", mesh)
    scene.collection.objects.link(obj)
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="pose")
    key.data.foreach_set("co", pose)
    key.value = 1.0

    mod = obj.modifiers.new("corrective_smooth", "CORRECTIVE_SMOOTH")
    mod.rest_source = "ORCO"
    mod.factor = 0.5
    mod.iterations = iterations
    mod.scale = 1.0
    mod.use_only_smooth = False
    mod.use_pin_boundary = False
    depsgraph = bpy.context.evaluated_depsgraph_get()

    def evaluate():
        obj.update_tag(refresh={"DATA"})
        t, c = time.perf_counter(), time.process_time()
        depsgraph.update()
        return time.perf_counter() - t, time.process_time() - c

    def best(samples):
        return min(s[0] for s in samples), min(s[1] for s in samples)

    def result():
        out = np.empty(3 * n, np.float32)
        obj.evaluated_get(depsgraph).data.vertices.foreach_get("co", out)
        return out

    def mean_distance(a, b):
        return float(np.linalg.norm((a.astype(np.float64) - b).reshape(-1, 3), axis=1).mean())

    modes = {}
    baseline = None
    for smooth_type in ("SIMPLE", "LENGTH_WEIGHTED"):
        mod.smooth_type = smooth_type
        mod.show_viewport = True
        evaluate()  # untimed: builds the rest deltas
        wall, cpu = best([evaluate() for _ in range(repeats)])
        out = result()
        if not np.isfinite(out).all():
            sys.exit(f"Corrective Smooth ({smooth_type}) returned non-finite points")
        mod.show_viewport = False
        base = best([evaluate() for _ in range(repeats)])
        baseline = base if baseline is None else (min(baseline[0], base[0]), min(baseline[1], base[1]))
        modes[smooth_type] = {"wall_s": wall, "cpu_s": cpu, "mean_distance_to_pose": mean_distance(out, pose)}
    work = n * iterations / 1e6
    for m in modes.values():
        m["modifier_wall_s"] = max(m["wall_s"] - baseline[0], 1e-9)
        m["modifier_cpu_s"] = max(m["cpu_s"] - baseline[1], 1e-9)
        m["mvits_wall"] = work / m["modifier_wall_s"]
        m["mvits_cpu"] = work / m["modifier_cpu_s"]

    print(
        json.dumps(
            {
                "peer": "blender",
                "blender": bpy.app.version_string,
                "python": platform.python_version(),
                "points": n,
                "faces": len(counts),
                "iterations": iterations,
                "factor": mod.factor,
                "rest_source": mod.rest_source,
                "threads_requested": threads,
                "cpus": cpus,
                "render_threads": scene.render.threads,
                "repeats": repeats,
                "baseline_wall_s": baseline[0],
                "baseline_cpu_s": baseline[1],
                "modes": modes,
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
