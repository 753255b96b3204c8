"""Apply a docs/recipes/*.md recipe, as written, to a copy of the package.

A recipe marks its edits with HTML comments before fenced code blocks:

* ``<!-- new file: PATH -->``: the block is the content of a new file;
* ``<!-- edit: PATH | after: TEXT -->``: the block is inserted after the first line of
  ``PATH`` that contains ``TEXT``.

``PATH`` is relative to the repository root (``src/dissipy/...``).
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_DIRECTIVE = re.compile(r"<!-- (new file|edit): (\S+)(?: \| after: (.*?))? -->\n```\w*\n(.*?)```",
                        re.S)


def recipe_edits(name: str) -> list:
    """``[(kind, path, anchor, text), ...]`` of ``docs/recipes/<name>``."""
    text = (ROOT / "docs" / "recipes" / name).read_text(encoding="utf-8")
    return [(k, p, a, body) for k, p, a, body in _DIRECTIVE.findall(text)]


def apply_recipe(name: str, dest: Path) -> Path:
    """Copy ``src/dissipy`` to ``dest/src/dissipy``, apply the recipe there; return ``dest/src``."""
    src = dest / "src"
    shutil.copytree(ROOT / "src" / "dissipy", src / "dissipy",
                    ignore=shutil.ignore_patterns("__pycache__"))
    edits = recipe_edits(name)
    assert edits, f"{name}: no edits found"
    for kind, rel, anchor, body in edits:
        path = dest / rel
        if kind == "new file":
            assert not path.exists(), f"{rel} exists already"
            path.write_text(body, encoding="utf-8")
            continue
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        at = next((i for i, line in enumerate(lines) if anchor.strip() in line), None)
        assert at is not None, f"{rel}: no line contains {anchor!r}"
        lines[at + 1:at + 1] = [body]
        path.write_text("".join(lines), encoding="utf-8")
    return src


def run_script(src: Path, script: str, cache_dir: Path, timeout: float = 900) -> dict:
    """Run ``script`` with ``PYTHONPATH=src``; it prints one JSON object last."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache_dir),
               NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=timeout, cwd=src.parent)
    assert out.returncode == 0, out.stderr[-4000:]
    return json.loads(out.stdout.strip().splitlines()[-1])
