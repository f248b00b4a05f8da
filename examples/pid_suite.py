"""Run a PID policy through the dm_control suite and render an episode to a video.

    MUJOCO_GL=egl python examples/pid_suite.py --out out/pid_track.mp4
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from hdfrms_mj import suite  # noqa: E402
from hdfrms_mj.outputs.video import write_video  # noqa: E402
from hdfrms_mj.params import load_preset  # noqa: E402
from hdfrms_mj.suite.policies import PIDPolicy, episode_return, random_policy  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/pid_track.mp4")
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    env = suite.load("track", task_kwargs={"random": 0, "time_limit": args.seconds})
    policy = PIDPolicy(load_preset("feasible"))
    frames, rewards = [], []
    time_step = env.reset()
    step = 0
    while not time_step.last():
        time_step = env.step(policy(time_step))
        rewards.append(time_step.reward)
        if step % 33 == 0:  # 30 frames per second at 1 ms control steps
            frames.append(env.physics.render(360, 640, camera_id="front"))
        step += 1
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    write_video(frames, args.out, fps=30)
    rng = np.random.default_rng(0)
    baseline = episode_return(suite.load("track", task_kwargs={"random": 0,
                                                               "time_limit": args.seconds}),
                              random_policy(rng))
    print(f"PID mean reward {np.mean(rewards):.3f} (random {baseline:.3f}); wrote {args.out}")


if __name__ == "__main__":
    main()
