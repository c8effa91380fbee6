"""Figures of a simulated run (surface signals and the ω(t, x) space-time map) and of an estimate
(surface signals, the estimated bit speed against the surface speed, and the ω, τ profiles along
the string).

matplotlib is imported inside the functions (the CLI must start fast) and figures are built on
the Agg canvas directly, without pyplot, so no global backend or figure registry is involved.
"""

from __future__ import annotations

import io
import math
import os
from typing import TYPE_CHECKING

import numpy as np

from drillpinn.errors import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from drillpinn.estimate import Estimate, SurfaceRecord, Window

RAD_S_TO_RPM = 60 / (2 * math.pi)
SAVE_FORMATS = ("png", "pdf", "svg")


def figure_run(
    *,
    t: np.ndarray,
    omega_td: np.ndarray,
    tau_m: np.ndarray,
    t_field: np.ndarray,
    x: np.ndarray,
    omega: np.ndarray,
    length: float,
    mu_s: float,
    mu_k: float,
    rpm: float,
    variant: str,
    well: str = "wellB",
    omega_sp: np.ndarray | None = None,
    bha_top: float | None = None,
) -> Figure:
    """Three stacked panels sharing the time axis.

    Args:
        t: outer-step times (time,) [s]; omega_td (time,) [rad/s]; tau_m (time,) [N m].
        t_field: field times (field_time,) [s]; x: field depths (depth,) [m], non-decreasing;
            omega: ω (field_time, depth) [rad/s].
        length, mu_s, mu_k, rpm, variant, well: run description for the title.
        omega_sp: optional PI set-point (time,) [rad/s], drawn dashed.
        bha_top: optional depth of the pipe/BHA interface [m], marked on the map.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 8), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 2, height_ratios=(1, 1, 2.2), width_ratios=(40, 1))
    ax_w = fig.add_subplot(grid[0, 0])
    ax_tau = fig.add_subplot(grid[1, 0], sharex=ax_w)
    ax_map = fig.add_subplot(grid[2, 0], sharex=ax_w)
    cax = fig.add_subplot(grid[2, 1])

    ax_w.plot(t, omega_td * RAD_S_TO_RPM, lw=0.9, color="C0", label="top drive")
    if omega_sp is not None:
        ax_w.plot(t, omega_sp * RAD_S_TO_RPM, lw=0.9, ls="--", color="0.4", label="set-point")
        ax_w.legend(loc="lower right", fontsize="small")
    ax_w.set_ylabel("surface speed [RPM]")

    ax_tau.plot(t, tau_m / 1e3, lw=0.9, color="C3")
    ax_tau.set_ylabel("motor torque [kN·m]")

    with np.errstate(under="ignore"):  # stuck cells hold subnormal float32 speeds
        omega_rpm = omega * np.float32(RAD_S_TO_RPM)
    mesh = _space_time_map(ax_map, t_field, x, omega_rpm)
    if bha_top is not None:
        ax_map.axhline(bha_top, color="white", lw=0.8, ls=":")
        ax_map.annotate(
            "BHA",
            (1.0, bha_top),
            xycoords=("axes fraction", "data"),
            xytext=(-4, 3),
            textcoords="offset points",
            ha="right",
            va="bottom",
            color="white",
            fontsize="small",
        )
    ax_map.set_ylabel("measured depth [m]")
    ax_map.set_xlabel("time [s]")
    fig.colorbar(mesh, cax=cax, label="ω(t, x) [RPM]")

    for ax in (ax_w, ax_tau):
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.tick_params(labelbottom=False)
    ax_w.set_xlim(float(t[0]), float(t[np.isfinite(omega_td)][-1]))
    fig.suptitle(
        f"L = {length:g} m, μs = {mu_s:g}, μk = {mu_k:g}, target {rpm:g} RPM "
        f"— {variant} model, well profile {well}"
    )
    return fig


def figure_estimate(
    *,
    record: SurfaceRecord,
    window: Window,
    estimate: Estimate,
    length: float,
    bha_length: float | None = None,
    model: str = "",
) -> Figure:
    """Surface signals of the window with the estimated bit speed ω(t, L) against the surface
    speed (left) and ω(x), τ(x) at its last time (right, depth down).

    The speed panel shades the stick band |ω| < ω_c and the start-up that the driller's
    statistics leave out (`estimate.driller_quantities`, quoted in its title).

    Args:
        record: the measured signals; only the samples inside the window are drawn (dots).
        window: the model's input, drawn as a line (the resampled signal).
        estimate: μ and the field (time, depth); the last time is drawn.
        length: L [m]; bha_length: marks the pipe/BHA interface at L − bha_length.
        model: name of the model, for the title.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 3, width_ratios=(2.3, 1, 1))
    ax_w = fig.add_subplot(grid[0, 0])
    ax_tau = fig.add_subplot(grid[1, 0], sharex=ax_w)
    ax_pw = fig.add_subplot(grid[:, 1])
    ax_pt = fig.add_subplot(grid[:, 2], sharey=ax_pw)

    inside = (record.t >= window.t_start) & (record.t <= window.t_end)
    style = (
        {"ls": "none", "marker": ".", "ms": 3, "color": "0.35"}
        if inside.sum() <= 400
        else {
            "lw": 0.6,
            "color": "0.35",
        }
    )
    rate = f"top drive, measured ({window.input_rate_hz:.3g} Hz)"
    ax_w.plot(record.t[inside], record.omega_td[inside] * RAD_S_TO_RPM, label=rate, **style)
    ax_w.plot(
        window.t,
        window.surface[:, 0] * RAD_S_TO_RPM,
        lw=0.9,
        color="C0",
        label=f"top drive, model input ({window.rate_hz:.3g} Hz, linear interpolation)",
    )
    from drillpinn.estimate import driller_quantities

    reads = driller_quantities(estimate)
    if reads is not None:
        band = reads["omega_c_rad_per_s"] * RAD_S_TO_RPM
        ax_w.axhspan(-band, band, color="C3", alpha=0.1, lw=0, label="bit stuck (|ω| < ω_c)")
        if reads["t_from_s"] > window.t_start:
            ax_w.axvspan(window.t_start, reads["t_from_s"], color="0.85", alpha=0.5, lw=0)
        ax_w.plot(
            estimate.t,
            estimate.omega[:, -1] * RAD_S_TO_RPM,
            lw=1.1,
            color="C1",
            label="estimated bit ω(t, L)",
        )
        ax_w.set_title(
            f"bit stuck {100 * reads['stuck_fraction']:.0f} % of the time, severity "
            f"{reads['severity_index']:.2f}, bit {reads['bit_rpm_min']:.0f}–"
            f"{reads['bit_rpm_max']:.0f} RPM (from t = {reads['t_from_s']:g} s); peak torque "
            f"{reads['peak_torque_Nm'] / 1e3:.1f} kN·m at {reads['peak_torque_depth_m']:.0f} m",
            fontsize="small",
        )
    ax_w.legend(loc="best", fontsize="small")
    ax_w.set_ylabel("speed [RPM]")
    ax_tau.plot(record.t[inside], record.tau_m[inside] / 1e3, **style)
    ax_tau.plot(window.t, window.surface[:, 1] / 1e3, lw=0.9, color="C3")
    ax_tau.set_ylabel("motor torque [kN·m]")
    ax_tau.set_xlabel("time [s]")
    ax_w.set_xlim(window.t_start, window.t_end)
    ax_w.tick_params(labelbottom=False)
    for ax in (ax_w, ax_tau):
        ax.grid(True, lw=0.4, alpha=0.5)

    t_last = float(estimate.t[-1])
    ax_pw.plot(estimate.omega[-1] * RAD_S_TO_RPM, estimate.x, color="C0")
    ax_pw.set_xlabel("ω [RPM]")
    ax_pw.set_ylabel("measured depth [m]")
    ax_pt.plot(estimate.tau[-1] / 1e3, estimate.x, color="C3")
    ax_pt.set_xlabel("τ [kN·m]")
    ax_pt.tick_params(labelleft=False)
    ax_pw.set_ylim(float(length), 0.0)  # depth downwards
    for ax, what in ((ax_pw, "speed ω"), (ax_pt, "torque τ")):
        ax.set_title(f"{what} at t = {t_last:g} s", fontsize="medium")
        ax.axvline(0.0, color="0.6", lw=0.6)
        ax.grid(True, lw=0.4, alpha=0.5)
        if bha_length is not None:
            ax.axhline(length - bha_length, color="0.4", lw=0.8, ls=":")
    if bha_length is not None:
        ax_pt.annotate(
            "BHA",
            (1.0, length - bha_length),
            xycoords=("axes fraction", "data"),
            xytext=(-4, 3),
            textcoords="offset points",
            ha="right",
            va="bottom",
            color="0.3",
            fontsize="small",
        )
    source = f", model {model}" if model else ""
    fig.suptitle(
        f"Estimated μk = {estimate.mu_k:.3f}, μs = {estimate.mu_s:.3f} — L = {length:g} m, "
        f"window {window.t_start:g}–{window.t_end:g} s{source}"
    )
    return fig


