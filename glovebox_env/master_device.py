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

from glovebox_env.master_params import IndexingMode, MasterParams
from glovebox_env.spatial import (
    IDENTITY_QUAT,
    ZERO3,
    Quat,
    Vec3,
    VectorLike,
    quat,
    quat_conjugate,
    quat_multiply,
    vec3,
)
from glovebox_env.workspace import SlaveWorkspace


class MasterState(enum.Enum):
    """COUPLED: the slave follows; INDEXING: clutch held; RELEASED: dead-man let go."""

    COUPLED = "coupled"
    INDEXING = "indexing"
    RELEASED = "released"


class MasterDevice:
    """Maps the master handle to the slave's commanded TCP target.

    Positions are ``Vec3`` [m] and orientations ``Quat`` tuples (see :mod:`glovebox_env.spatial`).
    """

    def __init__(self, *, params: MasterParams, workspace: SlaveWorkspace) -> None:
        self.params = params
        self.workspace = workspace
        self.state = MasterState.COUPLED
        self.clutch_count = 0
        self._offset_position: Vec3 = ZERO3
        self._offset_quat: Quat = IDENTITY_QUAT
        self.target_position_world_m: Vec3 = ZERO3
        self.target_quat_world: Quat = IDENTITY_QUAT
        #: Commanded target minus its clamped value [m]; ZERO3 while not clamped.
        self.workspace_excess_world_m: Vec3 = ZERO3
        self.workspace_clamped = False
        self._handle_position_m: Vec3 = ZERO3
        self._handle_quat: Quat = IDENTITY_QUAT
        self._follow_translation = True
        self._follow_rotation = True

    def reset(
        self,
        *,
        handle_position_m: VectorLike,
        handle_quat: VectorLike,
        target_position_world_m: VectorLike,
        target_quat_world: VectorLike,
    ) -> None:
        """Couple the handle pose to the given slave target; clears the clutch count."""
        self.state = MasterState.COUPLED
        self._follow_translation = True
        self._follow_rotation = True
        self.clutch_count = 0
        self._handle_position_m = vec3(handle_position_m)
        self._handle_quat = quat(handle_quat)
        self.reanchor(target_position_world_m=target_position_world_m, target_quat_world=target_quat_world)

    def reanchor(self, *, target_position_world_m: VectorLike, target_quat_world: VectorLike) -> None:
        """Recompute both offsets so the current handle pose maps onto the given target."""
        target = self.workspace.clamp(vec3(target_position_world_m))
        self._anchor_translation(target)
        self._anchor_rotation(quat(target_quat_world))
        self.target_position_world_m = target
        self.target_quat_world = quat_multiply(self._handle_quat, self._offset_quat)
        self.workspace_excess_world_m = ZERO3
        self.workspace_clamped = False

    def _anchor_translation(self, target_position_world_m: Vec3) -> None:
        scale = self.params.motion_scale
        hx, hy, hz = self._handle_position_m
        tx, ty, tz = target_position_world_m
        self._offset_position = (tx - scale * hx, ty - scale * hy, tz - scale * hz)

    def _anchor_rotation(self, target_quat_world: Quat) -> None:
        self._offset_quat = quat_multiply(quat_conjugate(self._handle_quat), target_quat_world)

    @property
    def indexing(self) -> bool:
        """Whether the clutch is held and re-indexing something."""
        return self.state is MasterState.INDEXING

    @property
    def feedback_inhibited(self) -> bool:
        """Whether the device renders no force now (dead-man released or inhibited indexing)."""
        if self.state is MasterState.RELEASED:
            return True
        return self.state is MasterState.INDEXING and self.params.inhibit_feedback_while_indexing

    def update(
        self,
        *,
        handle_position_m: VectorLike,
        handle_quat: VectorLike,
        clutch_pressed: bool,
        deadman_engaged: bool,
    ) -> None:
        """Read the buttons, then follow the handle: one haptic tick."""
        self.set_buttons(clutch_pressed=clutch_pressed, deadman_engaged=deadman_engaged)
        self.follow(handle_position_m=vec3(handle_position_m), handle_quat=quat(handle_quat))

    def set_buttons(
        self,
        *,
        clutch_pressed: bool,
        deadman_engaged: bool,
        hold_position_world_m: VectorLike | None = None,
        hold_quat_world: VectorLike | None = None,
    ) -> None:
        """Advance the state machine on the clutch and dead-man buttons.

        Entering INDEXING counts one clutch action and freezes the indexed components; entering
        RELEASED freezes both. They freeze at ``hold_position_world_m`` / ``hold_quat_world``
        when given (where the slave is commanded to be now, which may trail the master's
        target), so the slave stops where it is instead of catching up. Leaving INDEXING
        re-indexes the frozen components at the current handle pose; leaving RELEASED
        re-anchors both.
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
        freezes_translation = state is MasterState.RELEASED or (
            state is MasterState.INDEXING and mode.indexes_translation
        )
        freezes_rotation = state is MasterState.RELEASED or (state is MasterState.INDEXING and mode.indexes_rotation)
        if freezes_translation and hold_position_world_m is not None:
            self.target_position_world_m = vec3(hold_position_world_m)
        if freezes_rotation and hold_quat_world is not None:
            self.target_quat_world = quat(hold_quat_world)
        self.state = state
        coupled = state is MasterState.COUPLED
        indexing = state is MasterState.INDEXING
        self._follow_translation = coupled or (indexing and not mode.indexes_translation)
        self._follow_rotation = coupled or (indexing and not mode.indexes_rotation)
        if not self._follow_translation:
            self.workspace_excess_world_m = ZERO3
            self.workspace_clamped = False

    def follow(self, *, handle_position_m: Vec3, handle_quat: Quat) -> None:
        """Map the handle pose onto the commanded target's non-frozen components."""
        self._handle_position_m = handle_position_m
        self._handle_quat = handle_quat
        if self._follow_translation:
            scale = self.params.motion_scale
            hx, hy, hz = handle_position_m
            ox, oy, oz = self._offset_position
            raw = (ox + scale * hx, oy + scale * hy, oz + scale * hz)
            clamped = self.workspace.clamp(raw)
            self.target_position_world_m = clamped
            if clamped == raw:
                self.workspace_clamped = False
                self.workspace_excess_world_m = ZERO3
            else:
                self.workspace_clamped = True
                self.workspace_excess_world_m = (raw[0] - clamped[0], raw[1] - clamped[1], raw[2] - clamped[2])
        if self._follow_rotation:
            self.target_quat_world = quat_multiply(handle_quat, self._offset_quat)
