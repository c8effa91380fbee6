"""The package's layers point down (docs/architecture.md), checked from the import statements."""

from __future__ import annotations

from drillpinn.provenance import PACKAGE_DIR, _imported_modules

# docs/architecture.md: unit -> layer (a unit is a top-level module or sub-package)
LAYERS = {
    **dict.fromkeys(("__init__", "errors"), 0),
    **dict.fromkeys(("paths", "provenance", "argtypes", "files", "metrics", "input_stats"), 1),
    **dict.fromkeys(("tracking", "tracking_check", "shipped", "estimator_file", "window"), 1),
    **dict.fromkeys(("distributed", "march"), 1),
    **dict.fromkeys(("normaliser", "startup"), 1),
    "sim": 2,
    "config": 3,
    "sim_plausibility": 3,
    "survey_shape": 3,
    **dict.fromkeys(("physics", "data", "models"), 4),
    "driller": 4,
    "state_blend": 5,
    "estimator": 6,
    "assimilation": 6,
    "intervals": 6,
    **dict.fromkeys(("estimate", "sim_export", "serving", "evaluation", "training"), 7),
    "suites": 7,
    **dict.fromkeys(("plotting", "plausibility", "tuning"), 8),
    **dict.fromkeys(("estimate_filter", "serving_pair"), 8),
    **dict.fromkeys(("pipeline", "served"), 9),
    **dict.fromkeys(("cli", "pyfunc_model", "pyfunc_pair_model"), 10),
}


def _unit_of_file(path) -> str:
    rel = path.relative_to(PACKAGE_DIR).with_suffix("")
    return rel.parts[0]


def _unit_of_module(name: str) -> str | None:
    """`drillpinn.a.b` -> "a"; `drillpinn` or a name that is no module (`__version__`) -> …"""
    parts = name.split(".")
    if len(parts) == 1:
        return "__init__"
    unit = parts[1]
    return unit if unit in LAYERS else None


def test_every_unit_has_a_layer():
    units = {_unit_of_file(p) for p in PACKAGE_DIR.rglob("*.py")}
    assert units == set(LAYERS), "add the new module to docs/architecture.md and LAYERS"


def test_imports_point_down_only():
    upward = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        unit = _unit_of_file(path)
        for name in sorted(_imported_modules(path)):
            target = _unit_of_module(name)
            if target is None or target == unit:
                continue
            if LAYERS[target] >= LAYERS[unit]:
                upward.append(
                    f"{path.relative_to(PACKAGE_DIR)} ({unit}, layer {LAYERS[unit]})"
                    f" imports {name} (layer {LAYERS[target]})"
                )
    assert not upward, "\n".join(upward)
