"""Where the arm can no longer follow a move: one point-to-point move at 600 kg on the physical
plant (feasible preset, composite controller), its duration swept down until the valves clip.

The move: from the pick pose [0, 0.5, 0.3] rad to [1.5, 0.2, 0.2] rad (a 1.5 rad slew with
a 0.3 rad lift), a rest-to-rest quintic after 0.5 s at rest, then 2 s at rest. For each
duration T it prints the move's peak joint-1 rate 15 D / (8 T), the RMS tracking error over
the move, the largest error, the fraction of steps whose valve current was clipped to its
rating and of rows where a relief or make-up valve passed flow (per joint), as the markdown
table of docs/scenarios.md.

    python examples/reference_duration_sweep.py [T1 T2 ...]
"""

from __future__ import annotations

import sys
import tempfile
from importlib import resources
from pathlib import Path

from hdfrms_mj import api
from hdfrms_mj.errors import DivergenceError

DURATIONS = (3.0, 2.0, 1.5, 1.2, 1.0, 0.8, 0.6)
MOVE = """
[reference]
kind = "point-to-point"
start = "on-reference"
from_rad = [0.0, 0.5, 0.3]
to_rad = [1.5, 0.2, 0.2]
start_s = 0.5
duration_s = {T}
"""


def scenario_file(folder: Path, duration_s: float) -> Path:
    text = (resources.files("hdfrms_mj.scenarios") / "pick-and-place-600kg.toml").read_text()
    head = text[:text.index("[reference]")]
    tail = text[text.index("[payload]"):]
    head = head.replace("duration_s = 30.0", f"duration_s = {duration_s + 2.5}")
    path = folder / f"move-{duration_s:g}s.toml"
    path.write_text(head + MOVE.format(T=duration_s) + "\n" + tail)
    return path


def row(duration_s: float, folder: Path) -> str:
    peak = 15 * 1.5 / (8 * duration_s)
    try:
        m = api.run(scenario_file(folder, duration_s)).metrics
    except DivergenceError as exc:
        return f"| {duration_s:g} | {peak:.2f} | diverged: {str(exc)[:60]} | | | |"
    mv = m["reference_moves"]
    fmt = " / ".join
    return (f"| {duration_s:g} | {peak:.2f} | {fmt(f'{v:.1e}' for v in mv['rmse_moves'])} | "
            f"{fmt(f'{v:.1e}' for v in mv['max_error_moves'])} | "
            f"{fmt(f'{100 * v:.2f}' for v in m['clipped_fraction'])} | "
            f"{fmt(f'{100 * v:.2f}' for v in m['pressure_limited_fraction'])} |")


def main(argv) -> None:
    durations = [float(a) for a in argv] or DURATIONS
    print("| T (s) | peak joint-1 rate (rad/s) | RMS over the move (rad) | max error (rad) "
          "| clipped (% of steps) | pressure-limited (% of rows) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for duration_s in durations:
            print(row(duration_s, Path(tmp)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
