"""Which payload, if any, the gripper holds: both finger pads touching the same body.

A held body stays held while at least one pad still touches it, so a pad skipping over the
surface for an instant does not count as letting go.
"""

from __future__ import annotations

import mujoco

from glovebox_env.sim.contacts import PAYLOAD_BODIES, contact_geoms

FINGER_PADS: tuple[str, str] = ("left_finger_pad", "right_finger_pad")


class GraspDetector:
    """Looks up the pad and payload geoms once; :meth:`held_body` reads the contacts."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._left = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FINGER_PADS[0]))
        self._right = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FINGER_PADS[1]))
        # (geom1, geom2) of a contact -> (whether the left pad, payload) for pad-payload pairs.
        self._pad_touch: dict[tuple[int, int], tuple[bool, str]] = {}
        for name in PAYLOAD_BODIES:
            body = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))
            for geom in range(model.ngeom):
                if int(model.geom_bodyid[geom]) == body:
                    for pad in (self._left, self._right):
                        touch = (pad == self._left, name)
                        self._pad_touch[(pad, geom)] = touch
                        self._pad_touch[(geom, pad)] = touch
        self._held: str | None = None

    def reset(self) -> None:
        """Forget the held body (start of an episode)."""
        self._held = None

    @property
    def held(self) -> str | None:
        """The payload the last :meth:`held_body` found (the env calls it once a step)."""
        return self._held

    def held_body(self, data: mujoco.MjData, *, geoms: list[list[int]] | None = None) -> str | None:
        """The payload in the gripper, or None (as of the last forward pass; call once a step).

        ``geoms``: ``data``'s :func:`~glovebox_env.sim.contacts.contact_geoms`, if already read.
        """
        if geoms is None:
            geoms = contact_geoms(data)
        if not geoms:
            self._held = None
            return None
        touched_left: set[str] = set()
        touched_right: set[str] = set()
        pad_touch = self._pad_touch
        for geom1, geom2 in geoms:
            touch = pad_touch.get((geom1, geom2))
            if touch is not None:
                left, payload = touch
                (touched_left if left else touched_right).add(payload)
        both = touched_left & touched_right
        if both:
            self._held = min(both)
        elif self._held not in touched_left | touched_right:
            self._held = None
        return self._held
