"""Glovebox-v0 step throughput against raw ``mujoco.mj_step`` on the same model.

The env (``gym.make("Glovebox-v0")``, wrappers included) runs two workloads:

* task: the demo's teleoperated episode (canister from the port tray to the floor, with
  clutching and a grasp), its operator actions recorded once and replayed open-loop, which
  reproduces the episode exactly;
* stress: continuous sinusoidal handle translation and rotation on all axes at once with a
  clutch press every second, which keeps the joint-speed limiter and re-indexing busy.

Two raw baselines step the env's own MjModel with ``mj_step(model, data, nstep=substeps)`` per
env step, no Python in between:

* replay: from the env's start state, setting the TCP target and servo commands the env
  reached at the end of each env step, so the physics does the same work (a moving arm);
* static: from the ``home`` keyframe with the arm holding still.

All three are timed in alternating rounds in the same process. The headline ratio compares the
fastest round of each (best-of-N, as timeit does: interference from the rest of the machine
only ever slows a round down); the median of the per-round ratios is printed beside it.

Usage: python benchmarks/env_step_throughput.py [--steps 2000] [--rounds 5]
(--steps sets the stress workload's length; the task workload is one demo episode.)
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)


def task_actions(seed: int = 0) -> np.ndarray:
    """The demo's scripted operator actions, recorded from one closed-loop episode."""
    from agents.cli.teleop_demo import demo_waypoints
    from glovebox_env.operators.scripted_master import ScriptedMaster

    env = gym.make("Glovebox-v0")
    observation, _ = env.reset(seed=seed)
    core = env.unwrapped
    script = ScriptedMaster(waypoints=demo_waypoints(), master_params=core.master_params, dt_s=core.dt)
    actions = []
    while not script.done and len(actions) < 3000:
        action = script.act(observation)
        actions.append(action)
        observation, *_ = env.step(action)
    env.close()
    return np.array(actions)


def stress_actions(steps: int, seed: int = 0) -> np.ndarray:
    """Smooth, bounded operator input on all six axes with a clutch press of 0.2 s every second."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) / 100.0
    phases = rng.uniform(0, 2 * np.pi, size=6)
    actions = np.zeros((steps, 9))
    for axis in range(6):
        actions[:, axis] = 0.6 * np.sin(2 * np.pi * 0.3 * t + phases[axis])
    actions[:, 3:6] *= 0.5
    actions[:, 6] = np.where((t % 1.0) > 0.8, 1.0, -1.0)
    actions[:, 7] = np.sin(2 * np.pi * 0.2 * t)
    actions[:, 8] = 1.0
    return actions


def time_env(env: gym.Env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        env.step(action)
    return time.perf_counter() - start


def record_commands(env: gym.Env, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Start state, and per env step the mocap pose and ctrl the env had set at its end."""
    env.reset(seed=0)
    data = env.unwrapped.physics.data
    start_state = np.concatenate((data.qpos, data.qvel, data.ctrl, data.mocap_pos.ravel(), data.mocap_quat.ravel()))
    mocap, ctrl = [], []
    for action in actions:
        env.step(action)
        mocap.append(np.concatenate((data.mocap_pos[0], data.mocap_quat[0])))
        ctrl.append(data.ctrl.copy())
    return start_state, np.array(mocap), np.array(ctrl), np.array([data.time])


def time_replay(
    model: mujoco.MjModel, start_state: np.ndarray, mocap: np.ndarray, ctrl: np.ndarray, substeps: int
) -> float:
    data = mujoco.MjData(model)
    nq, nv, nu = model.nq, model.nv, model.nu
    data.qpos[:] = start_state[:nq]
    data.qvel[:] = start_state[nq : nq + nv]
    data.ctrl[:] = start_state[nq + nv : nq + nv + nu]
    data.mocap_pos[0] = start_state[nq + nv + nu : nq + nv + nu + 3]
    data.mocap_quat[0] = start_state[nq + nv + nu + 3 : nq + nv + nu + 7]
    mujoco.mj_forward(model, data)
    start = time.perf_counter()
    for pose, command in zip(mocap, ctrl, strict=False):
        data.mocap_pos[0] = pose[:3]
        data.mocap_quat[0] = pose[3:]
        data.ctrl[:] = command
        mujoco.mj_step(model, data, substeps)
    return time.perf_counter() - start


def time_static(model: mujoco.MjModel, steps: int, substeps: int) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data, substeps)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="env steps per round (default 2000)")
    parser.add_argument("--rounds", type=int, default=5, help="alternating timing rounds (default 5)")
    args = parser.parse_args()

    env = gym.make("Glovebox-v0")
    core = env.unwrapped
    model = core.physics.model
    substeps = core.clocks.physics_steps_per_control_step
    print(
        f"clocks: physics {core.clocks.physics_timestep_s * 1e3:g} ms, haptic {core.clocks.haptic_rate_hz:g} Hz, "
        f"control {core.clocks.control_rate_hz:g} Hz -> {substeps} substeps per env step"
    )
    median = statistics.median
    for name, actions in (("task", task_actions()), ("stress", stress_actions(args.steps))):
        start_state, mocap, ctrl, _ = record_commands(env, actions)
        env_times, replay_times, static_times = [], [], []
        for _ in range(args.rounds):
            env_times.append(time_env(env, actions))
            replay_times.append(time_replay(model, start_state, mocap, ctrl, substeps))
            static_times.append(time_static(model, len(actions), substeps))
        steps = len(actions)
        print(f"{name} workload ({steps} steps, {args.rounds} rounds): {steps / min(env_times):.0f} env steps/s (best)")
        for label, raw_times in (("replay", replay_times), ("static", static_times)):
            per_round = [raw / env_time for raw, env_time in zip(raw_times, env_times, strict=True)]
            print(
                f"  env / raw {label}: best-of {min(raw_times) / min(env_times):.3f}, "
                f"median per round {median(per_round):.3f} (min {min(per_round):.3f}, max {max(per_round):.3f})"
            )
    env.close()
    print("target: env / raw >= 0.7")


if __name__ == "__main__":
    main()
