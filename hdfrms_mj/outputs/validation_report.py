"""Plots and a Markdown summary of ``hdfrms validate``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hdfrms_mj.outputs.files import atomic_write, output_folder, write_text


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))


def plot_frequency_error(records, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, boundary in zip(axes, ("pinned", "clamped"), strict=True):
        for payload, colour in ((0.0, "C0"), (300.0, "C1"), (600.0, "C2")):
            for mode, style in ((1, "-o"), (2, "--s")):
                rows = sorted((r for r in records if r["boundary"] == boundary
                               and r["payload_kg"] == payload and r["mode"] == mode),
                              key=lambda r: r["segments"])
                n = [r["segments"] for r in rows]
                err = [100 * abs(r["mujoco_hz"] / r["exact_hz"] - 1) for r in rows]
                ax.loglog(n, err, style, color=colour, label=f"{payload:g} kg, mode {mode}")
        n = np.array([5, 20])
        ax.loglog(n, 3.3 * (5 / n) ** 2, ":", color="k", label="1/N^2")
        ax.set_title(f"theta3 {'free (pinned)' if boundary == 'pinned' else 'locked (clamped)'}")
        ax.set_xlabel("segments N")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("|MuJoCo / exact - 1| (%)")
    axes[1].legend(fontsize=7)
    fig.suptitle("Link 3 bending frequencies: MuJoCo chain against exact beam theory")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_responses(responses, path: Path) -> None:
    plt = _plt()
    free = [r for r in responses if r["kind"] == "free" and r["timestep_s"] == 1e-4]
    forced = [r for r in responses if r["kind"] == "forced"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for col, r in enumerate(free):
        s = r["series"]
        ax = axes[0, col]
        ax.plot(s["t"], 1e3 * s["mujoco"], label=f"MuJoCo N = {r['segments']}")
        ax.plot(s["t"], 1e3 * s["amm"], "--", label="AMM, clamped payload-aware modes")
        ax.set_title(f"free response, theta locked, {r['payload_kg']:g} kg")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("tip deflection (mm)")
        ax.legend(fontsize=7)
    for col, r in enumerate(forced):
        s = r["series"]
        ax = axes[1, col]
        rigid = 6.0 * np.sin(s["mujoco_theta3"])  # the chain's root-tangent line at the tip
        ax.plot(s["t"], 1e3 * (s["mujoco_tip"] - rigid), label="MuJoCo")
        ax.plot(s["t"], 1e3 * (s["clamped_loaded_tip"] - rigid), "--", label="AMM clamped basis")
        ax.plot(s["t"], 1e3 * (s["paper_tip"] - rigid), ":", label="AMM paper basis")
        ax.set_title(f"theta3 torque pulse (0.2 s), {r['payload_kg']:g} kg")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("tip minus L3 sin(theta3_MuJoCo) (mm)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def summary_markdown(result: dict) -> str:
    lines = [f"# Link 3 validation (preset {result['preset']})", "",
             "Frequencies in Hz; error of the MuJoCo chain against the exact beam equation.", "",
             "| boundary | payload | mode | exact | MuJoCo N=5 | N=10 | N=20 | AMM paper modes "
             "| AMM payload-aware |", "|---|---|---|---|---|---|---|---|---|"]
    rec = result["frequencies"]
    for boundary in ("pinned", "clamped"):
        for payload in (0.0, 300.0, 600.0):
            for mode in (1, 2):
                rows = {r["segments"]: r for r in rec if r["boundary"] == boundary
                        and r["payload_kg"] == payload and r["mode"] == mode}
                ex = rows[5]["exact_hz"]

                def cell(v, ex=ex):
                    return f"{v:.3f} ({100 * (v / ex - 1):+.2f} %)"

                lines.append(
                    f"| {boundary} | {payload:g} kg | {mode} | {ex:.3f}"
                    f" | {cell(rows[5]['mujoco_hz'])}"
                    f" | {cell(rows[10]['mujoco_hz'])} | {cell(rows[20]['mujoco_hz'])}"
                    f" | {cell(rows[5]['amm_hz'])} | {cell(rows[5]['amm_loaded_hz'])} |")
    lines += ["", "Expected disagreements (hazard H1b, docs/hazards.md): the paper's AMM "
              "keeps pinned modes when theta3 is locked, so it does not clamp the beam "
              "(34.1 / 110 Hz at 0 kg against 7.77 / 48.7 Hz); at 600 kg its unloaded basis "
              "errs on the pinned frequencies too. The payload-aware modes of the right "
              "boundary are exact.", "",
              "## Time responses", "",
              "| response | payload | dt | MuJoCo Hz | AMM Hz | amplitude ratio (0.25-0.5 s) "
              "| RMS difference | peak difference |", "|---|---|---|---|---|---|---|---|"]
    for r in result["responses"]:
        if r["kind"] == "free":
            lines.append(
                f"| free, tip deflection | {r['payload_kg']:g} kg | {r['timestep_s'] * 1e3:g} ms"
                f" | {r['mujoco_hz']:.4f} | {r['amm_hz']:.4f} | {r['amplitude_ratio_0_5s']:.3f}"
                f" | {r['rms_difference'] * 1e3:.3f} mm | {r['peak_difference'] * 1e3:.3f} mm |")
    lines += ["", "The amplitude gap at dt = 0.1 ms is the discrete integrator's numerical "
              "damping, about omega h / 2 = 0.24 % of critical on mode 1 at no payload on top "
              "of the structural 1 % (measured decrement 1.24 %); at dt = 25 us it shrinks to "
              "0.06 %.", "",
              "| forced (theta3 pulse) | payload | AMM basis | theta3 RMS diff | theta3 peak diff "
              "| tip RMS diff | tip peak diff | peak tip |", "|---|---|---|---|---|---|---|---|"]
    for r in result["responses"]:
        if r["kind"] == "forced":
            for basis in ("clamped_loaded", "paper"):
                d = r[basis]
                lines.append(
                    f"| pulse | {r['payload_kg']:g} kg | {basis} | "
                    f"{d['theta3_rms_difference_rad']:.2e} rad | "
                    f"{d['theta3_peak_difference_rad']:.2e} rad | "
                    f"{d['tip_rms_difference_m'] * 1e3:.3f} mm | "
                    f"{d['tip_peak_difference_m'] * 1e3:.3f} mm | {d['peak_tip_m']:.3f} m |")
    lines += ["", f"Wall time {result['wall_time_s']:.1f} s.", ""]
    return "\n".join(lines)


REPORT_FILES = ("frequency_error.png", "responses.png", "summary.md")


def write_report(folder, result: dict, responses) -> None:
    with output_folder(folder, REPORT_FILES) as folder:
        plot_frequency_error(result["frequencies"], folder / "frequency_error.png")
        plot_responses(responses, folder / "responses.png")
        write_text(folder / "summary.md", summary_markdown(result))
