"""``Glovebox-v0``: haptic teleoperation of a Kinova Gen3 in a nuclear glovebox."""

from __future__ import annotations

from typing import Any, cast

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from glovebox_env.action_layout import ACTION_SIZE, decode_action
from glovebox_env.clocks import Clocks
from glovebox_env.errors import ConfigurationError
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.haptics.force_rendering import FeedbackGains
from glovebox_env.haptics.master_device import MasterState
from glovebox_env.haptics.master_handle import HandParams
from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.haptics.slave_controller import SlaveControllerParams
from glovebox_env.haptics.teleop import TeleopLoop
from glovebox_env.haptics.workspace import SlaveWorkspace
from glovebox_env.radiation.field import PointSource, ProbeCounter, RadiationField
from glovebox_env.sim.contacts import ContactMonitor, ContactReport, contact_geoms
from glovebox_env.sim.grasp import GraspDetector
from glovebox_env.sim.physics import (
    READOUT_EE_POSE,
    READOUT_JOINT_LIMIT_MARGIN,
    READOUT_JOINT_STATE,
    READOUT_WRIST_WRENCH,
    GloveboxPhysics,
)
from glovebox_env.sim.rendering import SceneRenderer
from glovebox_env.sim.spatial import vec3
from glovebox_env.tasks import Task, make_task

#: Reach sphere radius about joint 2 for commanded TCP targets [m]: J2-to-flange 0.9026 plus
#: flange-to-TCP 0.13, less a margin that keeps the arm out of its straight, singular pose.
DEFAULT_REACH_RADIUS_M = 0.95
NEAR_JOINT_LIMIT_RAD = 0.1
#: The canister's source as the probe sees it [counts/s at 1 m], and the room background.
CANISTER_STRENGTH_CPS_AT_1M = 30.0
BACKGROUND_CPS = 2.0
#: The MultiBinary observations' two values (copied into each observation).
_ON = np.ones(1, dtype=np.int8)
_OFF = np.zeros(1, dtype=np.int8)


def _pose_box(size: int) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)


def _master_pose_box(params: MasterParams) -> spaces.Box:
    half = params.workspace_half_extent_m
    return spaces.Box(np.array([-half] * 3 + [-1.0] * 4), np.array([half] * 3 + [1.0] * 4), dtype=np.float64)


def _feedback_box(params: MasterParams) -> spaces.Box:
    force = params.peak_force_n
    torque = params.peak_torque_nm
    return spaces.Box(np.array([-force] * 3 + [-torque] * 3), np.array([force] * 3 + [torque] * 3), dtype=np.float64)


class GloveboxEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """Haptic teleoperation of a Kinova Gen3 7-DoF arm in a nuclear glovebox.

    An operator moves the handle of a Virtuose-6D-like master, presses its clutch to re-index
    the master's small workspace, holds its dead-man switch and works the gripper trigger; the
    arm follows through position-position coupling and the operator feels the wrist contact
    wrench and the arm's limits. An assist policy may act on the slave side through
    :meth:`set_assist`. Frames: world origin at the centre of the glovebox floor, +x right,
    +y into the box (away from the operator), +z up; the master frame has the world's axes.

    **Action** ``Box(-1, 1, (9,), float32)``, the operator's input, held for one env step
    (float64 input is accepted as it is):

    | index | name | unit | meaning |
    |---|---|---|---|
    | 0-2 | handle velocity x, y, z | x max_handle_speed_m_s [m/s] | hand motion, master frame |
    | 3-5 | handle angular velocity x, y, z | x max_handle_rate_rad_s [rad/s] | hand rotation, master frame |
    | 6 | clutch | > 0 pressed | indexing button (re-index per ``MasterParams.indexing_mode``) |
    | 7 | gripper | -1 open .. +1 closed | gripper closure (a + 1) / 2 |
    | 8 | dead-man | >= 0 engaged | hand on the handle; released: the slave holds, no force |

    **Observation** ``Dict``:

    | key | shape | unit | content |
    |---|---|---|---|
    | joint_state | (24,) | rad, rad/s, N m (gripper m, m/s, N) | positions, velocities, efforts of joint_1..joint_7 and the gripper (:data:`~glovebox_env.sim.physics.JOINT_STATE_CHANNELS`) |
    | ee_pose | (7,) | m, quaternion | TCP position and orientation (w, x, y, z), world frame |
    | ee_target_pose | (7,) | m, quaternion | commanded TCP target after rate limiting, world frame |
    | master_pose | (7,) | m, quaternion | handle pose in the master workspace (centre = origin) |
    | clutch | (1,) MultiBinary | - | 1 while the clutch is held and re-indexing |
    | deadman | (1,) MultiBinary | - | 1 while the dead-man switch is engaged |
    | wrist_wrench | (6,) | N, N m | external wrench on the gripper and payload at the wrist force-torque site, site frame, gripper weight tared |
    | feedback_wrench | (6,) | N, N m | wrench rendered on the handle, master frame, after saturation |

    **Reward**: the sum of the task's named terms, each also in ``info`` as ``reward_*``. The
    default task ``"free"`` gives ``reward_unsafe_contact`` = -1 on every step with an unsafe
    contact.

    **Start state**: the task's (``"free"``: the ``home`` keyframe with joint noise of
    0.02 rad), the handle at the centre of its workspace coupled to the TCP, no assist.

    **Episode end**: the task may terminate; the time limit (12000 steps = 120 s) comes from
    registration and ``truncated`` is never set by the env itself.

    **Info**: ``reward_*`` terms; ``task``; ``time_s``; ``unsafe_contacts`` (tuple of
    (moving geom, surface geom) names), ``unsafe_contact_count``,
    ``max_unsafe_contact_force_n``; ``joint_limit_margin_rad`` (7,) (inf for continuous
    joints) and ``near_joint_limit`` (any margin below 0.1 rad); ``clutch_engaged``,
    ``master_state`` ("coupled", "indexing", "released"), ``clutch_count``;
    ``feedback_saturated``; ``assist_weight``; ``workspace_clamped``; ``held_object`` (the
    payload both finger pads touch: "canister", "probe" or None); ``probe_reading_cps``, the
    radiation probe's count rate [counts/s] over its last completed counting window while it is
    held (Poisson counts from the canister's source, 30 counts/s at 1 m, and a 2 counts/s
    background), None otherwise.

    **Arguments** (keyword-only):

    | argument | default | meaning |
    |---|---|---|
    | task | "free" | task name or a :class:`~glovebox_env.tasks.Task` instance |
    | render_mode | None | None, "rgb_array" (headless) or "human" (MuJoCo viewer) |
    | clocks | None | :class:`~glovebox_env.clocks.Clocks`; None: its defaults (0.5 ms physics, 500 Hz haptic, 100 Hz control) |
    | sleep_resting_bodies | False | let free bodies at rest sleep until touched (MuJoCo's sleeping islands); ``**fidelity_named("fast").env_kwargs()`` sets this and 2 ms physics (:mod:`glovebox_env.fidelity`) |
    | master_params | None | :class:`~glovebox_env.haptics.master_params.MasterParams`; None: its defaults |
    | hand_params | None | :class:`~glovebox_env.haptics.master_handle.HandParams`; None: its defaults |
    | feedback_gains | None | :class:`~glovebox_env.haptics.force_rendering.FeedbackGains`; None: its defaults |
    | controller_params | None | :class:`~glovebox_env.haptics.slave_controller.SlaveControllerParams`; None: its defaults |
    | reach_radius_m | 0.95 | reach sphere about joint 2 that bounds commanded targets [m] |
    | camera | "front_camera" | camera for rgb_array: front_camera, top_camera or wrist_camera |
    | width | 640 | rendered frame width [px] |
    | height | 480 | rendered frame height [px] |
    | probe_integration_time_s | 0.1 | the radiation probe's counting window [s], a whole number of env steps |
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}  # noqa: RUF012 (Gymnasium's convention)

    def __init__(
        self,
        *,
        task: str | Task = "free",
        render_mode: str | None = None,
        clocks: Clocks | None = None,
        sleep_resting_bodies: bool = False,
        master_params: MasterParams | None = None,
        hand_params: HandParams | None = None,
        feedback_gains: FeedbackGains | None = None,
        controller_params: SlaveControllerParams | None = None,
        reach_radius_m: float = DEFAULT_REACH_RADIUS_M,
        camera: str = "front_camera",
        width: int = 640,
        height: int = 480,
        probe_integration_time_s: float = 0.1,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigurationError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        groups = (
            ("clocks", clocks, Clocks),
            ("master_params", master_params, MasterParams),
            ("hand_params", hand_params, HandParams),
            ("feedback_gains", feedback_gains, FeedbackGains),
            ("controller_params", controller_params, SlaveControllerParams),
        )
        for name, value, kind in groups:
            if value is not None and not isinstance(value, kind):
                raise ConfigurationError(f"{name} must be a {kind.__name__} or None, got {value!r}")
        self.clocks = Clocks() if clocks is None else clocks
        self.master_params = MasterParams() if master_params is None else master_params
        self.task = self._make_task(task)
        self.physics = GloveboxPhysics(
            timestep_s=self.clocks.physics_timestep_s, sleep_resting_bodies=sleep_resting_bodies
        )
        self.workspace = self._make_workspace(reach_radius_m)
        self.teleop = TeleopLoop(
            physics=self.physics,
            clocks=self.clocks,
            workspace=self.workspace,
            master_params=self.master_params,
            hand_params=HandParams() if hand_params is None else hand_params,
            feedback_gains=FeedbackGains() if feedback_gains is None else feedback_gains,
            controller_params=SlaveControllerParams() if controller_params is None else controller_params,
        )
        self.contacts = ContactMonitor(self.physics.model)
        self.grasp = GraspDetector(self.physics.model)
        self.radiation = RadiationField(
            sources=[
                PointSource(
                    position_world_m=(0.0, 0.0, 0.0), strength_cps_at_1m=CANISTER_STRENGTH_CPS_AT_1M, name="canister"
                )
            ],
            background_cps=BACKGROUND_CPS,
        )
        self.probe = ProbeCounter(integration_time_s=probe_integration_time_s, step_s=self.clocks.dt)
        self._canister_source = self.physics.data.site("canister_source").xpos
        self._fixed_source_positions: list[list[float]] = []
        self._probe_detector = self.physics.probe_detector_view
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.clocks.render_fps}
        self._renderer = SceneRenderer(
            model=self.physics.model, data=self.physics.data, camera=camera, width=width, height=height
        )

        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_SIZE,), dtype=np.float32)
        self.observation_space = cast(
            spaces.Space[dict[str, np.ndarray]],
            spaces.Dict(
                {
                    "joint_state": _pose_box(24),
                    "ee_pose": _pose_box(7),
                    "ee_target_pose": _pose_box(7),
                    "master_pose": _master_pose_box(self.master_params),
                    "clutch": spaces.MultiBinary(1),
                    "deadman": spaces.MultiBinary(1),
                    "wrist_wrench": _pose_box(6),
                    "feedback_wrench": _feedback_box(self.master_params),
                }
            ),
        )

    @property
    def dt(self) -> float:
        """Env step duration [s]."""
        return self.clocks.dt

    @staticmethod
    def _make_task(task: str | Task) -> Task:
        if isinstance(task, Task):
            return task
        return make_task(task)

    def _make_workspace(self, reach_radius_m: float) -> SlaveWorkspace:
        model = self.physics.model
        site = model.site("slave_workspace")
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, self.physics.home_key)
        mujoco.mj_kinematics(model, data)
        return SlaveWorkspace(
            box_center_world_m=data.site("slave_workspace").xpos.copy(),
            box_half_extent_m=site.size.copy(),
            reach_center_world_m=data.body("half_arm_1_link").xpos.copy(),
            reach_radius_m=reach_radius_m,
        )

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self.probe.reset()
        self.grasp.reset()
        self.task.initialize_episode(self.physics, self.np_random)
        self._build_radiation_field()
        self.physics.forward()
        self.teleop.reset()
        # Again, so forces and sensors reflect the TCP target the reset just set.
        self.physics.forward()
        self.physics.read_out()
        contacts, held = self._contacts_and_held()
        outcome = self.task.evaluate(self.physics, contacts, held)
        info = self._info(outcome.reward_terms, contacts)
        info.update(self._probe_info(held, advance=False))
        info.update(outcome.info)
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        params = self.master_params
        self.teleop.run(
            decode_action(
                action,
                max_handle_speed_m_s=params.max_handle_speed_m_s,
                max_handle_rate_rad_s=params.max_handle_rate_rad_s,
            )
        )
        contacts, held = self._contacts_and_held()
        outcome = self.task.evaluate(self.physics, contacts, held)
        reward = float(sum(outcome.reward_terms.values()))
        info = self._info(outcome.reward_terms, contacts)
        info.update(self._probe_info(held, advance=True))
        info.update(outcome.info)
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, bool(outcome.terminated), False, info

    def set_assist(self, command: AssistCommand | None) -> None:
        """Set the slave-side assist command (None: no assist); it holds until changed.

        When the assist lets go (None, or ``blend_weight`` 0) the master re-anchors so the
        operator resumes from the current target with no jump.
        """
        self.teleop.set_assist(command)

    def reanchor_operator(self) -> None:
        """Re-anchor the master at the current target (call when an assist starts handing back).

        With a falling blend weight the arm then moves from where it is towards wherever the
        operator now drives it, instead of back to where the operator's target was left.
        """
        self.teleop.reanchor_operator()

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self._renderer.render_rgb()
        if self.render_mode == "human":
            self._renderer.sync_viewer()
        return None

    def close(self) -> None:
        self._renderer.close()

    # ------------------------------------------------------------------ plumbing
    def _contacts_and_held(self) -> tuple[ContactReport, str | None]:
        """The unsafe contacts and the held payload, from one read of MjData's contacts."""
        data = self.physics.data
        geoms = contact_geoms(data)
        return self.contacts.report(data, geoms=geoms), self.grasp.held_body(data, geoms=geoms)

    def _observation(self) -> dict[str, np.ndarray]:
        teleop = self.teleop
        controller = teleop.controller
        handle = teleop.handle
        master = teleop.master
        # Filled by the haptic loop's last physics step (or by reset).
        readout = self.physics.readout_arrays.out
        return {
            "joint_state": readout[READOUT_JOINT_STATE].copy(),
            "ee_pose": readout[READOUT_EE_POSE].copy(),
            "ee_target_pose": np.array(controller.commanded_position_world_m + controller.commanded_quat_world),
            "master_pose": np.array(handle.handle_position_m + handle.handle_quat),
            "clutch": (_ON if master.indexing else _OFF).copy(),
            "deadman": (_OFF if master.state is MasterState.RELEASED else _ON).copy(),
            "wrist_wrench": readout[READOUT_WRIST_WRENCH].copy(),
            "feedback_wrench": np.array(teleop.renderer.wrench_master),
        }

    def _build_radiation_field(self) -> None:
        """The canister's source (it moves with the canister) and the task's fixed sources."""
        canister = PointSource(
            position_world_m=(0.0, 0.0, 0.0), strength_cps_at_1m=CANISTER_STRENGTH_CPS_AT_1M, name="canister"
        )
        fixed = self.task.radiation_sources()
        self.radiation = RadiationField(sources=[canister, *fixed], background_cps=BACKGROUND_CPS)
        self._fixed_source_positions = [list(source.position_world_m) for source in fixed]

    def _probe_info(self, held: str | None, *, advance: bool) -> dict[str, Any]:
        if advance:
            rate = None
            if held == "probe":
                x, y, z = self._probe_detector.tolist()
                sources = [self._canister_source.tolist(), *self._fixed_source_positions]
                rate = self.radiation.rate_at_cps(x, y, z, sources)
            reading = self.probe.advance(rate, self.np_random)
            if self.probe.fresh and reading is not None:
                self.task.record_reading(vec3(self._probe_detector), reading)
        return {"held_object": held, "probe_reading_cps": self.probe.reading_cps}

    def _info(self, reward_terms: dict[str, float], contacts: ContactReport) -> dict[str, Any]:
        teleop = self.teleop
        margin = self.physics.readout_arrays.out[READOUT_JOINT_LIMIT_MARGIN].copy()
        return {
            **reward_terms,
            "task": self.task.active_name,
            "time_s": self.physics.time_s,
            "unsafe_contacts": contacts.pairs,
            "unsafe_contact_count": contacts.count,
            "max_unsafe_contact_force_n": contacts.max_normal_force_n,
            "joint_limit_margin_rad": margin,
            "near_joint_limit": min(margin.tolist()) < NEAR_JOINT_LIMIT_RAD,
            "clutch_engaged": teleop.master.indexing,
            "master_state": teleop.master.state.value,
            "clutch_count": teleop.master.clutch_count,
            "feedback_saturated": teleop.renderer.saturated,
            "assist_weight": teleop.assist_weight,
            "workspace_clamped": teleop.master.workspace_clamped,
        }
