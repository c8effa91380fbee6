"""dvc.yaml's code deps equal what each stage script can import (design.md decision 13's
companion: a code change that `dvc status` calls up to date must not change a result)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from drillpinn.provenance import PACKAGE_DIR, import_closure, module_file

ROOT = Path(__file__).resolve().parents[2]
STAGES = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def _script(stage: dict) -> Path:
    cmd = stage["cmd"].split()
    assert cmd[:2] == ["python", cmd[1]] and cmd[1].startswith("stages/"), stage["cmd"]
    return ROOT / cmd[1]


def _deps(stage: dict) -> list[Path]:
    return [ROOT / d for d in stage["deps"]]


def _python_files(directory: Path) -> set[Path]:
    return {p.resolve() for p in directory.rglob("*.py") if "__pycache__" not in p.parts}


@pytest.mark.parametrize("name", sorted(STAGES))
def test_every_imported_module_is_a_dep(name):
    stage = STAGES[name]
    script = _script(stage)
    deps = _deps(stage)
    assert script in deps, f"{name}: its script {script.name} is not a dep"
    closure = import_closure(script)
    assert closure, f"{name}: {script} imports nothing of drillpinn"
    missing = [
        str(f.relative_to(ROOT))
        for f in sorted(closure)
        if not any(f == d.resolve() or f.is_relative_to(d.resolve()) for d in deps)
    ]
    assert not missing, f"stage {name!r} imports files dvc.yaml does not list: {missing}"


@pytest.mark.parametrize("name", sorted(STAGES))
def test_every_code_dep_is_imported(name):
    """Narrow deps: a listed module or package is one the stage runs, all of it."""
    stage = STAGES[name]
    closure = import_closure(_script(stage))
    for dep in _deps(stage):
        if not dep.resolve().is_relative_to(PACKAGE_DIR):
            continue
        files = _python_files(dep) if dep.is_dir() else {dep.resolve()}
        extra = sorted(str(f.relative_to(ROOT)) for f in files - closure)
        assert not extra, f"stage {name!r} lists {dep.relative_to(ROOT)} but never imports {extra}"


def test_closure_follows_imports_inside_functions_and_package_inits(tmp_path):
    pkg = tmp_path / "drillpinn"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from drillpinn import leaf\n")
    (pkg / "leaf.py").write_text("")
    (pkg / "lazy.py").write_text("def f():\n    from drillpinn.sub.mod import g\n")
    (pkg / "sub" / "mod.py").write_text("def g(): ...\n")
    (pkg / "unused.py").write_text("")
    script = tmp_path / "script.py"
    script.write_text("from drillpinn.lazy import f\n")
    got = {p.relative_to(pkg).as_posix() for p in import_closure(script, pkg)}
    assert got == {"__init__.py", "lazy.py", "sub/__init__.py", "sub/mod.py", "leaf.py"}
    assert module_file("drillpinn.sub.mod", pkg) == pkg / "sub" / "mod.py"
    assert module_file("drillpinn.nothing", pkg) is None
