"""The model's window of a record: the sample times of its last `duration` seconds.

One statement for `drillpinn.estimate.select_window` (a user's CSV) and the `logger`
out-of-distribution suite (`drillpinn.suites`), which must resample exactly as estimate does.
"""

from __future__ import annotations

import numpy as np


def window_grid(t_record: np.ndarray, seq_len: int, duration: float) -> np.ndarray:
    """(seq_len,) the model's sample times [s] over the last `duration` s of a record sampled
    at `t_record` (strictly increasing): evenly spaced, ending exactly at the record's end and
    starting no earlier than its first sample (the caller's half-sample slack)."""
    t_end = float(t_record[-1])
    t = t_end - duration + np.arange(seq_len) * (duration / (seq_len - 1))
    t[-1] = t_end
    t[0] = max(t[0], float(t_record[0]))
    return t
