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

from glovebox_env.haptics.master_params import IndexingMode, MasterParams
from glovebox_env.haptics.workspace import SlaveWorkspace, WorkspaceBounds, clamp_to_workspace
from glovebox_env.sim.compiled import jitable
from glovebox_env.sim.spatial import (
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


@jitable
def translation_offset(handle_position_m: Vec3, target_position_world_m: Vec3, motion_scale: float) -> Vec3:
    """The offset that maps ``handle_position_m`` onto ``target_position_world_m`` [m]."""
    hx, hy, hz = handle_position_m
    tx, ty, tz = target_position_world_m
    return (tx - motion_scale * hx, ty - motion_scale * hy, tz - motion_scale * hz)


@jitable
def rotation_offset(handle_quat: Quat, target_quat_world: Quat) -> Quat:
    """The offset that maps ``handle_quat`` onto ``target_quat_world``."""
    return quat_multiply(quat_conjugate(handle_quat), target_quat_world)


@jitable
def anchor_at(
    handle_position_m: Vec3,
    handle_quat: Quat,
    target_position_world_m: Vec3,
    target_quat_world: Quat,
    motion_scale: float,
    workspace: WorkspaceBounds,
) -> tuple[Vec3, Quat, Vec3, Quat]:
    """Offsets that map the handle pose onto the target (clamped to the workspace).

    Returns (offset position [m], offset rotation, the target position and orientation the
    handle now maps to).
    """
    target = clamp_to_workspace(target_position_world_m, workspace)
    offset_position = translation_offset(handle_position_m, target, motion_scale)
    offset_quat = rotation_offset(handle_quat, target_quat_world)
    return offset_position, offset_quat, target, quat_multiply(handle_quat, offset_quat)


@jitable
def map_handle_position(
    handle_position_m: Vec3, offset_position_world_m: Vec3, motion_scale: float, workspace: WorkspaceBounds
) -> tuple[Vec3, Vec3, bool]:
    """(clamped target [m], the excess the clamp cut off [m], whether it clamped)."""
    hx, hy, hz = handle_position_m
    ox, oy, oz = offset_position_world_m
    raw = (ox + motion_scale * hx, oy + motion_scale * hy, oz + motion_scale * hz)
    clamped = clamp_to_workspace(raw, workspace)
    if clamped == raw:
        return clamped, ZERO3, False
    return clamped, (raw[0] - clamped[0], raw[1] - clamped[1], raw[2] - clamped[2]), True


class MasterState(enum.Enum):
    """COUPLED: the slave follows; INDEXING: clutch held; RELEASED: dead-man let go."""

    COUPLED = "coupled"
    INDEXING = "indexing"
    RELEASED = "released"


class MasterDevice:
    """Maps the master handle to the slave's commanded TCP target.

    Positions are ``Vec3`` [m] and orientations ``Quat`` tuples (see :mod:`glovebox_env.sim.spatial`).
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
        self._offset_position, self._offset_quat, self.target_position_world_m, self.target_quat_world = anchor_at(
            self._handle_position_m,
            self._handle_quat,
            vec3(target_position_world_m),
            quat(target_quat_world),
            self.params.motion_scale,
            self.workspace.bounds,
        )
        self.workspace_excess_world_m = ZERO3
        self.workspace_clamped = False

    def _anchor_translation(self, target_position_world_m: Vec3) -> None:
        self._offset_position = translation_offset(
            self._handle_position_m, target_position_world_m, self.params.motion_scale
        )

    def _anchor_rotation(self, target_quat_world: Quat) -> None:
        self._offset_quat = rotation_offset(self._handle_quat, target_quat_world)

    @property
    def offsets(self) -> tuple[Vec3, Quat]:
        """The coupling's offsets: position [m] and rotation, world frame."""
        return self._offset_position, self._offset_quat

    @property
    def following(self) -> tuple[bool, bool]:
        """Whether the target follows the handle's translation, and its rotation, now."""
        return self._follow_translation, self._follow_rotation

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
            self.target_position_world_m, self.workspace_excess_world_m, self.workspace_clamped = map_handle_position(
                handle_position_m, self._offset_position, self.params.motion_scale, self.workspace.bounds
            )
        if self._follow_rotation:
            self.target_quat_world = quat_multiply(handle_quat, self._offset_quat)

    def set_pose(
        self,
        *,
        handle_position_m: Vec3,
        handle_quat: Quat,
        offset_position_world_m: Vec3,
        offset_quat_world: Quat,
        target_position_world_m: Vec3,
        target_quat_world: Quat,
        workspace_excess_world_m: Vec3,
        workspace_clamped: bool,
    ) -> None:
        """Take over the coupling's state as the compiled haptic loop left it."""
        self._handle_position_m = handle_position_m
        self._handle_quat = handle_quat
        self._offset_position = offset_position_world_m
        self._offset_quat = offset_quat_world
        self.target_position_world_m = target_position_world_m
        self.target_quat_world = target_quat_world
        self.workspace_excess_world_m = workspace_excess_world_m
        self.workspace_clamped = workspace_clamped
