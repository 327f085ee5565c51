"""bench/warp_wheel.sh: a wheel cut into pieces here comes out whole there, file for file, and a missing piece is
named (the script that takes warp-lang to the GPU host in several device calls)."""

from __future__ import annotations

import os
import subprocess
import zipfile
from pathlib import Path

from conftest import ROOT

SCRIPT = ROOT / "bench" / "warp_wheel.sh"


def _run(command: str, tmp: Path) -> subprocess.CompletedProcess:
    env = os.environ | {"WARP_PIECES": str(tmp / "pieces"), "WARP_STASH": str(tmp / "stash"),
                        "WARP_SITE": str(tmp / "site"), "WARP_PIECE_BYTES": "40000"}
    return subprocess.run(["bash", str(SCRIPT), *command.split()], capture_output=True, text=True, timeout=120, env=env)


def test_pieces_join_and_unpack_into_the_site_and_a_missing_piece_is_named(tmp_path: Path) -> None:
    payload = os.urandom(120_000)  # incompressible: 4 pieces of at most 40 kB, tar and xz framing included
    wheel = tmp_path / "fakepkg-1.0-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as z:
        z.writestr("fakepkg/__init__.py", "VALUE = 3\n")
        z.writestr("fakepkg/blob.bin", payload)
        z.writestr("fakepkg/examples/big.bin", os.urandom(10_000))  # left out: the examples don't travel
        z.writestr("fakepkg-1.0.dist-info/METADATA", "Name: fakepkg\nVersion: 1.0\n")
    made = _run(f"pieces {wheel}", tmp_path)
    assert made.returncode == 0, made.stderr
    parts = sorted((tmp_path / "pieces").glob("*.part-*"))
    assert len(parts) == 4 and "call 1 carry" in made.stdout

    installed = _run("install", tmp_path)
    assert installed.returncode == 0, installed.stderr
    site = tmp_path / "site"
    assert (site / "fakepkg" / "blob.bin").read_bytes() == payload
    assert (site / "fakepkg" / "__init__.py").read_text() == "VALUE = 3\n"
    assert (site / "fakepkg-1.0.dist-info" / "METADATA").exists() and not (site / "fakepkg" / "examples").exists()

    for folder in ("pieces", "stash"):
        for part in (tmp_path / folder).glob("*.part-02"):
            part.unlink()
    missing = _run("join", tmp_path)
    assert missing.returncode == 1 and missing.stderr.strip().endswith(
        "pieces missing: 2 of 4 (carry them; a machine that was given back keeps none)")


def test_several_wheels_travel_as_one_archive(tmp_path: Path) -> None:
    """numba and llvmlite for the CPU MuJoCo peer: every wheel given lands in the site from one set of pieces."""
    wheels = []
    for name in ("alpha", "beta"):
        wheels.append(tmp_path / f"{name}-1.0-py3-none-any.whl")
        with zipfile.ZipFile(wheels[-1], "w") as z:
            z.writestr(f"{name}/__init__.py", f"NAME = {name!r}\n")
    made = _run("pieces " + " ".join(map(str, wheels)), tmp_path)
    assert made.returncode == 0, made.stderr
    assert [p.name for p in (tmp_path / "pieces").glob("*.sha256")] == ["alpha-1.0-py3-none-any+1.sha256"]
    assert _run("install", tmp_path).returncode == 0
    assert [(tmp_path / "site" / n / "__init__.py").read_text() for n in ("alpha", "beta")] == ["NAME = 'alpha'\n",
                                                                                             "NAME = 'beta'\n"]
