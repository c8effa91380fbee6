"""How long one MLflow request hangs on a tracking server that stopped answering (issue 19).

A server that passed the start check (`tracking_check`) and then died mid-run, as a socket that
accepts connections and never answers: the stage's next MLflow call waits for MLflow's
per-request timeout on each try, plus urllib3's backoff between tries.
`tracking.bound_http_requests` sets that budget (`tracking.HTTP_TIMEOUT_S`,
`tracking.HTTP_RETRIES`) unless the environment already does. This times `--requests` calls
against such a socket with the project's budget and prints the seconds per call, the budget,
and MLflow's own defaults for comparison (not timed: minutes per call).

    python benchmarks/tracking_timeout.py [--requests 2]
"""

from __future__ import annotations

import argparse
import os
import socket
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--requests", type=int, default=2)
    args = parser.parse_args()

    for var in ("MLFLOW_HTTP_REQUEST_TIMEOUT", "MLFLOW_HTTP_REQUEST_MAX_RETRIES"):
        os.environ.pop(var, None)  # measure the project's defaults, not a user's
    from mlflow.environment_variables import (
        MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR,
        MLFLOW_HTTP_REQUEST_MAX_RETRIES,
        MLFLOW_HTTP_REQUEST_TIMEOUT,
    )

    from drillpinn import tracking

    mlflow_timeout = MLFLOW_HTTP_REQUEST_TIMEOUT.get()
    mlflow_retries = MLFLOW_HTTP_REQUEST_MAX_RETRIES.get()
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(64)
        uri = f"http://127.0.0.1:{silent.getsockname()[1]}"
        tracking.bound_http_requests(uri)
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=uri)
        times = []
        for _ in range(args.requests):
            t0 = time.monotonic()
            try:
                client.get_experiment_by_name(tracking.EXPERIMENT)
            except Exception:  # the give-up is what is timed
                pass
            times.append(time.monotonic() - t0)
    print("| | per-request timeout | retries | backoff factor | seconds per call |")
    print("|---|---|---|---|---|")
    print(
        f"| drillpinn (`tracking.py`) | {tracking.HTTP_TIMEOUT_S} s | {tracking.HTTP_RETRIES} | "
        f"{MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR.get()} | "
        + ", ".join(f"{t:.1f}" for t in times)
        + " (bar: ≤ 15) |"
    )
    print(
        f"| MLflow's defaults (not timed) | {mlflow_timeout} s | {mlflow_retries} | "
        f"{MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR.get()} | ≥ {mlflow_timeout * (mlflow_retries + 1)} |"
    )


if __name__ == "__main__":
    main()
