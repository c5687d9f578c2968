"""On-screen state for the person at the viewer: text blocks and the feedback arrow.

Four text blocks in the viewer's corners (MuJoCo's overlay grid):

* top left, the recogniser: its three most probable tasks with their probabilities, and "not
  sure" while the top one is below the recogniser's confidence;
* top right, the assist: on or off, its blend weight, the task it works on (the belief
  assist: the probable tasks whose shared motion it drives);
* bottom left, the master: clutch, dead-man, the master's state and the indexing mode;
* bottom right, the rendered feedback force and torque [N, N m], and the session keys.

The feedback force is also drawn as an arrow from the TCP along the force (1 cm per newton by
default): for a device without force output, the arrow is how the person feels a contact.
"""

from __future__ import annotations

import mujoco
import numpy as np

from agents.teleop.session import DisplayState

#: Arrow length per newton of rendered force [m/N].
ARROW_M_PER_N = 0.01
#: Forces below this draw no arrow [N] (the resting handle's small tracking forces).
ARROW_MIN_FORCE_N = 0.3
#: The arrow's shaft width [m] and colour (RGBA).
ARROW_WIDTH_M = 0.008
ARROW_RGBA = np.array([1.0, 0.35, 0.1, 0.9], dtype=np.float32)

Text = tuple[int, int, str, str]


def overlay_texts(state: DisplayState, *, keys: str = "") -> list[Text]:
    """The four text blocks (font, grid position, left column, right column) for ``viewer.set_texts``."""
    font = int(mujoco.mjtFontScale.mjFONTSCALE_150)
    grid = mujoco.mjtGridPos
    order = np.argsort(state.probabilities)[::-1][:3]
    names = "\n".join(state.task_names[index] for index in order)
    values = "\n".join(f"{state.probabilities[index]:.2f}" for index in order)
    verdict = state.task_names[int(order[0])] if state.sure else "not sure"
    recogniser = (font, int(grid.mjGRID_TOPLEFT), f"recogniser\n{names}", f"{verdict}\n{values}")

    if state.assist == "none":
        assist_left, assist_right = "assist", "none"
    else:
        working = state.assist_task or ("shared: " + ", ".join(state.shared_tasks) if state.shared_tasks else "-")
        assist_left = "assist\nweight\ntask"
        assist_right = f"{state.assist} {'on' if state.assist_enabled else 'off'}\n{state.assist_weight:.2f}\n{working}"
    assist = (font, int(grid.mjGRID_TOPRIGHT), assist_left, assist_right)

    master = (
        font,
        int(grid.mjGRID_BOTTOMLEFT),
        f"trial {state.trial}: {state.task}\ntime\nclutch\ndead-man\nmaster\nindexing",
        f"{'done' if state.success else ''}\n{state.time_s:6.1f} s\n{'held' if state.clutch else 'off'}\n"
        f"{'on' if state.deadman else 'released'}\n{state.master_state}\n{state.indexing_mode}",
    )
    force_n = float(np.linalg.norm(state.feedback_wrench[:3]))
    torque_nm = float(np.linalg.norm(state.feedback_wrench[3:]))
    feedback = (
        font,
        int(grid.mjGRID_BOTTOMRIGHT),
        "feedback force\nfeedback torque" + (f"\n{keys}" if keys else ""),
        f"{force_n:5.1f} N\n{torque_nm:5.2f} N m" + ("\n" if keys else ""),
    )
    return [recogniser, assist, master, feedback]


def draw_feedback_arrow(scene: mujoco.MjvScene, state: DisplayState, *, m_per_n: float = ARROW_M_PER_N) -> bool:
    """Replace the scene's user geoms with the feedback arrow at the TCP; False where the force is too small."""
    scene.ngeom = 0
    force_n = np.asarray(state.feedback_wrench[:3], dtype=float)
    magnitude = float(np.linalg.norm(force_n))
    if magnitude < ARROW_MIN_FORCE_N or scene.maxgeom < 1:
        return False
    start = np.asarray(state.tcp_position_world_m, dtype=float)
    end = start + force_n * m_per_n
    geom = scene.geoms[0]
    mujoco.mjv_initGeom(
        geom,
        int(mujoco.mjtGeom.mjGEOM_ARROW),
        np.zeros(3),
        np.zeros(3),
        np.eye(3).ravel(),
        ARROW_RGBA,
    )
    mujoco.mjv_connector(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), ARROW_WIDTH_M, start, end)
    scene.ngeom = 1
    return True
