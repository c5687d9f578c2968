"""A canister that has fallen over is grasped from its side, stood up in the air and set down upright.

The planners read the canister's axis off the scene. Standing, it is grasped from the top as
always (the regression recordings rest on that). Tilted beyond ``SIDE_GRASP_FROM_TILT_RAD``,
it is grasped across its middle with the fingers square to its axis; near a wall (half in the
posting port) nearer its inner end. Held lying, it is turned upright before a set-down, or,
held too near its base for that, laid down in the open and grasped again across its middle.
The episodes run the regular simulated operator on a canister laid on its side.
"""

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from glovebox_env.episode import Episode
from glovebox_env.operators.human_operator import HumanOperator
from glovebox_env.operators.persona import NAMED_PERSONAS
from glovebox_env.sim.spatial import quat_from_rotvec, quat_multiply, quat_to_matrix
from glovebox_env.tasks.plan_parts import (
    SIDE_GRASP_END_MARGIN_M,
    SIDE_GRASP_FROM_TILT_RAD,
    SIDE_GRASP_WALL_MARGIN_M,
    STAND_UP_MIN_TCP_ABOVE_BASE_M,
    STOOD_TOOL_HEADING_RAD,
    canister_grasp,
    held_canister_turn,
    side_grasp_pose,
)
from glovebox_env.tasks.plan_scene import PlanScene
from glovebox_env.tasks.plan_style import NOMINAL_STYLE
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT
from glovebox_env.tasks.registry import TASK_PLANNERS
from glovebox_env.tasks.scene import CANISTER_HEIGHT_M, CANISTER_RADIUS_M, SceneFacts

FACTS = SceneFacts(
    tray_top_z_m=0.22, holder_slot_m=(-0.45, 0.15, 0.2), grid_x_range_m=(-0.3, 0.1), grid_y_range_m=(-0.15, 0.08)
)


def _lying_scene(middle_m, heading_rad, *, held=None, tcp_m=(0.15, -0.15, 0.4), tcp_quat=TOOL_DOWN_QUAT):
    axis = (math.cos(heading_rad), math.sin(heading_rad), 0.0)
    half = CANISTER_HEIGHT_M / 2
    base = (middle_m[0] - half * axis[0], middle_m[1] - half * axis[1], middle_m[2])
    return PlanScene(
        tcp_position_world_m=tcp_m,
        tcp_quat_world=tcp_quat,
        held=held,
        canister_position_world_m=base,
        probe_position_world_m=(-0.45, 0.15, 0.3),
        detector_offset_m=(0.0, 0.0, 0.1),
        facts=FACTS,
        place_xy_m=(0.2, -0.03),
        canister_axis_world=axis,
    )


def _closing_direction(quat_world):
    # The fingers close along the tool's own y axis.
    return quat_to_matrix(quat_world)[:, 1]


@pytest.mark.parametrize("heading", [0.0, 0.7, -1.2, 2.5, math.pi / 2])
def test_a_lying_canister_is_grasped_across_its_middle_square_to_its_axis(heading):
    middle = (0.2, -0.03, CANISTER_RADIUS_M)
    scene = _lying_scene(middle, heading)
    (x, y, z), yaw = side_grasp_pose(scene)
    assert math.hypot(x - middle[0], y - middle[1]) < 1e-9
    # Above the axis, the palm (3 cm up) clear of the top surface, the pads (2.7 cm down) across it.
    assert CANISTER_RADIUS_M - 0.03 < z - middle[2] < 0.027
    assert abs(yaw) <= math.pi / 2 + 1e-12
    plan = canister_grasp(scene, NOMINAL_STYLE, approach_z_m=0.3, lift_z_m=0.3)
    closing = next(w for w in plan if w.gripper_closure >= 0.5)
    axis = np.array(scene.canister_axis_world)
    assert abs(float(_closing_direction(closing.quat_world) @ axis)) < 1e-9
    assert closing.position_world_m == pytest.approx((x, y, z))


def test_a_standing_or_leaning_canister_keeps_the_top_grasp():
    scene = _lying_scene((0.2, -0.03, CANISTER_RADIUS_M), 0.3)
    tilt = SIDE_GRASP_FROM_TILT_RAD - 0.05
    axis = (math.sin(tilt), 0.0, math.cos(tilt))
    leaning = replace(scene, canister_axis_world=axis)
    standing = replace(scene, canister_axis_world=(0.0, 0.0, 1.0))
    for each in (leaning, standing):
        plan = canister_grasp(each, NOMINAL_STYLE, approach_z_m=0.3, lift_z_m=0.3)
        assert all(w.quat_world == TOOL_DOWN_QUAT for w in plan)
        closing = next(w for w in plan if w.gripper_closure >= 0.5)
        assert closing.position_world_m[:2] == pytest.approx(each.canister_position_world_m[:2])


