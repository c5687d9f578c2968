"""ROS bags: a ``sensor_msgs/JointState`` topic of a ROS 1 ``.bag`` or ROS 2 bag folder as a recording.

Read with ``rosbags`` (no ROS installation needed) and resampled to 100 Hz; the label and the
group come from the bag's name. The gripper's joint may go by any name of
:data:`GRIPPER_JOINT_ALIASES`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from intent.channels import select_channels
from intent.recording import (
    JOINT_CHANNELS,
    RECORDED_JOINTS,
    Recording,
    RecordingError,
    group_from_name,
    label_from_name,
    resample_to_grid,
)

#: Joint names a JointState message may use for the gripper's driving joint.
GRIPPER_JOINT_ALIASES: tuple[str, ...] = ("gripper", "finger_joint", "finger_left", "robotiq_85_left_knuckle_joint")


def read_bag_recording(path: Path, *, topic: str = "/joint_states", group: str | None = None) -> Recording:
    """One ROS 1 or ROS 2 bag's JointState topic, resampled to 100 Hz (label from the name)."""
    from rosbags.highlevel import AnyReader

    try:
        reader_context = AnyReader([path])
        reader = reader_context.__enter__()
    except Exception as error:
        raise RecordingError(f"{path}: not a readable ROS bag ({type(error).__name__}: {error})") from None
    try:
        connections = [c for c in reader.connections if c.topic == topic]
        if not connections:
            topics = sorted({c.topic for c in reader.connections})
            raise RecordingError(f"{path}: no topic {topic!r}; topics in the bag: {topics}")
        if any(c.msgtype != "sensor_msgs/msg/JointState" for c in connections):
            raise RecordingError(f"{path}: topic {topic!r} is {connections[0].msgtype}, not sensor_msgs/JointState")
        times, rows = [], []
        for connection, timestamp, raw in reader.messages(connections=connections):
            message: Any = reader.deserialize(raw, connection.msgtype)
            rows.append(_joint_state_row(message, path))
            stamp = message.header.stamp
            stamp_s = stamp.sec + 1e-9 * stamp.nanosec
            times.append(stamp_s if stamp_s > 0.0 else timestamp * 1e-9)
    finally:
        reader_context.__exit__(None, None, None)
    if not rows:
        raise RecordingError(f"{path}: topic {topic!r} has no messages")
    return Recording(
        data=resample_to_grid(np.asarray(times), np.asarray(rows), str(path)),
        label=label_from_name(path.name),
        group=group if group is not None else group_from_name(path.name),
        name=path.name,
    )


def _joint_state_row(message: object, path: Path) -> list[float]:
    names = list(message.name)  # type: ignore[attr-defined]
    index = {}
    for joint in RECORDED_JOINTS:
        candidates = GRIPPER_JOINT_ALIASES if joint == "gripper" else (joint,)
        found = next((names.index(name) for name in candidates if name in names), None)
        if found is None:
            raise RecordingError(f"{path}: JointState has no joint {joint!r} (joints: {names})")
        index[joint] = found
    row: list[float] = []
    for field in ("position", "velocity", "effort"):
        values = list(getattr(message, field))
        if len(values) != len(names):
            raise RecordingError(f"{path}: JointState {field} has {len(values)} values for {len(names)} joints")
        row.extend(float(values[index[joint]]) for joint in RECORDED_JOINTS)
    return row


def is_bag(path: Path) -> bool:
    """A ROS 1 ``.bag`` file or a ROS 2 bag folder (one with ``metadata.yaml``)."""
    return (path.is_file() and path.suffix == ".bag") or (path.is_dir() and (path / "metadata.yaml").exists())


def read_bag_selection(path: Path, *, topic: str, selection: tuple[str, ...] | None) -> Recording:
    """A bag's recording, cut to the selected channels (of the 24 joint channels a bag offers)."""
    recording = read_bag_recording(path, topic=topic)
    if selection is None:
        return recording
    picked = select_channels(selection, JOINT_CHANNELS, source=f"{path} (a ROS bag: the 24 joint channels)")
    columns = [JOINT_CHANNELS.index(name) for name in picked]
    return dataclasses.replace(recording, data=np.ascontiguousarray(recording.data[:, columns]), channels=picked)
