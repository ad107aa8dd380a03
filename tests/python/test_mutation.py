"""Crafted files written by Pixar's USD: the Rust mutation test (crates/patchrelax-cli/tests/mutation.rs) starts
from crate files openusd writes; Pixar's writer lays them out differently (path counts, compressed arrays,
dictionaries, references), so the same campaign runs here on Pixar-written usdc and usdz seeds. Every mutant must
make `patchrelax info` and `patchrelax relax` exit 0, 1 or 2 (never a signal or a panic's 101), fail in one line,
and leave nothing behind. Seeded: the same mutants on every machine (PATCHRELAX_PXR_MUTANTS, default 1200)."""

from __future__ import annotations

import os
import random
import struct
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import build_shot, build_usdz

HUGE = [10**9, 1 << 62, 1 << 60, 1 << 48, 1 << 40, (1 << 64) - 1, (1 << 32) + 15, 1 << 31]


def mutate(seed: bytes, k: int) -> bytes:
    rng = random.Random(0x5EED ^ k)
    b = bytearray(seed)
    kind = rng.randrange(3)
    if kind == 0:
        for _ in range(1 + rng.randrange(4)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    elif kind == 1:
        del b[rng.randrange(len(b)) :]
    else:
        fields = [i for i in range(len(b) - 8) if 1 <= struct.unpack_from("<Q", b, i)[0] <= 4096]
        for _ in range(1 + rng.randrange(2)):
            struct.pack_into("<Q", b, rng.choice(fields), rng.choice(HUGE))
    return bytes(b)


def judge(cli, path, out_dir, prim):
    out = out_dir / "o.usda"
    problems = []
    for args in (["info", path], ["relax", path, "-o", out, "--iterations", "2"], ["relax", path, "-o", out, "--prim", prim]):
        try:
            r = cli.run(*args, timeout=30)
        except Exception as e:  # a hang
            problems.append(f"{args[0]}: {e}")
            continue
        left = [p.name for p in out_dir.iterdir() if r.returncode != 0 or p != out]
        if r.returncode not in (0, 1, 2):
            problems.append(f"{args[0]}: exit {r.returncode}: {r.stderr.strip()[:300]}")
        elif left:
            problems.append(f"{args[0]}: exit {r.returncode} left {left}")
        elif r.returncode != 0 and len([line for line in r.stderr.splitlines() if line.strip()]) != 1:
            problems.append(f"{args[0]}: no one-line reason: {r.stderr!r}")
        for p in out_dir.iterdir():
            p.unlink()
    return problems


def test_mutated_pixar_files_never_crash_and_leave_nothing(cli, tmp_path):
    (tmp_path / "shot").mkdir()
    shot = build_shot(tmp_path / "shot")  # asset.usdc (Pixar's crate writer) references ./rest.usda
    rest = (shot.dir / "rest.usda").read_bytes()
    pkg = build_usdz(tmp_path)
    seeds = [("usdc", (shot.dir / "asset.usdc").read_bytes()), ("usdz", pkg.path.read_bytes())]
    # The unmutated seeds are read: a guard refusing everything would pass.
    for kind, data in seeds:
        clean = shot.dir / f"clean.{kind}"
        clean.write_bytes(data)
        cli.ok("info", clean)
        cli.ok("relax", clean, "-o", tmp_path / f"clean-{kind}.usda", "--prim", "/Asset/Geo/grid" if kind == "usdc" else pkg.prim)
    total = int(os.environ.get("PATCHRELAX_PXR_MUTANTS", "1200"))
    workers = max(1, min(4, os.cpu_count() or 1))

    def work(w):
        found = []
        wdir, out_dir = tmp_path / f"w{w}", tmp_path / f"out{w}"
        wdir.mkdir()
        out_dir.mkdir()
        (wdir / "rest.usda").write_bytes(rest)
        for k in range(w, total, workers):
            kind, data = seeds[k % len(seeds)]
            f = wdir / f"m{k}.{kind}"
            f.write_bytes(mutate(data, k))
            found += [f"mutant {k} ({kind}): {p}" for p in judge(cli, f, out_dir, "/Asset/Geo/grid" if kind == "usdc" else pkg.prim)]
            f.unlink()
        return found

    with ThreadPoolExecutor(workers) as pool:
        failures = [f for part in pool.map(work, range(workers)) for f in part]
    assert not failures, f"{len(failures)} of {total} mutants misbehave:\n" + "\n".join(failures[:40])
