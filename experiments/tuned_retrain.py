"""Issue 18 item 2: the sweep's best trials retrained at the full budget, against the default,
on validation wells only.

    python experiments/tuned_retrain.py train RANK [SEED]
        trains the dual PINN with the `train` values of the RANK-th best completed trial of
        reports/tuning/trials.csv (1 = best) on top of params.yaml, at the default's full
        budget (train.epochs, every training well, all 200 validation wells), seed SEED (the
        params.yaml seed if left out), one thread; the run lands in
        experiments/runs/tuned_rank<RANK>_s<SEED>/ (git-ignored).
    python experiments/tuned_retrain.py compare RUN [DEFAULT_CKPT] [N_WELLS]
        RUN's final checkpoint against DEFAULT_CKPT (models/dual_pinn.ckpt, the default's full
        run) on the first N_WELLS (200) validation wells, paired per well (as
        `reduced_protocol.py compare`), plus each side's validation score; written to
        experiments/results/tuned_vs_default_<RUN>.json.

    python experiments/tuned_retrain.py seeds RUN_A,RUN_A2 CKPT_B,CKPT_B2 [N_WELLS] [DATA] [NAME]
        the two-seed verdict: per well, the mean over the seeds of each side's errors (RUN_*
        runs of this script or of `reduced_protocol.py train`, CKPT_* checkpoints), a − b paired
        per well with its 95 % bootstrap interval; on the first N_WELLS (200) validation wells
        of data/sim, or of DATA (data/test) once the choice is made; written to
        experiments/results/NAME.json (default tuned_seeds_<DATA name>.json).

Needs the sweep (`dvc repro tune`) and the main run (`dvc repro train`) first. Not part of the
pipeline: the record of whether a tuned model is promoted.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

import reduced_protocol  # noqa: E402


def ranked_trials() -> pd.DataFrame:
    trials = pd.read_csv(ROOT / "reports" / "tuning" / "trials.csv")
    return trials[trials.state == "COMPLETE"].sort_values("value").reset_index(drop=True)


def trial_values(rank: int) -> tuple[int, dict]:
    ranked = ranked_trials()
    if not 1 <= rank <= len(ranked):
        raise SystemExit(f"rank = {rank}: the study has {len(ranked)} completed trials (1..)")
    row = ranked.iloc[rank - 1]
    return int(row.number), json.loads(row.params)


def train(rank: int, seed: int | None) -> dict:
    from drillpinn.config import load_params
    from drillpinn.data.split import read_split

    params = load_params(ROOT / "params.yaml")
    number, values = trial_values(rank)
    seed = params.train.seed if seed is None else seed
    name = f"tuned_rank{rank}_s{seed}"
    n_train = len(read_split(ROOT / "data" / "split")[0].train)
    result = reduced_protocol.train(name, {**values, "seed": seed}, params.train.epochs, n_train)
    result.update(trial=number, rank=rank, seed=seed, values=values)
    (ROOT / "experiments" / "runs" / name / "result.json").write_text(json.dumps(result, indent=1))
    return result


def _run_checkpoint(run: str) -> Path:
    """The final dual-PINN checkpoint of experiments/runs/RUN (which need not exist)."""
    return ROOT / "experiments" / "runs" / run / "models" / "dual_pinn" / "latest.ckpt"


def _checkpoint(name: str) -> str:
    """A run name (experiments/runs/NAME) or a checkpoint path, as a checkpoint path."""
    run = _run_checkpoint(name)
    return str(run) if run.is_file() else name


def seeds(a: list[str], b: list[str], n: int, data: str, name: str = "") -> dict:
    """Paired mean-over-seeds comparison of runs `a` and `b` on `n` wells of `data`, written to
    experiments/results/`name`.json (default tuned_seeds_<data dir>.json)."""

    def mean_over_seeds(names: list[str]) -> dict:
        per = [reduced_protocol._per_well(_checkpoint(x), data, n, 0.0) for x in names]
        return {k: sum(p[k] for p in per) / len(per) for k in per[0]}

    pa, pb = mean_over_seeds(a), mean_over_seeds(b)
    out: dict = {
        "command": f"python experiments/tuned_retrain.py seeds {','.join(a)} {','.join(b)} "
        f"{n} {data}" + (f" {name}" if name else ""),
        "n_wells": len(pa["mu_k_rel_err"]),
        **reduced_protocol.paired(pa, pb),
    }
    dest = ROOT / "experiments" / "results" / f"{name or f'tuned_seeds_{Path(data).name}'}.json"
    dest.write_text(json.dumps(out, indent=1) + "\n")
    return out


def compare(run: str, default: str, n: int) -> dict:
    ckpt = _run_checkpoint(run)
    if not ckpt.is_file():
        raise SystemExit(f"run = {run!r}: no {ckpt.relative_to(ROOT)}; train it first")
    meta = json.loads((ROOT / "experiments" / "runs" / run / "result.json").read_text())
    paired = reduced_protocol.compare(str(ckpt), default, "data/sim", n, 0.0)
    out = {
        "command": f"python experiments/tuned_retrain.py compare {run} {default} {n}",
        "trial": meta.get("trial"),
        "seed": meta.get("seed"),
        "values": meta.get("values"),
        "minutes": meta.get("minutes"),
        "tuned_val_score": meta.get("val/score"),
        "paired_tuned_minus_default": paired,
    }
    dest = ROOT / "experiments" / "results" / f"tuned_vs_default_{run}.json"
    dest.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv: list[str]) -> None:
    what, rest = (argv[0], argv[1:]) if argv else ("", [])
    if what == "train":
        result = train(int(rest[0]), int(rest[1]) if len(rest) > 1 else None)
    elif what == "compare":
        default = rest[1] if len(rest) > 1 else "models/dual_pinn.ckpt"
        result = compare(rest[0], default, int(rest[2]) if len(rest) > 2 else 200)
    elif what == "seeds":
        n = int(rest[2]) if len(rest) > 2 else 200
        result = seeds(
            rest[0].split(","),
            rest[1].split(","),
            n,
            rest[3] if len(rest) > 3 else "data/sim",
            rest[4] if len(rest) > 4 else "",
        )
    else:
        raise SystemExit(f"unknown experiment {what!r}; allowed: train, compare, seeds")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
