"""Every Python snippet in README.md runs as written: each ```python block, dedented (some sit in list items), is
executed in a fresh namespace from a scratch directory that holds what a fresh clone's root has for it to read
(weights/), with the repository root on sys.path."""

from __future__ import annotations

import re
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.M | re.S)
READ_FROM_THE_CLONE = ("weights", "bench")  # what the snippets open by relative path


def python_blocks(text: str) -> list[tuple[int, str]]:
    """(line number of the opening fence, dedented source) of every ```python (or ```py) block."""
    blocks = []
    for m in FENCE.finditer(text):
        if m.group("info").strip().split(" ")[0].lower() in {"python", "py", "python3"}:
            blocks.append((text.count("\n", 0, m.start()) + 1, textwrap.dedent(m.group("body"))))
    return blocks


BLOCKS = python_blocks((ROOT / "README.md").read_text(encoding="utf-8"))


def test_the_extractor_finds_indented_blocks_and_skips_others() -> None:
    text = "a\n```bash\nls\n```\n- item\n\n  ```python\n  x = 1\n  ```\n```py\ny = 2\n```\n"
    assert python_blocks(text) == [(7, "x = 1\n"), (10, "y = 2\n")]
    assert len(BLOCKS) >= 3  # the policy, the ocean, the Brax env: a README that lost them fails here


@pytest.mark.parametrize("line, source", BLOCKS, ids=[f"README.md:{line}" for line, _ in BLOCKS])
def test_snippet_runs_as_written(line: int, source: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in READ_FROM_THE_CLONE:
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [str(ROOT), *sys.path])
    exec(compile(source, f"README.md:{line}", "exec"), {"__name__": "__readme__"})
