"""Figures of a run (the counterparts of the paper's Figures 8-13), as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hdfrms_mj.outputs.files import atomic_write
from hdfrms_mj.runs import run_log_schema

RUN_PLOT_KEYS = ("t", "theta", "theta_ref", "q", "current", "current_parts", "critic_weights")

JOINT_LABELS = ("joint 1 (yaw)", "joint 2 (shoulder)", "joint 3 (elbow)")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    _plt().close(fig)


def plot_tracking(log, path, title=""):
    plt = _plt()
    t = log["t"]
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for j in range(3):
        axes[j, 0].plot(t, log["theta_ref"][:, j], "k--", lw=1, label="desired")
        axes[j, 0].plot(t, log["theta"][:, j], lw=1.2, label="MuJoCo")
        axes[j, 0].set_ylabel(f"{JOINT_LABELS[j]}\nangle (rad)")
        axes[j, 1].plot(t, log["theta"][:, j] - log["theta_ref"][:, j], lw=1)
        axes[j, 1].set_ylabel("error (rad)")
        axes[j, 1].set_yscale("symlog", linthresh=1e-3)
    axes[0, 0].legend(fontsize=8)
    axes[2, 0].set_xlabel("t (s)")
    axes[2, 1].set_xlabel("t (s)")
    fig.suptitle(title or "joint tracking")
    fig.tight_layout()
    _save(fig, path)


def plot_modal(log, path):
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax[0].plot(log["t"], 1e3 * log["q"][:, 0])
    ax[0].set_ylabel("q1 (mm of tip)")
    ax[1].plot(log["t"], 1e3 * log["q"][:, 1], color="C1")
    ax[1].set_ylabel("q2 (mm of tip)")
    ax[1].set_xlabel("t (s)")
    fig.suptitle("link-3 modal coordinates (strain-gauge estimate, clamped payload-aware modes)")
    fig.tight_layout()
    _save(fig, path)


def plot_currents(log, path):
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    names = ("slow (ADP/ASMC)", "vibration (LQR)", "servo (ASMC)")
    for j in range(3):
        for k in range(3):
            axes[j].plot(log["t"], 1e3 * log["current_parts"][:, k, j], lw=0.8, label=names[k])
        axes[j].plot(log["t"], 1e3 * log["current"][:, j], "k", lw=0.8, label="total")
        axes[j].set_ylabel(f"{JOINT_LABELS[j]}\ncurrent (mA)")
    axes[0].legend(fontsize=7, ncol=4)
    axes[2].set_xlabel("t (s)")
    fig.tight_layout()
    _save(fig, path)


CHATTER_A = 0.01  # high-frequency current (A) below which a joint does not chatter
FROZEN_CHANGE = 1e-3  # below this largest relative change from its start a critic is frozen


def weights_title(weights) -> str:
    """What critic_weights.png shows: the critic's weights, and whether they learned (the
    largest change from the start, over the largest start weight)."""
    w = np.asarray(weights)
    if not np.any(w):
        return "critic weights: this controller has no ADP critic (all zero)"
    change = np.abs(w - w[0]).max(axis=0) / np.abs(w[0]).max()
    if change.max() < FROZEN_CHANGE:
        moved = "stay at their start" if not change.any() else (
            f"move by at most {change.max():.1e} of their size from their start")
        return (f"critic weights w1-w8: frozen in this run (they {moved})\nthe critic learns "
                "with a learning option (--critic-init, --critic-law, --learning-rate) and in "
                "hdfrms learning")
    frozen = [f"w{k + 1}" for k in np.flatnonzero(change == 0)]
    return ("critic weights w1-w8, learning online" + (f" ({', '.join(frozen)} frozen)"
                                                      if frozen else ""))


def plot_weights(log, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for k in range(log["critic_weights"].shape[1]):
        ax.plot(log["t"], log["critic_weights"][:, k], label=f"w{k + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("critic weight (-)")
    ax.set_title(weights_title(log["critic_weights"]), fontsize=9)
    ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    _save(fig, path)


def plot_comparison(logs: dict, path, modal: bool = False):
    """Joint errors of several runs (and, with ``modal``, their first modal coordinate)."""
    plt = _plt()
    rows = 4 if modal else 3
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.7 * rows), sharex=True)
    for name, log in logs.items():
        for j in range(3):
            axes[j].plot(log["t"], log["theta"][:, j] - log["theta_ref"][:, j], lw=1,
                         label=name)
        if modal:
            axes[3].plot(log["t"], 1e3 * log["q"][:, 0], lw=1, label=name)
    for j in range(3):
        axes[j].set_ylabel(f"{JOINT_LABELS[j]}\nerror (rad)")
        axes[j].set_yscale("symlog", linthresh=1e-3)
    if modal:
        axes[3].set_ylabel("q1 (mm of tip)")
    axes[0].legend()
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    _save(fig, path)


def write_run_plots(log, folder, title="") -> list[Path]:
    """The four figures of a run (tracking, modal, currents, critic weights) into ``folder``;
    ``log`` is checked against the run-log schema first."""
    run_log_schema.check(log, "the run to plot", required=RUN_PLOT_KEYS)
    folder = Path(folder)
    paths = [folder / "tracking.png", folder / "modal.png", folder / "currents.png",
             folder / "critic_weights.png"]
    plot_tracking(log, paths[0], title)
    plot_modal(log, paths[1])
    plot_currents(log, paths[2])
    plot_weights(log, paths[3])
    return paths


def plot_switching(sat_log, sgn_log, path, window=(4.0, 4.5)):
    """Valve currents with sat against sgn (paper Figure 11), full run and a zoom."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(11, 8))
    for j in range(3):
        for col, (lo, hi) in enumerate(((0, sat_log["t"][-1]), window)):
            ax = axes[j, col]
            for log, name, lw in ((sgn_log, "sgn", 0.6), (sat_log, "sat", 1.0)):
                mask = (log["t"] >= lo) & (log["t"] <= hi)
                ax.plot(log["t"][mask], 1e3 * log["current"][mask, j], lw=lw, label=name)
            ax.set_ylabel(f"{JOINT_LABELS[j]}\ncurrent (mA)")
    axes[0, 0].legend()
    axes[0, 1].set_title(f"zoom {window[0]:g}-{window[1]:g} s")
    axes[2, 0].set_xlabel("t (s)")
    axes[2, 1].set_xlabel("t (s)")
    fig.suptitle(switching_title(sat_log, sgn_log), fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def switching_title(sat_log, sgn_log) -> str:
    """What currents_sat_vs_sgn.png shows: each joint's high-frequency current (RMS of the
    current minus its 20 ms mean) under sat and sgn, and the joints where sat chatters as
    much as sgn (above half of sgn's: joint 3 in the demo, whose force error leaves the
    boundary layer phi, so that sat switches as sgn does; README)."""
    from hdfrms_mj.runs.metrics import high_frequency_current

    sat, sgn = high_frequency_current(sat_log), high_frequency_current(sgn_log)
    rows = ", ".join(f"joint {j + 1} {1e3 * a:.0f} / {1e3 * b:.0f}"
                     for j, (a, b) in enumerate(zip(sat, sgn, strict=True)))
    both = [j + 1 for j in range(3) if sgn[j] > CHATTER_A and sat[j] > 0.5 * sgn[j]]
    note = ""
    if both:
        names = " and ".join(f"joint {j}" for j in both)
        note = (f"\n{names}: sat chatters too, its force error leaving the servo's boundary "
                "layer (phi, 0.01 by default), where sat switches as sgn does")
    return (f"valve currents, sat against sgn (paper Figure 11); high-frequency current "
            f"sat / sgn (mA): {rows}{note}")
