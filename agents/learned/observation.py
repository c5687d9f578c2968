"""The observation of ``GloveboxAssist-v0``: one flat float32 vector.

Laid out for the shipped intent model's K = 7 classes (a model with other classes shifts the
slices after the probabilities by K - 7):

| slice | size | content |
|---|---|---|
| 0-23 | 24 | the arm's joint signals (positions, velocities, efforts of 8 joints; Glovebox-v0's ``joint_state``) |
| 24-30 | 7 | TCP pose, world frame (m, quaternion w x y z) |
| 31-33 | 3 | commanded target minus TCP [m] |
| 34-40 | 7 | handle pose in the master workspace (m, quaternion) |
| 41-49 | 9 | the operator's input of the last control step (Glovebox-v0's action) |
| 50-56 | 7 | the online recogniser's class probabilities |
| 57 | 1 | the assist's blend weight |
| 58-59 | 2 | held: canister, probe (0 / 1) |
| 60-62 | 3 | the task's current goal point minus TCP [m] (what the scene shows: the object, the place mark, the next survey cell) |
| 63 | 1 | survey coverage, 0 to 1 (0 outside surveys) |
| 64 | 1 | elapsed episode time / 60 s |
| 65-67 | 3 | residual mode: the completer's target minus TCP [m] (zeros when idle and in direct mode) |
| 68 | 1 | residual mode: the arbiter's weight |
| 69 | 1 | residual mode: the completer has a plan running (0 / 1) |
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Entries besides the K class probabilities.
FIXED_SIZE = 63
PROBABILITY_START = 50
#: The elapsed-time entry's unit [s] (fixed, so the entry means the same whatever the limit).
ELAPSED_UNIT_S = 60.0


def observation_size(num_classes: int) -> int:
    """Length of the observation with a K-class recogniser."""
    return FIXED_SIZE + num_classes


def assist_observation(
    *,
    glovebox_observation: dict[str, np.ndarray],
    operator_action: NDArray[np.floating],
    probabilities: NDArray[np.floating],
    assist_weight: float,
    held: str | None,
    goal_minus_tcp_m: NDArray[np.floating],
    coverage: float,
    elapsed_s: float,
    completer_target_minus_tcp_m: NDArray[np.floating],
    rule_weight: float,
    completer_active: bool,
) -> NDArray[np.float32]:
    """Assemble the observation (see the module docstring), (63 + K,) float32."""
    ee_pose = glovebox_observation["ee_pose"]
    target = glovebox_observation["ee_target_pose"]
    vector = np.concatenate(
        (
            glovebox_observation["joint_state"],
            ee_pose,
            target[:3] - ee_pose[:3],
            glovebox_observation["master_pose"],
            operator_action,
            probabilities,
            (assist_weight, float(held == "canister"), float(held == "probe")),
            goal_minus_tcp_m,
            (coverage, elapsed_s / ELAPSED_UNIT_S),
            completer_target_minus_tcp_m,
            (rule_weight, float(completer_active)),
        )
    ).astype(np.float32)
    expected = observation_size(len(probabilities))
    if vector.shape != (expected,):
        raise ValueError(f"assist observation has shape {vector.shape}, expected ({expected},)")
    return vector
