"""The MJCF: pinned sizes, names, the Gen3's published kinematics and masses, reachability."""

import math

import mujoco
import numpy as np
import pytest

from glovebox_env.sim.physics import ARM_JOINT_NAMES, GEN3_HOME_QPOS_RAD, GloveboxPhysics, glovebox_model_path
from glovebox_env.tasks.inverse_kinematics import solve_tcp_ik

# DESIGN.md section 3: parent-to-child joint origins (xyz [m], roll [rad]; pitch = yaw = 0).
GEN3_JOINT_ORIGINS = [
    ((0.0, 0.0, 0.15643), math.pi),
    ((0.0, 0.005375, -0.12838), math.pi / 2),
    ((0.0, -0.21038, -0.006375), -math.pi / 2),
    ((0.0, 0.006375, -0.21038), math.pi / 2),
    ((0.0, -0.20843, -0.006375), -math.pi / 2),
    ((0.0, 0.00017505, -0.10593), math.pi / 2),
    ((0.0, -0.10593, -0.00017505), -math.pi / 2),
]
GEN3_TOOL_ORIGIN = ((0.0, 0.0, -0.061525), math.pi)
GEN3_RANGES = {"joint_2": 2.2497, "joint_4": 2.5796, "joint_6": 2.0996}
GEN3_LINK_MASSES = {
    "base_link": 1.697,
    "shoulder_link": 1.3773,
    "half_arm_1_link": 1.1636,
    "half_arm_2_link": 1.1636,
    "forearm_link": 0.9302,
    "spherical_wrist_1_link": 0.6781,
    "spherical_wrist_2_link": 0.6781,
    "bracelet_link": 0.50,
}
MOUNT_POSITION = np.array([0.0, 0.25, 0.0])
MOUNT_YAW = -math.pi / 2
TCP_OFFSET_M = 0.13


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(glovebox_model_path()))


def test_pinned_model_sizes(model):
    sizes = {
        name: getattr(model, name)
        for name in (
            "nq",
            "nv",
            "nu",
            "nbody",
            "njnt",
            "ngeom",
            "nsite",
            "ncam",
            "nsensor",
            "nmocap",
            "nkey",
            "neq",
            "nexclude",
        )
    }
    assert sizes == {
        "nq": 23,
        "nv": 21,
        "nu": 14,
        "nbody": 22,
        "njnt": 11,
        "ngeom": 64,
        "nsite": 9,
        "ncam": 3,
        "nsensor": 2,
        "nmocap": 1,
        "nkey": 1,
        "neq": 1,
        "nexclude": 2,
    }
    assert model.opt.timestep == pytest.approx(0.0005)


def test_every_element_is_named(model):
    for kind, count in [
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
    ]:
        names = [mujoco.mj_id2name(model, kind, index) for index in range(count)]
        start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body
        assert all(names[start:]), f"unnamed {kind}: {names}"
    assert {model.cam(i).name for i in range(model.ncam)} == {"front_camera", "top_camera", "wrist_camera"}


def test_base_shoulder_pair_is_excluded(model):
    base = model.body("base_link").id
    shoulder = model.body("shoulder_link").id
    pairs = {
        frozenset((int(model.exclude_signature[i] >> 16), int(model.exclude_signature[i] & 0xFFFF)))
        for i in range(model.nexclude)
    }
    assert frozenset((base, shoulder)) in pairs


FIXED_PART_BODIES = (
    "right_wall",
    "glove_port_left_mount",
    "glove_port_right_mount",
    "posting_port_flange",
    "posting_port_sleeve",
    "port_tray_mount",
    "probe_holder",
)


def test_fixed_parts_are_welded_to_the_world_and_the_world_body_collides_only_as_planes(model):
    """The broad phase sorts bodies by their bounding boxes: the fixed parts keep bodies of their
    own (no joints, so fixed to the world and never colliding with it or with each other), and
    the world body holds nothing that collides but the unbounded face planes."""
    for name in FIXED_PART_BODIES:
        body = model.body(name)
        assert body.parentid[0] == 0 and body.weldid[0] == 0 and body.dofnum[0] == 0, name
        assert body.geomnum[0] > 0, name
    world_colliders = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == 0 and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    assert {model.geom(g).name for g in world_colliders} == {"floor", "ceiling", "wall_back", "wall_left", "panel"}
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in world_colliders)
    # Every box, cylinder and capsule of the glovebox itself sits in one of the fixed parts.
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith(("wall_right", "glove", "port_", "holder_")):
            assert model.body(int(model.geom_bodyid[g])).name in FIXED_PART_BODIES, name


