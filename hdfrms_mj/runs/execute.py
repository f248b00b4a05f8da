"""Run a scenario: the closed loop, its log and its metrics (what ``hdfrms run`` does)."""

from __future__ import annotations

import numpy as np

from hdfrms_mj.params import load_preset
from hdfrms_mj.references.metrics import move_metrics
from hdfrms_mj.runs.closed_loop import ClosedLoop, RunConfig, Uncertainty, make_controller
from hdfrms_mj.runs.learning import learning_run_metrics
from hdfrms_mj.runs.metrics import run_metrics
from hdfrms_mj.runs.scenarios import Scenario


def run_config(s: Scenario, plant: str = "mujoco", fused: bool = True) -> RunConfig:
    """The closed loop's configuration of scenario ``s`` on ``plant`` (mujoco or amm)."""
    preset = load_preset(s.preset)
    reference = s.reference.build(preset, s.theta0_rad)  # (hdfrms_mj.references.table)
    return RunConfig(plant=plant, fused=fused,
        preset=preset, fidelity=s.fidelity, segments=s.segments,
        payload=s.payload, duration_s=s.duration_s,
        theta0=s.reference.initial_theta(reference, s.theta0_rad),
        uncertainty=Uncertainty(scale=s.uncertainty_scale) if s.uncertainty else None,
        seed=s.seed, reference=reference)


def run_scenario(s: Scenario, controller: str | None = None, progress=None,
                 plant: str = "mujoco", fused: bool = True, **options):
    """(log, metrics) of one scenario with its controller (or ``controller``) on ``plant``
    (mujoco, or amm: the assumed-mode model); ``fused`` False forces the general path;
    ``options`` go to the controller's configuration (e.g. switching="sgn"); ``progress(t)``
    is called every simulated second. The log's keys: :mod:`hdfrms_mj.runs.run_log_schema`."""
    cfg = run_config(s, plant, fused)
    name = controller or s.controller
    options = {**dict(s.critic), **options} if name == "composite" else options
    ctl = make_controller(name, cfg, **options)
    loop = ClosedLoop(cfg, ctl)
    log = loop.run(progress=progress)
    log["model_xml"] = np.array(loop.plant.arm.xml)
    metrics = {
        "scenario": s.name, "controller": name, "plant": plant, "fidelity": s.fidelity,
        "preset": s.preset,
        "payload": s.payload.initial_kg, "payload_schedule": s.payload.kind,
        "segments": s.segments, "seed": s.seed, "duration_s": s.duration_s,
        "dt_s": s.dt_s, "steps": int(log["steps"]), "wall_time_s": float(log["wall_time_s"]),
        **run_metrics(log),
    }
    if "clipped_fraction" in metrics:  # physical fidelity: do its valves clip at all?
        metrics["current_rating"] = bool(cfg.preset.physical.current_rating)
    moves = move_metrics(log, cfg.reference)
    if moves is not None:  # a reference of moves (hdfrms_mj.references.metrics)
        metrics["reference_moves"] = moves
    learned = learning_run_metrics(ctl, log)
    if learned is not None:  # the critic learns online (controllers/critic_learning.py)
        metrics["critic_learning"] = learned
    return log, metrics


def high_frequency_current(log, window_s: float = 0.02) -> list[float]:
    """RMS of the current minus its moving average over ``window_s`` (A, per joint): the
    measure of chattering used to compare sat against sgn."""
    current = np.asarray(log["current"])
    k = max(2, int(round(window_s / 1e-3)))
    kernel = np.ones(k) / k
    smooth = np.stack([np.convolve(current[:, j], kernel, mode="same") for j in range(3)], 1)
    return np.sqrt(np.mean((current - smooth)[k:-k] ** 2, axis=0)).tolist()
