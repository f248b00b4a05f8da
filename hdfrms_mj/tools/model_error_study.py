"""The shipped model-error studies' table and figure, from their sweep folders.

``hdfrms sweep model-error --out A`` (each plant error alone at each end of its range) and
``hdfrms sweep model-error-random --out B`` (plants with every error drawn at once) write one
row per run; this reads them back and prints the tables of docs/controller.md ("The servo
under model error", the shipped study) and draws the worst joint's RMS from 3 s against the
size of the model error::

    python -m hdfrms_mj.tools.model_error_study A B --figure docs/model_error_study.png

The size of one error is its factor's distance from 1 as a fraction of its range's end on
that side (log scale for friction and the spool bandwidth, whose ranges are x0.5-x2): 1 at
either end, 0 for the designer's value; a plant's size is its largest error's. The bounds
are the study's (:data:`hdfrms_mj.tools.model_error.BOUNDS`); the peak from 3 s is not in a
sweep's rows, so these tables check RMS, pressure limit and clipping only.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from hdfrms_mj.tools.model_error import BOUNDS

PREFIX = "plant_errors."
# sweep axis (the path after plant_errors.) -> (short name, range low, range high, log scale)
ERRORS = {
    "discharge_coefficient": ("flow gain", 0.8, 1.2, False),
    "fluid.bulk_modulus_pa": ("bulk modulus", 0.5, 1.5, False),
    "*.*friction_n*": ("friction", 0.5, 2.0, True),
    "*.leakage_coeff_m3_pa_s": ("leakage", 0.0, 10.0, False),
    "*.spool_bandwidth_hz": ("spool bandwidth", 0.5, 2.0, True),
    "fluid.supply_pa": ("supply", 0.9, 1.1, False),
}


def _kind(path: str) -> str:
    return "discharge_coefficient" if path.endswith("discharge_coefficient") else path


def size(path: str, factor: float) -> float:
    """The size of one plant error: 0 at the designer's value, 1 at either end of its range."""
    _, lo, hi, log = ERRORS[_kind(path)]
    if log:
        return abs(math.log(factor)) / math.log(hi)
    return (factor - 1.0) / (hi - 1.0) if factor >= 1.0 else (1.0 - factor) / (1.0 - lo)


def load_rows(folder: str | Path) -> list[dict]:
    """The sweep's rows (runs/run-*.json) in run-id order, each with ``errors`` ({path:
    factor}), ``worst`` (worst joint's RMS from 3 s) and ``ok`` (the bounds) added."""
    rows = []
    for path in sorted(Path(folder, "runs").glob("run-*.json")):
        row = json.loads(path.read_text(encoding="utf-8"))
        row["errors"] = {k[len(PREFIX):]: v for k, v in row["values"].items()
                         if k.startswith(PREFIX)}
        m = row.get("metrics") or {}
        if row["status"] == "ok":
            row["rms"] = m["rmse_steady"]
            row["worst"] = max(m["rmse_steady"])
            row["limited"] = max(m.get("pressure_limited_fraction") or [0.0])
            row["clipped"] = max(m.get("clipped_fraction") or [0.0])
            row["ok"] = (row["worst"] <= BOUNDS["rms"] and row["limited"] <= 0.0
                         and row["clipped"] <= BOUNDS["clipped"])
        else:
            row.update(rms=None, worst=None, limited=None, clipped=None, ok=False)
        rows.append(row)
    return rows


def _label(errors: dict) -> str:
    off = [(p, f) for p, f in errors.items() if f != 1.0]
    if not off:
        return "exact"
    return ", ".join(f"{ERRORS[_kind(p)][0]}{_where(p)} x{f:.3g}" for p, f in off)


def _where(path: str) -> str:
    """' (cylinder2)' for one actuator's flow gain, '' for every actuator's or any other."""
    table = path.split(".")[0]
    return f" ({table})" if _kind(path) != path and table != "*" else ""


def _cells(row: dict) -> str:
    if row["status"] != "ok":
        return (f"{row['status']} at {row.get('diverged_at_s')} s "
                f"({row.get('diverged_where') or '-'}) | | | |")
    rms = " / ".join(f"{v:.1e}" for v in row["rms"])
    gains = (row["metrics"] or {}).get("servo_flow_gain")
    est = "-" if not gains else " / ".join(
        f"{e:.2f} ({t:.2f})" for e, t in zip(gains["estimate_end"], gains["true"], strict=True))
    return (f"{rms} | {row['limited']:.3f} | {row['clipped']:.3f} | {est} | "
            f"{'yes' if row['ok'] else 'NO'}")


