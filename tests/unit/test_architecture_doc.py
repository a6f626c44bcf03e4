"""docs/architecture.md cannot go stale: its layers are the import contracts' (pyproject.toml), and
its module index is generated from the modules' own docstrings (ARCH_UPDATE=1 rewrites it)."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "architecture.md"
PACKAGES = ("swarm", "robot", "navigator", "observer")
BEGIN = "<!-- module index: generated from each module's docstring by tests/unit/test_architecture_doc.py -->"
END = "<!-- end of module index -->"


def summary(path: Path) -> str:
    """A module's first sentence (of its docstring's first paragraph), on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.strip().split("\n\n")[0].split())
    for stop in (". ", ".\n"):
        if stop in first:
            first = first[:first.index(stop) + 1]
            break
    return first


def module_index() -> str:
    lines = [BEGIN]
    for package in PACKAGES:
        for folder in sorted({p.parent for p in (ROOT / package).rglob("*.py")}):
            rel = folder.relative_to(ROOT).as_posix()
            init = folder / "__init__.py"
            lines += ["", f"**`{rel}/`** {summary(init) if init.exists() else ''}".rstrip(), ""]
            for path in sorted(folder.glob("*.py")):
                if path.name in ("__init__.py", "__main__.py"):
                    continue
                lines.append(f"- `{path.name}` {summary(path)}".rstrip())
    lines += ["", END]
    return "\n".join(lines)


def test_the_module_index_is_the_modules_own() -> None:
    text = DOC.read_text()
    assert BEGIN in text and END in text, f"{DOC}: the module index markers are missing"
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    expected = module_index()
    if os.environ.get("ARCH_UPDATE"):
        DOC.write_text(head + expected + tail)
        return
    current = BEGIN + rest.split(END, 1)[0] + END
    assert current == expected, "docs/architecture.md's module index is stale: run ARCH_UPDATE=1 pytest " + __file__


def test_the_layers_drawn_are_the_contracts() -> None:
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    layers = next(c["layers"] for c in contracts if c["type"] == "layers")
    text = DOC.read_text()
    table = text.split("## Layers", 1)[1].split("\n## ", 1)[0].splitlines()
    drawn = [line.split("`")[1].replace("\\|", "|") for line in table if line.startswith("| ") and "`" in line]
    assert drawn == layers, f"docs/architecture.md's layers table {drawn} is not pyproject.toml's contract {layers}"
