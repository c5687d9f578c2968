"""Safety contacts: the arm, gripper or a payload touching the glovebox's unsafe surfaces.

In a real glovebox a knock against a wall, the panel, a glove port or the posting port risks a
breach of containment, so these contacts are reported every env step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: Geom-name prefixes of the unsafe surfaces (walls, ceiling, front panel, glove ports and
#: gloves, posting-port flange and sleeve). Floor, tray and holder are work surfaces.
UNSAFE_SURFACE_PREFIXES: tuple[str, ...] = ("wall_", "ceiling", "panel", "glove_", "port_flange", "port_sleeve")
#: Bodies that carry payloads: the canister and the radiation probe.
PAYLOAD_BODIES: tuple[str, ...] = ("canister", "probe")
ROBOT_ROOT_BODY = "base_link"


@dataclass(frozen=True)
class ContactReport:
    """Unsafe contacts of one instant.

    Attributes:
        pairs: (moving geom, unsafe surface geom) names, one per contact point.
        max_normal_force_n: largest normal force among them [N] (0 when none).
    """

    pairs: tuple[tuple[str, str], ...]
    max_normal_force_n: float

    @property
    def count(self) -> int:
        """Number of unsafe contact points."""
        return len(self.pairs)


NO_UNSAFE_CONTACTS = ContactReport(pairs=(), max_normal_force_n=0.0)


def contact_geoms(data: mujoco.MjData) -> list[list[int]]:
    """The (geom1, geom2) ids of each contact in ``data``, as lists of ints (as of its last forward pass).

    The contact and grasp checks both need them every step; reading them once is most of a
    check's cost.
    """
    return data.contact.geom[: data.ncon].tolist() if data.ncon else []


class ContactMonitor:
    """Classifies the model's geoms once, then reports unsafe contacts cheaply."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        names = [model.geom(i).name for i in range(model.ngeom)]
        self.geom_names = names
        self.unsafe = np.array([name.startswith(UNSAFE_SURFACE_PREFIXES) for name in names])
        root = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_ROOT_BODY))
        payload = {int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b)) for b in PAYLOAD_BODIES}

        def in_robot(body: int) -> bool:
            while body > 0:
                if body == root:
                    return True
                body = int(model.body_parentid[body])
            return False

        bodies = model.geom_bodyid
        self.moving = np.array([in_robot(int(b)) or int(b) in payload for b in bodies])
        # (g1, g2) geom pairs whose contact is a safety contact, in either order. Most steps
        # have a few contacts and none unsafe: a set lookup per contact is the cheap test.
        unsafe_pair = np.outer(self.unsafe, self.moving) | np.outer(self.moving, self.unsafe)
        self._unsafe_pairs = {(int(g1), int(g2)) for g1, g2 in np.argwhere(unsafe_pair)}
        self._force = np.zeros(6)

    def report(self, data: mujoco.MjData, *, geoms: list[list[int]] | None = None) -> ContactReport:
        """Unsafe contacts in ``data`` (as of its last forward pass); ``geoms``: its :func:`contact_geoms`, if read."""
        if geoms is None:
            geoms = contact_geoms(data)
        if not geoms:
            return NO_UNSAFE_CONTACTS
        unsafe_pairs = self._unsafe_pairs
        flagged = [(index, g1, g2) for index, (g1, g2) in enumerate(geoms) if (g1, g2) in unsafe_pairs]
        if not flagged:
            return NO_UNSAFE_CONTACTS
        pairs = []
        max_force = 0.0
        for index, g1, g2 in flagged:
            mover, surface = (g2, g1) if self.unsafe[g1] else (g1, g2)
            pairs.append((self.geom_names[mover], self.geom_names[surface]))
            mujoco.mj_contactForce(self.model, data, index, self._force)
            max_force = max(max_force, abs(float(self._force[0])))
        return ContactReport(pairs=tuple(pairs), max_normal_force_n=max_force)