def single_table(rows: list[dict]) -> str:
    """The markdown table of the single-error study."""
    lines = ["| scenario | plant error | RMS from 3 s (rad), joints 1 / 2 / 3 | "
             "pressure-limited | clipped | flow-gain estimate at the end (true) | "
             "within bounds |", "|---|---|---|---|---|---|---|"]
    for row in sorted(rows, key=lambda r: (r["run_id"] % 13, r["run_id"])):
        lines.append(f"| {row['values'].get('scenario', '-')} | {_label(row['errors'])} | "
                     f"{_cells(row)} |")
    good = sum(r["ok"] for r in rows)
    lines += ["", f"{good} / {len(rows)} within the RMS, pressure and clipping bounds"]
    return "\n".join(lines)


def random_text(rows: list[dict]) -> str:
    """The random sample's outcome: counts, the misses and the worst plant with its errors."""
    finished = [r for r in rows if r["status"] == "ok"]
    good = sum(r["ok"] for r in rows)
    lines = [f"{len(rows)} plants: {good} within the RMS, pressure and clipping bounds, "
             f"{len(rows) - len(finished)} did not finish"]
    worst = max(finished, key=lambda r: r["worst"]) if finished else None
    lines += ["", "| run | payload (kg) | plant errors | size | RMS from 3 s (rad), joints "
              "1 / 2 / 3 | pressure-limited | clipped | flow-gain estimate at the end (true) "
              "| within bounds |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        if row["ok"] and row is not worst:
            continue  # the misses and the worst plant only
        plant = max(size(p, f) for p, f in row["errors"].items())
        lines.append(f"| {row['run_id']}{' (worst)' if row is worst else ''} | "
                     f"{row['values'].get('payload_kg', 0):.0f} | {_label(row['errors'])} | "
                     f"{plant:.2f} | {_cells(row)} |")
    return "\n".join(lines)


def figure(single: list[dict], drawn: list[dict], path: str | Path) -> Path:
    """Worst joint's RMS from 3 s against the size of the model error: each error alone at
    its ends (left, by error and payload), every error at once (right, by the plant's
    largest error)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.6), sharey=True)
    names = ["exact"] + [v[0] for v in ERRORS.values()]
    for row in single:
        off = [(p, f) for p, f in row["errors"].items() if f != 1.0]
        x = 0 if not off else 1 + list(ERRORS).index(_kind(off[0][0]))
        x += 0.15 * (1 if off and off[0][1] > 1.0 else -1 if off else 0)
        kg = row["values"].get("scenario", "")
        color = {"nominal-0kg": "C0", "nominal-300kg": "C1", "nominal-600kg": "C2"}.get(kg, "k")
        left.semilogy(x, row["worst"] or 1.0, "o" if row["ok"] else "x", color=color)
    for kg, color in (("0 kg", "C0"), ("300 kg", "C1"), ("600 kg", "C2")):
        left.plot([], [], "o", color=color, label=kg)
    left.set_xticks(range(len(names)), names, rotation=30, ha="right")
    left.set_title("each error alone (left of a tick: low end, right: high end)")
    for ax in (left, right):
        ax.axhline(BOUNDS["rms"], color="r", ls="--", lw=1, label="bound 2e-3 rad")
        ax.grid(True, which="both", alpha=0.3)
    left.set_ylabel("worst joint's RMS from 3 s (rad)")
    left.legend(fontsize=8)
    for row in drawn:
        plant = max(size(p, f) for p, f in row["errors"].items())
        right.semilogy(plant, row["worst"] or 1.0, "o" if row["ok"] else "x",
                       color="C0" if row["ok"] else "C3")
    right.set_xlabel("the plant's largest error, as a fraction of its range's end")
    right.set_title(f"every error at once ({len(drawn)} plants; x: outside a bound)")
    fig.suptitle("The physical servo (feasible designer) under model error, 10 s runs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hdfrms_mj.tools.model_error_study")
    parser.add_argument("single", help="the output folder of hdfrms sweep model-error")
    parser.add_argument("random", help="the output folder of hdfrms sweep model-error-random")
    parser.add_argument("--figure", help="write the figure (png) there")
    args = parser.parse_args(argv)
    single, drawn = load_rows(args.single), load_rows(args.random)
    print(single_table(single))
    print()
    print(random_text(drawn))
    if args.figure:
        print(f"wrote {figure(single, drawn, args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
