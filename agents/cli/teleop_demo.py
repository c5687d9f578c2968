"""The teleoperation demo: a scripted operator posts the canister from the port tray to the floor.

Runs one ``Glovebox-v0`` episode driven through the master only (clutching included), records
what happened, and returns a summary; :mod:`agents.cli.teleop_plots` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.operators.scripted_master import ScriptedMaster
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint

#: Where the demo puts the canister down on the floor [m].
PLACE_XY_M = (0.25, -0.10)


def demo_waypoints() -> list[Waypoint]:
    """Turn the tool down in front of the arm, grasp the canister on the port tray, place it."""
    down = TOOL_DOWN_QUAT
    place_x, place_y = PLACE_XY_M
    return [
        Waypoint((0.15, -0.15, 0.40), down, 0.0, dwell_s=0.2, tolerance_m=0.02),
        Waypoint((0.45, 0.0, 0.40), down, 0.0, dwell_s=0.2),
        Waypoint((0.50, 0.0, 0.32), down, 0.0, dwell_s=0.3, tolerance_m=0.005),
        Waypoint((0.50, 0.0, 0.32), down, 1.0, dwell_s=0.8),
        Waypoint((0.50, 0.0, 0.40), down, 1.0, dwell_s=0.2),
        Waypoint((place_x, place_y, 0.25), down, 1.0, dwell_s=0.2),
        Waypoint((place_x, place_y, 0.105), down, 1.0, dwell_s=0.3, tolerance_m=0.005),
        Waypoint((place_x, place_y, 0.105), down, 0.0, dwell_s=0.6),
        Waypoint((place_x, place_y, 0.28), down, 0.0, dwell_s=0.2),
    ]


@dataclass
class EpisodeRecord:
    """Per-step traces of a teleoperated episode (arrays of shape (T, ...), SI units)."""

    time_s: list[float] = field(default_factory=list)
    ee_position_world_m: list[np.ndarray] = field(default_factory=list)
    handle_position_m: list[np.ndarray] = field(default_factory=list)
    clutch: list[bool] = field(default_factory=list)
    feedback_force_n: list[float] = field(default_factory=list)
    wrist_force_n: list[float] = field(default_factory=list)
    joint_effort: list[np.ndarray] = field(default_factory=list)
    unsafe_contacts: list[int] = field(default_factory=list)

    def append(self, observation: dict[str, np.ndarray], info: dict[str, object]) -> None:
        """Add one env step."""
        self.time_s.append(float(info["time_s"]))  # type: ignore[arg-type]
        self.ee_position_world_m.append(observation["ee_pose"][:3].copy())
        self.handle_position_m.append(observation["master_pose"][:3].copy())
        self.clutch.append(bool(observation["clutch"][0]))
        self.feedback_force_n.append(float(np.linalg.norm(observation["feedback_wrench"][:3])))
        self.wrist_force_n.append(float(np.linalg.norm(observation["wrist_wrench"][:3])))
        self.joint_effort.append(observation["joint_state"][16:24].copy())
        self.unsafe_contacts.append(int(info["unsafe_contact_count"]))  # type: ignore[call-overload]


@dataclass(frozen=True)
class DemoSummary:
    """What the demo episode achieved.

    Attributes:
        success: the canister rests on the floor within 5 cm of the place point.
        duration_s: simulated time until the script finished (or the time limit) [s].
        clutch_count: clutch presses.
        master_path_m: distance travelled by the handle [m].
        tcp_path_m: distance travelled by the TCP [m].
        peak_feedback_force_n: largest force rendered on the handle [N].
        peak_wrist_force_n: largest external force at the wrist [N].
        unsafe_contact_steps: env steps with a wall / panel / glove-port / posting-port contact.
        canister_position_world_m: where the canister ended up [m].
        wall_time_s: wall-clock time of the episode [s].
    """

    success: bool
    duration_s: float
    clutch_count: int
    master_path_m: float
    tcp_path_m: float
    peak_feedback_force_n: float
    peak_wrist_force_n: float
    unsafe_contact_steps: int
    canister_position_world_m: tuple[float, float, float]
    wall_time_s: float

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        x, y, z = self.canister_position_world_m
        return [
            f"success                {self.success}",
            f"duration               {self.duration_s:.2f} s simulated ({self.wall_time_s:.2f} s wall)",
            f"clutch presses         {self.clutch_count}",
            f"master handle path     {self.master_path_m:.3f} m",
            f"TCP path               {self.tcp_path_m:.3f} m",
            f"peak feedback force    {self.peak_feedback_force_n:.2f} N",
            f"peak wrist force       {self.peak_wrist_force_n:.2f} N",
            f"unsafe contact steps   {self.unsafe_contact_steps}",
            f"canister at            ({x:.3f}, {y:.3f}, {z:.3f}) m",
        ]


def _path_length(points: list[np.ndarray]) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points), axis=0), axis=1)))


class _FollowScript(EpisodeHook):
    """Records every step, shows the waypoints reached, and ends the episode with the script."""

    def __init__(self, script: ScriptedMaster, record: EpisodeRecord, bar: tqdm) -> None:
        self.script = script
        self.record = record
        self.bar = bar

    def after_step(self, episode: Episode) -> None:
        self.record.append(episode.observation, episode.info)
        self.bar.update(self.script.index - self.bar.n)
        if self.script.done:
            episode.stop("script done")


def run_teleop_demo(*, seed: int = 0, progress: bool = True) -> tuple[DemoSummary, EpisodeRecord]:
    """Run the scripted teleoperation episode; returns its summary and traces."""
    import time

    from glovebox_env.env import GloveboxEnv

    env = gym.make("Glovebox-v0")
    core = cast(GloveboxEnv, env.unwrapped)
    observation, info = env.reset(seed=seed)
    script = ScriptedMaster(waypoints=demo_waypoints(), master_params=core.master_params, dt_s=core.dt)
    record = EpisodeRecord()
    record.append(observation, info)
    start = time.perf_counter()
    with tqdm(total=len(script.waypoints), desc="teleop demo", unit="waypoint", disable=not progress) as bar:
        follow = _FollowScript(script, record, bar)
        info = Episode(env, observation=observation, info=info, driver=script.act, hooks=[follow]).run().info
    wall = time.perf_counter() - start
    canister = core.physics.data.body("canister").xpos.copy()
    env.close()
    place = np.array(PLACE_XY_M)
    success = bool(canister[2] < 0.01 and np.linalg.norm(canister[:2] - place) < 0.05)
    summary = DemoSummary(
        success=success,
        duration_s=record.time_s[-1],
        clutch_count=int(info["clutch_count"]),
        master_path_m=_path_length(record.handle_position_m),
        tcp_path_m=_path_length(record.ee_position_world_m),
        peak_feedback_force_n=max(record.feedback_force_n),
        peak_wrist_force_n=max(record.wrist_force_n),
        unsafe_contact_steps=sum(1 for count in record.unsafe_contacts if count),
        canister_position_world_m=(float(canister[0]), float(canister[1]), float(canister[2])),
        wall_time_s=wall,
    )
    return summary, record
