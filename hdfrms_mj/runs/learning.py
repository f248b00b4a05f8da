"""The critic's learning study: one scenario from one start, learning against frozen and
against the optimal start, and the paper's gradient law beside the chosen law.

Runs (the fused loop, the scenario's [control], [learning] and [probe] options, see
controllers/critic_learning.py): ``learning`` (as the scenario says), ``frozen`` (the same
start, learning_rate 0), ``optimal`` (critic_start optimal, the same probe and law) and
``gradient`` (the same start and probe, the paper's normalised gradient law at its
alpha = 0.02). The metrics over the units that learn (those of the joints not run as
velocity sources: joints 2 and 3, units 3-8 with their cross units 7 and 8 of the learning
design):

- the weight error ||w - w*|| / ||w*|| at the start and the end, and its drift over the last
  5 s (``converged``: below 0.1 at the end, drifting less than 0.01);
- the largest ||w(t) - w(0)|| / ||w(0)|| over the run (the fixed-point measure);
- the residual-to-cost ratio mean|e_P| / mean(e'Qe + mu'R mu) over the last 5 s;
- the tracking RMS (rad, per joint) over the last 5 s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hdfrms_mj.errors import DivergenceError

TAIL_S = 5.0
CONVERGED, DRIFT = 0.1, 0.01  # the bound: weight error at the end, its drift over TAIL_S
# the paper's Figure 12: its weights' end values. Its hidden layer is unpublished (hazard H9,
# docs/hazards.md), and its w0 is paired here with the LQR value of each joint, so its final
# weights and ours are the weights of different features: they need not agree.
PAPER_FIGURE12_W = (0.994, 0.003, 1.001, 1.013, 0.499, 0.007, 0.002, 1.007)
VARIANTS = ("learning", "frozen", "optimal", "gradient")


def _variant(scenario, variant: str):
    """The scenario of one of the study's runs (its control options changed)."""
    changes = {"frozen": {"learning_rate": 0.0}, "optimal": {"critic_start": "optimal"},
               "gradient": {"critic_law": "gradient", "learning_rate": None}}.get(variant, {})
    return replace(scenario, control=replace(scenario.control, **changes))


def learning_units(directions, velocity_source) -> np.ndarray:
    """(8,) bool: the units that learn (as :func:`controllers.critic_learning.learning_design`)."""
    from controllers.critic_start import learning_design

    design = learning_design(directions, np.ones(8), velocity_source)
    return design.mask > 0


def run_metrics(log: dict, optimum, units) -> dict:
    """The study's numbers of one run (see the module docstring)."""
    t, w = np.asarray(log["t"]), np.asarray(log["critic_weights"])
    tail = t >= t[-1] - TAIL_S
    e = np.asarray(log["theta"]) - np.asarray(log["theta_ref"])
    rms = np.sqrt(np.mean(e[tail] ** 2, axis=0)).tolist()
    if not np.any(units):  # every joint a velocity source (the feasible preset)
        return {"learns_nothing": True, "tracking_rms_last_5s_rad": rms,
                "final_weights": w[-1].tolist(), "end_s": float(t[-1])}
    w_opt = np.asarray(optimum)[units]
    err = np.linalg.norm(w[:, units] - w_opt, axis=1) / np.linalg.norm(w_opt)
    res = np.asarray(log["critic_residual"])
    drift = float(np.ptp(err[tail]))
    return {"converged": bool(err[-1] < CONVERGED and drift < DRIFT),
            "weight_error_start": float(err[0]), "weight_error_end": float(err[-1]),
            "weight_error_drift_last_5s": drift,
            "max_weight_change_from_start": float(
                np.max(np.linalg.norm(w[:, units] - w[0, units], axis=1))
                / max(np.linalg.norm(w[0, units]), 1e-300)),
            "residual_to_cost_last_5s": float(np.mean(np.abs(res[tail, 0]))
                                              / max(np.mean(res[tail, 1]), 1e-300)),
            "tracking_rms_last_5s_rad": rms,
            "final_weights": w[-1].tolist(), "end_s": float(t[-1])}


def learning_run_metrics(ctl, log) -> dict | None:
    """The study's numbers of one run of controller ``ctl`` (its log), or None where the
    controller has no learning critic: ``metrics.json``'s ``critic_learning`` entry, which a
    sweep over critic starts reads (``hdfrms_mj/sweeps/critic-starts.toml``)."""
    learning = getattr(getattr(ctl, "state", None), "learning", None)
    if learning is None or not learning.design.active or "critic_weights" not in log:
        return None
    from controllers.adp import optimal_weights

    units = learning_units(ctl.critic.directions, ctl.velocity_source)
    return run_metrics(log, optimal_weights(ctl.critic), units)


def learning_study(scenario="adp-learning", *, payload_kg=None, duration_s=None,
                   variants=VARIANTS, progress=None) -> dict:
    """{"metrics": {variant: numbers or {"diverged": ...}}, "logs": {variant: log},
    "optimum", "learns"}: the runs of the module docstring."""
    from controllers.adp import optimal_weights
    from hdfrms_mj import api
    from hdfrms_mj.runs.closed_loop import make_controller
    from hdfrms_mj.runs.execute import run_config

    s = api.configure(scenario, payload_kg=payload_kg, duration_s=duration_s)
    ctl = make_controller("composite", run_config(s))
    units = learning_units(ctl.critic.directions, ctl.velocity_source)
    optimum = optimal_weights(ctl.critic)
    metrics, logs = {}, {}
    for variant in variants:
        try:
            log = api.run(_variant(s, variant), progress=progress).log
        except DivergenceError as exc:
            logs[variant] = exc.log
            metrics[variant] = {"diverged": str(exc)}
            continue
        logs[variant] = log
        metrics[variant] = run_metrics(log, optimum, units)
    return {"metrics": metrics, "logs": logs, "optimum": optimum.tolist(),
            "paper_figure12_final_weights": list(PAPER_FIGURE12_W),
            "learns": [bool(x) for x in ~ctl.velocity_source], "units": units.tolist(),
            "scenario": s.name, "payload_kg": s.payload.initial_kg}


def parse_starts(text: str) -> list[str]:
    """``random:0..9,zero`` -> ["random:0", ..., "random:9", "zero"]."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, _, arg = part.partition(":")
        if ".." in arg:
            lo, _, hi = arg.partition("..")
            out += [f"{name}:{k}" for k in range(int(lo), int(hi) + 1)]
        else:
            out.append(part)
    return out


def start_sweep(scenario="adp-learning", starts=("random:0",), *, payload_kg=None,
                duration_s=None) -> dict:
    """{start: the study's numbers of the scenario from that critic start, or
    {"diverged": message}}: which starts the law recovers from."""
    from controllers.adp import optimal_weights
    from hdfrms_mj import api
    from hdfrms_mj.runs.closed_loop import make_controller
    from hdfrms_mj.runs.execute import run_config

    s = api.configure(scenario, payload_kg=payload_kg, duration_s=duration_s)
    ctl = make_controller("composite", run_config(s))
    units = learning_units(ctl.critic.directions, ctl.velocity_source)
    optimum = optimal_weights(ctl.critic)
    out = {}
    for start in starts:
        try:
            log = api.run(s, critic_start=start).log
            out[start] = run_metrics(log, optimum, units)
        except DivergenceError as exc:
            out[start] = {"diverged": str(exc)}
    return out