def test_a_canister_lying_into_the_port_is_grasped_nearer_its_inner_end():
    reach_x = 0.60 - SIDE_GRASP_WALL_MARGIN_M  # the right wall's inner face, less the gripper's margin
    # Its middle 1 cm inside the right wall: grasped as far in as the gripper reaches.
    scene = _lying_scene((0.59, 0.0, 0.22 + CANISTER_RADIUS_M), 0.0)
    (x, _, _), _ = side_grasp_pose(scene)
    assert reach_x - 0.005 <= x <= reach_x
    # Lying almost wholly in the sleeve: at the pads' margin from its inner end.
    deep = _lying_scene((0.64, 0.0, 0.22 + CANISTER_RADIUS_M), 0.0)
    (x, _, _), _ = side_grasp_pose(deep)
    assert x == pytest.approx(deep.canister_position_world_m[0] + SIDE_GRASP_END_MARGIN_M)


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.0])
def test_the_turn_stands_the_held_canister_up_base_down_and_points_the_tool_sideways(heading):
    middle = (0.3, 0.0, 0.25)
    scene = _lying_scene(middle, heading)
    tcp, yaw = side_grasp_pose(scene)
    tool = quat_multiply(quat_from_rotvec((0.0, 0.0, yaw)), TOOL_DOWN_QUAT)
    held = replace(scene, held="canister", tcp_position_world_m=tcp, tcp_quat_world=tool)
    turn = held_canister_turn(held)
    assert turn is not None and turn.stands_clear
    # The rotation the turn applies to the tool carries the canister's axis to vertical.
    rotation = quat_to_matrix(turn.quat_world) @ quat_to_matrix(tool).T
    assert rotation @ np.array(scene.canister_axis_world) == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)
    pointing = quat_to_matrix(turn.quat_world)[:, 2]
    assert pointing == pytest.approx(
        [math.cos(STOOD_TOOL_HEADING_RAD), math.sin(STOOD_TOOL_HEADING_RAD), 0.0], abs=1e-9
    )
    # Held across its middle: its base half its length below the TCP.
    assert -turn.base_from_tcp_m[2] == pytest.approx(CANISTER_HEIGHT_M / 2, abs=1e-9)
    upright = replace(held, canister_axis_world=(0.0, 0.0, 1.0))
    assert held_canister_turn(upright) is None


def test_a_canister_held_lying_near_its_base_is_laid_down_and_grasped_again_before_it_is_stood_up():
    middle = (0.3, 0.0, 0.3)
    scene = _lying_scene(middle, 0.0)
    base = scene.canister_position_world_m
    tcp = (base[0] + SIDE_GRASP_END_MARGIN_M, base[1], middle[2] + 0.01)
    held = replace(scene, held="canister", tcp_position_world_m=tcp)
    assert not held_canister_turn(held).stands_clear
    plan = TASK_PLANNERS["place_floor"](held, NOMINAL_STYLE)
    closures = [w.gripper_closure for w in plan]
    # Down and let go, grasp again, then the set-down and the last release.
    assert closures.count(0.0) >= 3 and closures[0] == 1.0
    regrip = next(i for i in range(1, len(plan)) if closures[i - 1] < 0.5 <= closures[i])
    last_down = max(i for i in range(1, len(plan)) if closures[i - 1] >= 0.5 > closures[i])
    assert regrip < last_down
    set_down = plan[last_down]
    assert set_down.position_world_m[2] >= STAND_UP_MIN_TCP_ABOVE_BASE_M
    assert quat_to_matrix(set_down.quat_world)[:, 2] == pytest.approx([1.0, 0.0, 0.0], abs=1e-9)


def _episode_with_a_lying_canister(task, heading_rad, middle_m):
    env = gym.make("Glovebox-v0", task=task)
    core = env.unwrapped
    observation, info = env.reset(seed=3)
    physics = core.physics
    axis = (math.cos(heading_rad), math.sin(heading_rad), 0.0)
    base = [m - CANISTER_HEIGHT_M / 2 * a for m, a in zip(middle_m, axis, strict=True)]
    joint = physics.model.body("canister").jntadr[0]
    address, dof = physics.model.jnt_qposadr[joint], physics.model.jnt_dofadr[joint]
    physics.data.qpos[address : address + 3] = base
    physics.data.qpos[address + 3 : address + 7] = quat_multiply(
        quat_from_rotvec((0.0, 0.0, heading_rad)), quat_from_rotvec((0.0, math.pi / 2, 0.0))
    )
    physics.data.qvel[dof : dof + 6] = 0.0
    physics.forward()
    for _ in range(50):  # let it settle on its side, the operator's hands off
        observation, _, _, _, info = env.step(np.zeros(9))
    assert abs(physics.data.body("canister").xmat[8]) < 0.1
    operator = HumanOperator.for_env(core, persona=NAMED_PERSONAS["steady"], rng=np.random.default_rng(0))
    episode = Episode(env, observation=observation, info=info, driver=operator.act).run()
    return episode, core


@pytest.mark.integration
@pytest.mark.parametrize("heading", [0.7, -1.2])
def test_the_regular_operator_picks_up_a_canister_lying_on_the_port_tray(heading):
    episode, core = _episode_with_a_lying_canister("post_in", heading, (0.5, 0.0, 0.22 + CANISTER_RADIUS_M))
    assert episode.info["success"]
    assert core.grasp.held == "canister"
    assert episode.info["unsafe_contact_count"] == 0


@pytest.mark.integration
@pytest.mark.parametrize("heading", [0.0, 2.5])
def test_the_regular_operator_posts_out_a_canister_lying_on_the_floor_standing_up(heading):
    episode, core = _episode_with_a_lying_canister("post_out", heading, (0.2, -0.03, CANISTER_RADIUS_M))
    assert episode.info["success"]
    assert core.physics.data.body("canister").xmat[8] > math.cos(math.radians(15.0))
