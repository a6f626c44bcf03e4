"""The one error tree: drawn in swarm.core.errors' docstring, every class there, none elsewhere."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import swarm.core.errors
from swarm.core.errors import SwarmError

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("swarm", "robot", "navigator", "observer", "bench")


def drawn_tree() -> dict[str, str | None]:
    """name -> parent name, from the tree in the module docstring."""
    parents: dict[str, str | None] = {}
    stack: list[str] = []
    for line in (swarm.core.errors.__doc__ or "").splitlines():
        m = re.match(r"^    ((?:[│ ]   )*)(?:[├└]── )?([A-Z]\w+)\s", line + " ")
        if not m or not m.group(2).endswith(("Error", "Refused", "Timeout", "Reply", "Images")):
            continue
        depth = len(m.group(1)) // 4 + (1 if "──" in line else 0)
        del stack[depth:]
        parents[m.group(2)] = stack[-1] if stack else None
        stack.append(m.group(2))
    return parents


def test_the_docstring_draws_every_class_with_its_parent() -> None:
    classes = {name: cls for name, cls in inspect.getmembers(swarm.core.errors, inspect.isclass)
               if issubclass(cls, SwarmError)}
    actual = {name: (None if cls is SwarmError else cls.__bases__[0].__name__) for name, cls in classes.items()}
    assert drawn_tree() == actual


def test_no_exception_class_is_defined_outside_swarm_errors() -> None:
    elsewhere = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path == ROOT / "swarm" / "core" / "errors.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ClassDef):
                    bases = [ast.unparse(b) for b in node.bases]
                    if any(b.endswith(("Error", "Exception")) for b in bases):
                        elsewhere.append(f"{path.relative_to(ROOT)}: {node.name}({', '.join(bases)})")
    assert elsewhere == []
