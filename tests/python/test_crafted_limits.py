"""Crafted inputs end in seconds, in bounded memory, with one line: a `.usdz` whose entry is deflated (the spec stores
entries uncompressed; a 2 MB package could inflate to gigabytes) is refused naming the file and the entry, a crate
file of 2,000 nested prims (openusd's traversal costs grow with the cube of the depth) is refused like a text layer
nesting too deep, and a chain of 100 references, which openusd 0.6.0 stops at and calls a cycle while Pixar's USD
composes it, is named as what it is. Each file is generated here."""

import resource
import subprocess
import sys
import time
import zipfile

from pxr import Sdf, Usd

LIMIT_S, LIMIT_KIB = 10.0, 300 * 1024


def run_bounded(binary, *args):
    """Run patchrelax; return (result, seconds, peak KiB of the child)."""
    code = ("import resource, subprocess, sys, json; r = subprocess.run(sys.argv[1:], capture_output=True, text=True);"
            "print(json.dumps([r.returncode, r.stdout, r.stderr, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss]))")
    start = time.monotonic()
    out = subprocess.run([sys.executable, "-c", code, str(binary), *map(str, args)], capture_output=True, text=True,
                         timeout=120, check=True)
    seconds = time.monotonic() - start
    import json
    code, stdout, stderr, kib = json.loads(out.stdout)
    return subprocess.CompletedProcess(args, code, stdout, stderr), seconds, kib


def assert_one_line_refusal(r, *names):
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    for n in names:
        assert n in lines[0], (n, lines[0])


def test_a_deflated_usdz_entry_is_refused_unread(binary, tmp_path):
    pkg = tmp_path / "bomb.usdz"
    with zipfile.ZipFile(pkg, "w", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("root.usda", "w", force_zip64=True) as f:
            f.write(b"#usda 1.0\n")
            chunk = b" " * (1 << 20)
            for _ in range(512):  # 512 MiB of text, about 0.5 MB deflated
                f.write(chunk)
    assert pkg.stat().st_size < 4 << 20
    for cmd in (["info", pkg], ["relax", pkg, "-o", tmp_path / "o.usda"]):
        r, seconds, kib = run_bounded(binary, *cmd)
        assert_one_line_refusal(r, "bomb.usdz", "root.usda", "compressed")
        assert seconds < LIMIT_S and kib < LIMIT_KIB, (seconds, kib)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bomb.usdz"]


def deep_crate(path, depth):
    layer = Sdf.Layer.CreateAnonymous(".usdc")
    parent = layer.pseudoRoot
    for i in range(depth):
        parent = Sdf.PrimSpec(parent, f"p{i}", Sdf.SpecifierDef, "Xform")
    layer.Export(str(path))
    return path


def test_deeply_nested_prims_in_a_crate_file_are_refused_fast(binary, tmp_path):
    deep = deep_crate(tmp_path / "deep.usdc", 2000)
    start = time.monotonic()
    assert Usd.Stage.Open(str(deep)) is not None  # valid: pxr opens it
    assert time.monotonic() - start < LIMIT_S
    r, seconds, kib = run_bounded(binary, "info", deep)
    assert_one_line_refusal(r, "deep.usdc", "2000 levels", "/p0/p1/p2")
    assert seconds < LIMIT_S and kib < LIMIT_KIB, (seconds, kib)
    # The limit is that of text layers: 256 levels still read (fast), 257 do not.
    ok, seconds, _ = run_bounded(binary, "info", deep_crate(tmp_path / "ok.usdc", 256))
    assert ok.returncode == 0 and seconds < LIMIT_S, ok.stderr
    r, _, _ = run_bounded(binary, "info", deep_crate(tmp_path / "over.usdc", 257))
    assert_one_line_refusal(r, "over.usdc", "257 levels")


def test_a_chain_of_100_references_is_named_not_called_a_cycle(binary, tmp_path):
    n = 100
    for i in range(n):
        arc = f'(\n    references = @./f{i + 1}.usda@\n)' if i < n - 1 else ""
        body = "" if i < n - 1 else "    int x = 1\n"
        (tmp_path / f"f{i}.usda").write_text(f'#usda 1.0\n(\n    defaultPrim = "P"\n)\n\ndef Xform "P" {arc}\n{{\n{body}}}\n')
    top = tmp_path / "f0.usda"
    assert Usd.Stage.Open(str(top)).GetPrimAtPath("/P").GetAttribute("x").Get() == 1  # pxr composes it
    r, seconds, kib = run_bounded(binary, "info", top)
    assert_one_line_refusal(r, "f0.usda", "/P", "without a cycle", "flatten")
    assert "composition arc cycle" not in r.stderr
    assert seconds < LIMIT_S and kib < LIMIT_KIB, (seconds, kib)
    # A real cycle is still called one.
    (tmp_path / "cyc.usda").write_text('#usda 1.0\ndef "A" (references = </B>) {}\ndef "B" (references = </A>) {}\n')
    r, _, _ = run_bounded(binary, "info", tmp_path / "cyc.usda")
    assert_one_line_refusal(r, "cyc.usda", "cycle")
    assert "without a cycle" not in r.stderr
