"""Plot of a rig run: boom angle and chamber pressures against time."""

from __future__ import annotations

from hdfrms_mj.outputs.files import atomic_write


def plot_rig(run, ref, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.plot(run.t, run.theta, label="MuJoCo rig")
    a2.plot(run.t, run.p1 / 1e6, label="cap p1 (MuJoCo)")
    a2.plot(run.t, run.p2 / 1e6, label="rod p2 (MuJoCo)")
    if ref is not None:
        a1.plot(ref.t, ref.theta, "--", label="SciPy reference")
        a2.plot(ref.t, ref.p1 / 1e6, "--", label="cap p1 (reference)")
        a2.plot(ref.t, ref.p2 / 1e6, "--", label="rod p2 (reference)")
    a1.set_ylabel("boom angle (rad)")
    a2.set_ylabel("pressure (MPa)")
    a2.set_xlabel("t (s)")
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    plt.close(fig)
