"""`dvc push` to a local DVC remote and `dvc pull` in a fresh clone give back the pipeline's data
and models byte for byte (issue 18 item 5): the project's own dvc.yaml on the shrunk params."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

STAGES = ("validate", "simulate", "split", "train")


def _git(cwd: Path, *args: str) -> None:
    author = ["-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", *author, *args], cwd=cwd, check=True)


def _cached_outputs(proj: Path) -> list[str]:
    """The outputs of `STAGES` that DVC caches (and so pushes), as dvc.yaml declares them."""
    stages = yaml.safe_load((proj / "dvc.yaml").read_text())["stages"]
    paths = []
    for name in STAGES:
        for out in stages[name]["outs"]:
            path, opts = (out, {}) if isinstance(out, str) else next(iter(out.items()))
            if opts.get("cache", True):
                paths.append(path)
    return paths


def _hashes(root: Path, paths: list[str]) -> dict[str, str]:
    """sha256 of every file under `paths` (files or directories), by path relative to `root`."""
    out = {}
    for rel in paths:
        top = root / rel
        for f in sorted([top] if top.is_file() else top.rglob("*")):
            if f.is_file():
                out[str(f.relative_to(root))] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


@pytest.mark.slow
def test_push_to_a_local_remote_and_pull_into_a_fresh_clone(
    shrunk_project, shrunk_models, dvc, tmp_path
):
    proj, env = shrunk_project
    env = {**env, "DVC_NO_ANALYTICS": "1"}
    dvc(proj, env, "repro", "split")  # validate, simulate, split: the data
    # The models: the train stage's outputs as the shrunk_models fixture trained them (once per
    # session), recorded as that stage's outputs; what is tested is the transfer, not training.
    shutil.copytree(shrunk_models[0], proj / "models", dirs_exist_ok=True)
    dvc(proj, env, "commit", "--force", "train")
    outputs = _cached_outputs(proj)
    assert {"data/sim", "data/split", "models/dual_pinn.estimator"} <= set(outputs)
    before = _hashes(proj, outputs)
    assert len(before) > 10 and all(not p.startswith(".dvc") for p in before)

    remote = tmp_path / "remote"
    dvc(proj, env, "remote", "add", "--default", "local", str(remote))
    _git(proj, "add", "-A")  # dvc.lock, .dvc/config, the shrunk params
    _git(proj, "commit", "-qm", "pipeline run")
    dvc(proj, env, "push", *STAGES)  # dvc.lock also names the committed repo's other stages
    assert any(p.is_file() for p in remote.rglob("*"))

    clone = tmp_path / "clone"
    _git(tmp_path, "clone", "-q", str(proj), str(clone))
    assert not (clone / "data" / "sim").exists() and not (clone / "models").exists()
    assert not (clone / ".dvc" / "cache").exists()  # the clone can only get them from the remote
    dvc(clone, env, "pull", *STAGES)
    assert _hashes(clone, outputs) == before
    assert "up to date" in dvc(clone, env, "status", *STAGES[1:])
    # validate checks the tracking store on every repro (always_changed in dvc.yaml), so
    # `dvc status` always lists it; its stamp is pulled like every other output
    assert dvc(clone, env, "status", "validate").split() == ["validate:", "always", "changed"]
