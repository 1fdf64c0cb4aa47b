"""Figures of a ride (simulation or optimisation result) against race distance.

Kept apart from :mod:`pacing.plots` for now; it draws with the same object API and the same
bend shading, and is to be merged there.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from pacing.plots import shade_bends
from pacing.problem import Problem


def simulation_figure(result, problem: Problem):
    """Power, speeds and W' balance against race distance, bends shaded.

    Parameters
    ----------
    result : pacing.simulate.SimulationResult
        Anything with a ``series`` mapping holding ``distance_m``, ``power_w``,
        ``speed_wheel_mps``, ``speed_com_mps`` and ``w_prime_balance_j`` (and optionally
        ``power_requested_w`` and ``w_prime_balance_integral_j``), and ``splits``.
    problem : Problem
        The problem ridden (for the track's bends and the rider's CP and W').

    Returns
    -------
    matplotlib.figure.Figure
    """
    series = result.series
    s = np.asarray(series["distance_m"])
    end = float(s[-1]) if s.size else problem.event.distance_m
    fig, (ax_p, ax_v, ax_w) = plt.subplots(
        3, 1, figsize=(10, 8), sharex=True, layout="constrained", height_ratios=[1.2, 1.2, 1]
    )

    if "power_requested_w" in series:
        ax_p.plot(s, series["power_requested_w"], color="C1", lw=0.8, ls="--", label="requested")
    ax_p.plot(s, series["power_w"], color="C0", lw=1.2, label="applied")
    ax_p.axhline(problem.rider.cp_w, color="0.4", lw=0.8, ls=":", label="CP")
    ax_p.set_ylabel("power [W]")
    ax_p.legend(loc="upper right", fontsize=8)

    ax_v.plot(s, 3.6 * np.asarray(series["speed_wheel_mps"]), color="C3", lw=1.0, label="wheels")
    ax_v.plot(s, 3.6 * np.asarray(series["speed_com_mps"]), color="C2", lw=1.0, label="CoM")
    ax_v.set_ylabel("speed [km/h]")
    ax_v.legend(loc="lower right", fontsize=8)
    top = 3.6 * float(np.nanmax(series["speed_wheel_mps"])) if s.size else 1.0
    ax_v.set_ylim(max(0.0, top - 25.0), top + 2.0)

    ax_w.plot(s, np.asarray(series["w_prime_balance_j"]) / 1000, color="C4", label="differential")
    if "w_prime_balance_integral_j" in series:
        ax_w.plot(
            s,
            np.asarray(series["w_prime_balance_integral_j"]) / 1000,
            color="C5",
            ls="--",
            label="integral",
        )
    ax_w.axhline(0.0, color="0.4", lw=0.8, ls=":")
    ax_w.set_ylabel("W' balance [kJ]")
    ax_w.set_xlabel("race distance [m]")
    ax_w.legend(loc="upper right", fontsize=8)

    for ax in (ax_p, ax_v, ax_w):
        shade_bends(ax, problem.velodrome, end)
        for split in getattr(result, "splits", ()):
            if split.lap:
                ax.axvline(split.distance_m, color="0.75", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_xlim(0, end)
    finish = getattr(result, "finish_time_s", None)
    title = f"{problem.name}: " + (
        f"finish {int(finish // 60)}:{finish % 60:06.3f}" if finish is not None else "not finished"
    )
    mode = getattr(result, "mode", None)
    if mode is not None:
        title += f" ({mode})"
    ax_p.set_title(title)
    return fig