def test_overlapping_fixed_parts_make_no_contacts(model):
    """The wall, the port's flange and sleeve and the tray overlap where they join; welded to
    the world, they must yield no contacts (or every physics step would pay for them)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    fixed = [
        g
        for g in range(model.ngeom)
        if model.body_weldid[model.geom_bodyid[g]] == 0
        and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE
        and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    fromto = np.zeros(6)
    overlapping = [
        (a, b)
        for a in fixed
        for b in fixed
        if a < b
        and model.geom_bodyid[a] != model.geom_bodyid[b]
        and mujoco.mj_geomDistance(model, data, a, b, 0.01, fromto) < 0.0
    ]
    assert len(overlapping) > 10  # the joins exist, so the check below means something
    fixed_set = set(fixed)
    contacts = [(int(a), int(b)) for a, b in data.contact.geom[: data.ncon]]
    assert not [pair for pair in contacts if pair[0] in fixed_set and pair[1] in fixed_set]


@pytest.mark.parametrize("face", ["floor", "ceiling", "wall_back", "wall_left", "panel"])
def test_plane_faces_lie_on_the_drawn_slabs_inner_faces_and_face_inwards(model, face):
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    plane, slab = model.geom(face), model.geom(f"visual_{face}")
    assert plane.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and plane.contype[0] and plane.conaffinity[0]
    assert slab.contype[0] == 0 and slab.conaffinity[0] == 0 and slab.rgba[3] > 0.0 and plane.rgba[3] == 0.0
    normal = data.geom_xmat[plane.id].reshape(3, 3)[:, 2]
    centre = np.array([0.0, 0.0, 0.45])  # the interior's centre
    point = data.geom_xpos[plane.id]
    assert float(normal @ (centre - point)) > 0.3, "the plane's normal must point into the box"
    # The slab's inner face: its centre less its half-thickness along the normal.
    slab_centre = data.geom_xpos[slab.id]
    half_thickness = float(np.min(model.geom_size[slab.id]))
    np.testing.assert_allclose(float(normal @ (slab_centre - point)), -half_thickness, atol=1e-9)


def test_the_home_scene_touches_none_of_the_wall_planes(model):
    """The planes are half-spaces: nothing of the home scene (arm, canister on the tray, probe
    in its holder) lies behind one."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    faces = {model.geom(name).id for name in ("ceiling", "wall_back", "wall_left", "panel")}
    touched = {int(g) for pair in data.contact.geom[: data.ncon] for g in pair} & faces
    assert not touched


def test_home_keyframe_is_the_gen3_home_pose_and_contact_free_for_the_arm(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    np.testing.assert_allclose(data.qpos[:7], GEN3_HOME_QPOS_RAD, atol=1e-6)
    mujoco.mj_forward(model, data)
    arm_bodies = {model.body(name).id for name in GEN3_LINK_MASSES} | {
        model.body(name).id for name in ("gripper_base", "left_finger", "right_finger")
    }
    for index in range(data.ncon):
        contact = data.contact[index]
        bodies = {model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]}
        assert not bodies & arm_bodies, f"arm contact at home: {model.geom(contact.geom1).name}"


def _rot_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _table_forward_kinematics(q):
    """Flange and TCP pose from the published joint-origin table, independent of MuJoCo."""
    rotation = _rot_z(MOUNT_YAW)
    position = MOUNT_POSITION.copy()
    for (xyz, roll), angle in zip(GEN3_JOINT_ORIGINS, q, strict=False):
        position = position + rotation @ np.array(xyz)
        rotation = rotation @ _rot_x(roll) @ _rot_z(angle)
    xyz, roll = GEN3_TOOL_ORIGIN
    position = position + rotation @ np.array(xyz)
    rotation = rotation @ _rot_x(roll)
    return position, rotation, position + rotation @ np.array([0.0, 0.0, TCP_OFFSET_M])


def test_mujoco_kinematics_match_the_published_joint_origins(model):
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    flange = model.body("gripper_base").id
    tcp = model.site("tcp").id
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, size=7)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        position, rotation, tcp_position = _table_forward_kinematics(q)
        np.testing.assert_allclose(data.xpos[flange], position, atol=1e-9)
        np.testing.assert_allclose(data.xmat[flange].reshape(3, 3), rotation, atol=1e-9)
        np.testing.assert_allclose(data.site_xpos[tcp], tcp_position, atol=1e-9)


def test_joint_ranges_masses_and_torque_limits_follow_the_gen3(model):
    for name in ARM_JOINT_NAMES:
        joint = model.joint(name)
        if name in GEN3_RANGES:
            assert bool(joint.limited[0])
            np.testing.assert_allclose(joint.range, [-GEN3_RANGES[name], GEN3_RANGES[name]])
        else:
            assert not bool(joint.limited[0]), f"{name} is continuous on the Gen3"
        trip = 105.0 if int(name[-1]) <= 4 else 52.0
        np.testing.assert_allclose(model.jnt_actfrcrange[joint.id], [-trip, trip])
    for name, mass in GEN3_LINK_MASSES.items():
        assert model.body(name).mass[0] == pytest.approx(mass)


TOOL_DOWN = np.array([0.0, 1.0, 0.0, 0.0])
TOOL_TOWARDS_PORT = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])


@pytest.mark.parametrize(
    ("name", "position", "quat"),
    [
        ("canister on the port tray, top grasp", (0.50, 0.0, 0.32), TOOL_DOWN),
        ("probe in its holder, top grasp", (-0.45, 0.15, 0.33), TOOL_DOWN),
        ("canister on the floor", (0.25, -0.10, 0.10), TOOL_DOWN),
        ("grid corner front left, probe at survey height", (-0.30, -0.15, 0.185), TOOL_DOWN),
        ("grid corner front right", (0.10, -0.15, 0.185), TOOL_DOWN),
        ("grid corner rear left", (-0.30, 0.08, 0.185), TOOL_DOWN),
        ("grid corner rear right", (0.10, 0.08, 0.185), TOOL_DOWN),
        ("inside the posting-port sleeve", (0.70, 0.0, 0.31), TOOL_TOWARDS_PORT),
    ],
)
def test_task_poses_are_reachable(name, position, quat):
    physics = GloveboxPhysics()
    result = solve_tcp_ik(physics, target_position_world_m=np.array(position), target_quat_world=quat)
    assert result.success, f"{name}: {result}"
    limited = physics.arm_joint_limited
    q = result.joint_position_rad
    assert np.all(q[limited] >= physics.arm_lower_rad[limited]) and np.all(q[limited] <= physics.arm_upper_rad[limited])
