"""The haptic master as an explicit state machine: coupling, clutch/indexing and dead-man.

Position-position coupling in world-aligned axes (the master frame's axes are the world's:
+x right, +y into the box, +z up, as the operator faces the glovebox):

    target_position_world = offset_position + motion_scale * handle_position_master
    target_quat_world     = handle_quat_master * offset_quat      (rotation 1:1, world frame)

While the clutch is held the indexed components of the target are frozen and the handle moves
freely; on release the offsets are recomputed so the slave resumes from where it was. The
commanded position is clamped to the :class:`SlaveWorkspace`, so repeated re-indexing cannot
ratchet it out of reach; the clamped-off excess is reported for the force renderer, which makes
the operator feel the clamp. The device holds no env handle and starts no threads.
"""

from __future__ import annotations

import enum

import numpy as np

from glovebox_env.master_params import IndexingMode, MasterParams
from glovebox_env.spatial import FloatArray, quat_conjugate, quat_multiply
from glovebox_env.workspace import SlaveWorkspace

_NO_EXCESS = np.zeros(3)
_NO_EXCESS.flags.writeable = False


class MasterState(enum.Enum):
    """COUPLED: the slave follows; INDEXING: clutch held; RELEASED: dead-man let go."""

    COUPLED = "coupled"
    INDEXING = "indexing"
    RELEASED = "released"


class MasterDevice:
    """Maps the master handle to the slave's commanded TCP target."""

    def __init__(self, *, params: MasterParams, workspace: SlaveWorkspace) -> None:
        self.params = params
        self.workspace = workspace
        self.state = MasterState.COUPLED
        self.clutch_count = 0
        self._offset_position = np.zeros(3)
        self._offset_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.target_position_world_m = np.zeros(3)
        self.target_quat_world = np.array([1.0, 0.0, 0.0, 0.0])
        self.workspace_excess_world_m = _NO_EXCESS
        self.workspace_clamped = False
        self._handle_position_m = np.zeros(3)
        self._handle_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._follow_translation = True
        self._follow_rotation = True
        self._mapped_handle_quat: FloatArray | None = None
        self._offset_changed = True

    def reset(
        self,
        *,
        handle_position_m: FloatArray,
        handle_quat: FloatArray,
        target_position_world_m: FloatArray,
        target_quat_world: FloatArray,
    ) -> None:
        """Couple the handle pose to the given slave target; clears the clutch count."""
        self.state = MasterState.COUPLED
        self._follow_translation = True
        self._follow_rotation = True
        self.clutch_count = 0
        self._handle_position_m = np.array(handle_position_m, dtype=float)
        self._handle_quat = np.array(handle_quat, dtype=float)
        self.reanchor(target_position_world_m=target_position_world_m, target_quat_world=target_quat_world)

    def reanchor(self, *, target_position_world_m: FloatArray, target_quat_world: FloatArray) -> None:
        """Recompute both offsets so the current handle pose maps onto the given target."""
        self._anchor_translation(self.workspace.clamp(np.asarray(target_position_world_m, float)))
        self._anchor_rotation(np.asarray(target_quat_world, float))
        self.target_position_world_m = self._offset_position + self.params.motion_scale * self._handle_position_m
        self.target_quat_world = quat_multiply(self._handle_quat, self._offset_quat)
        self.workspace_excess_world_m = _NO_EXCESS
        self.workspace_clamped = False

    def _anchor_translation(self, target_position_world_m: FloatArray) -> None:
        self._offset_position = target_position_world_m - self.params.motion_scale * self._handle_position_m

    def _anchor_rotation(self, target_quat_world: FloatArray) -> None:
        self._offset_quat = quat_multiply(quat_conjugate(self._handle_quat), target_quat_world)
        self._offset_changed = True

    @property
    def indexing(self) -> bool:
        """Whether the clutch is held and re-indexing something."""
        return self.state is MasterState.INDEXING

    @property
    def feedback_inhibited(self) -> bool:
        """Whether the device renders no force now (dead-man released or inhibited indexing)."""
        if self.state is MasterState.RELEASED:
            return True
        return self.indexing and self.params.inhibit_feedback_while_indexing

    def update(
        self,
        *,
        handle_position_m: FloatArray,
        handle_quat: FloatArray,
        clutch_pressed: bool,
        deadman_engaged: bool,
    ) -> None:
        """Read the buttons, then follow the handle: one haptic tick."""
        self.set_buttons(clutch_pressed=clutch_pressed, deadman_engaged=deadman_engaged)
        self.follow(handle_position_m=handle_position_m, handle_quat=handle_quat)

    def set_buttons(self, *, clutch_pressed: bool, deadman_engaged: bool) -> None:
        """Advance the state machine on the clutch and dead-man buttons.

        Entering INDEXING counts one clutch action; leaving it re-indexes the frozen components
        at the current handle pose; leaving RELEASED re-anchors both.
        """
        mode = self.params.indexing_mode
        if not self.params.deadman_enabled:
            deadman_engaged = True
        previous = self.state
        if not deadman_engaged:
            state = MasterState.RELEASED
        elif clutch_pressed and mode is not IndexingMode.NONE:
            state = MasterState.INDEXING
        else:
            state = MasterState.COUPLED
        if state is previous:
            return
        if previous is MasterState.RELEASED:
            # Hand back on the handle: resume from the frozen target, no jump.
            self._anchor_translation(self.target_position_world_m)
            self._anchor_rotation(self.target_quat_world)
        elif previous is MasterState.INDEXING:
            if mode.indexes_translation:
                self._anchor_translation(self.target_position_world_m)
            if mode.indexes_rotation:
                self._anchor_rotation(self.target_quat_world)
        if state is MasterState.INDEXING:
            self.clutch_count += 1
        self.state = state
        coupled = state is MasterState.COUPLED
        indexing = state is MasterState.INDEXING
        self._follow_translation = coupled or (indexing and not mode.indexes_translation)
        self._follow_rotation = coupled or (indexing and not mode.indexes_rotation)
        if not self._follow_translation:
            self.workspace_excess_world_m = _NO_EXCESS
            self.workspace_clamped = False

    def follow(self, *, handle_position_m: FloatArray, handle_quat: FloatArray) -> None:
        """Map the handle pose onto the commanded target's non-frozen components."""
        self._handle_position_m = handle_position_m
        self._handle_quat = handle_quat
        if self._follow_translation:
            raw = self._offset_position + self.params.motion_scale * handle_position_m
            clamped = self.workspace.clamp(raw)
            self.workspace_clamped = clamped is not raw
            self.workspace_excess_world_m = raw - clamped if self.workspace_clamped else _NO_EXCESS
            self.target_position_world_m = clamped
        if self._follow_rotation and (handle_quat is not self._mapped_handle_quat or self._offset_changed):
            # The handle hands over the same array while it does not turn: nothing to redo.
            self.target_quat_world = quat_multiply(handle_quat, self._offset_quat)
            self._mapped_handle_quat = handle_quat
            self._offset_changed = False
