"""Bad files (issue 17): torn, corrupted, pickled, wrong-version and wrong-architecture policy and checkpoint files
each get a one-line ValueError naming the file and what is wrong, never a half-read state; eval.py shows it."""

from __future__ import annotations

import pickle
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from agents.inference import Policy

ROOT = Path(__file__).resolve().parent.parent


def _small_policy() -> Policy:
    rng = np.random.default_rng(0)
    sizes = [10, 4, 2]
    return Policy.from_parts([rng.normal(size=(a, b)) for a, b in zip(sizes[:-1], sizes[1:])],
                             [rng.normal(size=n) for n in sizes[1:]], "relu", np.zeros(10), np.ones(10), 5.0, -1.0, 1.0)


def _small_state() -> dict[str, np.ndarray]:
    """A checkpointable pytree standing in for a LoopState (load_checkpoint only needs its leaves' paths and specs)."""
    return {"actor": {"w": np.arange(12, dtype=np.float32).reshape(3, 4)}, "steps": np.asarray(7, np.int32)}


def _load_policy(path: str) -> dict[str, np.ndarray]:
    return Policy.load(path).arrays


def _load_checkpoint(path: str) -> dict[str, np.ndarray]:
    from agents.core.checkpoint import load_checkpoint

    state, _ = load_checkpoint(path, _small_state())
    return {"w": np.asarray(state["actor"]["w"]), "steps": np.asarray(state["steps"])}


def _save_checkpoint(path: str) -> None:
    from agents.core.checkpoint import save_checkpoint

    save_checkpoint(path, _small_state(), {"rows": []})


LOADERS = {"policy": (lambda p: _small_policy().save(p), _load_policy),
           "checkpoint": (_save_checkpoint, _load_checkpoint)}


def _damaged(raw: bytes) -> Iterator[tuple[str, bytes]]:
    """Truncations and byte flips of a file, sampled densely over the zip's central directory at the end (where
    zipfile raises NotImplementedError, RuntimeError or OSError rather than BadZipFile) and sparsely elsewhere."""
    for n in range(0, len(raw), 61):
        yield f"truncated to {n} bytes", raw[:n]
    tail = 3 * len(raw) // 4
    for i in [*range(0, tail, 47), *range(tail, len(raw), 3)]:
        flipped = bytearray(raw)
        flipped[i] ^= 0xFF
        yield f"byte {i} flipped", bytes(flipped)


def _assert_one_line_naming(err: ValueError, path: Path, what: str) -> None:
    assert str(err).startswith(f"{path}: ") and "\n" not in str(err), (what, str(err))


@pytest.mark.parametrize("kind", LOADERS)
def test_a_torn_or_corrupted_file_is_one_line_naming_it_or_loads_unchanged(kind: str, tmp_path: Path) -> None:
    save, load = LOADERS[kind]
    good = tmp_path / "good.npz"
    save(str(good))
    original = load(str(good))
    bad = tmp_path / f"bad-{kind}.npz"
    refused, cases = 0, list(_damaged(good.read_bytes()))
    for what, data in cases:
        bad.write_bytes(data)
        try:
            loaded = load(str(bad))
        except ValueError as err:
            _assert_one_line_naming(err, bad, what)
            refused += 1
            continue
        # Loaded: only a byte no reader looks at (a timestamp, a comment) was hit. Never a changed value.
        assert loaded.keys() == original.keys() and all(np.array_equal(loaded[k], original[k]) for k in loaded), what
    assert refused > len(cases) / 2


class _Marker:
    """Unpickling this touches a file: proof that nothing was unpickled if the file is not there."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self) -> tuple:
        return (Path.touch, (Path(self.path),))


@pytest.mark.parametrize("kind", LOADERS)
def test_pickled_content_is_refused_unopened(kind: str, tmp_path: Path) -> None:
    marker = tmp_path / "unpickled"
    load = LOADERS[kind][1]
    archive = tmp_path / "object-array.npz"
    np.savez(archive, x=np.array([_Marker(str(marker))], dtype=object))
    plain = tmp_path / "plain.pickle"
    plain.write_bytes(pickle.dumps(_Marker(str(marker))))
    for path in (archive, plain):
        with pytest.raises(ValueError) as err:
            load(str(path))
        _assert_one_line_naming(err.value, path, "pickled")
        assert "pickle" in str(err.value) or "not a zip" in str(err.value)
    assert not marker.exists()


def _rewritten(tmp_path: Path, kind: str, change: Callable[[dict[str, np.ndarray]], None]) -> Path:
    """The kind's good file with its arrays changed by `change`."""
    path = tmp_path / f"changed-{kind}.npz"
    LOADERS[kind][0](str(path))
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    change(arrays)
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("kind, change, named", [
    ("policy", lambda a: a.update(format_version=np.asarray(2)), "format_version is array(2)"),
    ("checkpoint", lambda a: a.update(__checkpoint_version__=np.asarray(2)), "checkpoint version array(2)"),
    ("checkpoint", lambda a: a.update(__checkpoint_version__=np.asarray("1")), "checkpoint version array('1'"),
    ("policy", lambda a: a.update(w1=np.zeros((5, 2), np.float32)), "'w1' has shape (5, 2); expected (4, 2)"),
    ("policy", lambda a: a.update(layer_sizes=np.asarray([10, 4, 4, 2])), "missing key(s) ['b2', 'w2']"),
    ("checkpoint", lambda a: a.update({"['actor']['w']": np.zeros((3, 5), np.float32)}),
     "mismatch at '['actor']['w']': float32[3, 5] in the file, float32[3, 4]"),
    ("checkpoint", lambda a: a.update(__extra__=np.asarray("{rows")), "__extra__ is not JSON"),
])  # fmt: skip
def test_another_version_or_architecture_is_one_line_naming_what_differs(kind, change, named, tmp_path: Path) -> None:
    path = _rewritten(tmp_path, kind, change)
    with pytest.raises(ValueError) as err:
        LOADERS[kind][1](str(path))
    _assert_one_line_naming(err.value, path, named)
    assert named in str(err.value)


def test_eval_shows_the_loaders_one_line(tmp_path: Path) -> None:
    path = tmp_path / "policy.npz"
    _small_policy().save(str(path))
    path.write_bytes(path.read_bytes()[:-30])  # the end of central directory cut off
    proc = subprocess.run([sys.executable, "eval.py", "--controller", "sac", "--weights", str(path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        f"eval.py: cannot use --weights '{path}': {path}: not a readable policy .npz "
        "(BadZipFile: File is not a zip file) (see --help)"]