def check_format(path: str | os.PathLike[str]) -> str:
    """The figure format implied by the suffix of `path`.

    Raises:
        InputError: if the suffix is not one of SAVE_FORMATS.
    """
    fmt = os.path.splitext(os.fspath(path))[1].lstrip(".").lower()
    if fmt not in SAVE_FORMATS:
        raise InputError(
            f"plot path {os.fspath(path)!r} must end in one of "
            f"{', '.join('.' + f for f in SAVE_FORMATS)}"
        )
    return fmt


def figure_bytes(fig: Figure, path: str | os.PathLike[str]) -> bytes:
    """Render `fig` in memory in the format that the suffix of `path` names."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=check_format(path), dpi=120)
    return buffer.getvalue()


def _space_time_map(ax, t_field: np.ndarray, x: np.ndarray, values: np.ndarray):
    """Image of values (field_time, depth), time to the right and depth downwards.

    The node grid repeats x = Lp and its spacing differs slightly between pipe and BHA, so the
    columns are first resampled (nearest node) onto a uniform depth grid; `imshow` then draws
    a million samples far faster than `pcolormesh`.
    """
    n_rows = min(x.size, 600)
    depth = np.linspace(float(x[0]), float(x[-1]), n_rows)
    right = np.clip(np.searchsorted(x, depth), 1, x.size - 1)
    nearest = np.where(depth - x[right - 1] <= x[right] - depth, right - 1, right)
    image = values[:, nearest].T  # (depth, field_time)
    finite = image[np.isfinite(image)]
    vmin = min(0.0, float(finite.min())) if finite.size else 0.0
    vmax = float(finite.max()) if finite.size else 1.0
    half_t = 0.5 * (t_field[1] - t_field[0]) if t_field.size > 1 else 0.5
    half_x = 0.5 * (depth[1] - depth[0]) if depth.size > 1 else 0.5
    return ax.imshow(
        image,
        aspect="auto",
        origin="upper",
        interpolation="nearest",
        cmap="viridis",
        vmin=vmin,
        vmax=max(vmax, vmin + 1e-9),
        extent=(t_field[0] - half_t, t_field[-1] + half_t, depth[-1] + half_x, depth[0] - half_x),
    )
