"""Which source files a piece of the project runs, and their hash (standard library only).

`import_closure` follows every `import drillpinn…` / `from drillpinn… import …` statement of a
file, those inside functions included (the CLI and the stages import heavy modules lazily), and
the package `__init__` files that importing a module runs. It is what `dvc.yaml` must list as a
stage's code deps (tests/test_dvc_deps.py) and what a training fingerprint hashes, so that a
change to any module training runs retrains instead of reusing a stale model.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

PACKAGE = "drillpinn"
PACKAGE_DIR = Path(__file__).resolve().parent


def module_file(name: str, package_dir: Path = PACKAGE_DIR) -> Path | None:
    """The file of module `drillpinn.a.b` (`a/b.py` or `a/b/__init__.py`), or None."""
    parts = name.split(".")[1:]
    base = package_dir.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if parts and candidate.is_file():
            return candidate
    return package_dir / "__init__.py" if not parts else None


def _imported_modules(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.split(".")[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] != PACKAGE:
                continue
            names.add(node.module)
            # `from drillpinn.pkg import mod` imports the submodule when there is one
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def import_closure(path: Path, package_dir: Path = PACKAGE_DIR) -> set[Path]:
    """Every file of the package that running `path` can import (static, transitive)."""
    seen: set[Path] = set()
    todo = [Path(path).resolve()]
    while todo:
        current = todo.pop()
        if current in seen:
            continue
        seen.add(current)
        for name in _imported_modules(current):
            target = module_file(name, package_dir)
            if target is None:
                continue  # `from drillpinn.x import a_function`: x itself is already added
            parts = name.split(".")
            for i in range(1, len(parts)):  # the packages above it run their __init__
                init = module_file(".".join(parts[:i]), package_dir)
                if init is not None and init.name == "__init__.py":
                    todo.append(init)
            todo.append(target)
    return {p for p in seen if p.is_relative_to(package_dir)}


def source_hash(files: set[Path] | list[Path], root: Path = PACKAGE_DIR) -> str:
    """sha256 over the relative names and bytes of `files` (sorted)."""
    h = hashlib.sha256()
    for path in sorted(Path(f).resolve() for f in files):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()
