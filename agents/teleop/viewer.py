"""The MuJoCo viewer around a teleop session: trials one after another, the overlay, the keys.

The passive viewer (``mujoco.viewer.launch_passive``) renders in its own thread; the session
steps in this one, paced to the wall clock, and after each step the overlay and the arrow are
updated and the viewer synced. F8 switches the assist off and on, F10 ends the trial (kept as
partial) and starts the next; with the keyboard as the device every other key goes to it. A
trial that ends by itself (the task done, the time limit) is followed by the next after a
short pause; closing the window ends the session, the trial then open kept as partial.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

from agents.teleop.overlay import draw_feedback_arrow, overlay_texts
from agents.teleop.session import RealTimePacer, TeleopSession, TrialResult
from glovebox_env.devices.keyboard import ASSIST_TOGGLE_KEY, RESET_KEY, KeyboardDevice

#: The pause between one trial's end and the next trial's start [s].
BETWEEN_TRIALS_S = 1.5
SESSION_KEYS_HELP = "F8 assist on/off  F10 reset"


def key_router(session: TeleopSession) -> Callable[[int], None]:
    """The viewer's key callback: the session's keys, then the keyboard device's."""

    def on_key(keycode: int) -> None:
        if keycode == ASSIST_TOGGLE_KEY:
            session.toggle_assist()
        elif keycode == RESET_KEY:
            session.request_reset()
        elif isinstance(session.device, KeyboardDevice):
            session.device.on_key(keycode)

    return on_key


def grab_screen(path: Path) -> Path:
    """Save the X display's whole screen (the viewer's window on it) as a PNG."""
    from PIL import ImageGrab

    image = ImageGrab.grab(xdisplay=os.environ.get("DISPLAY"))
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(path)
    return path


def run_viewer(
    session: TeleopSession,
    *,
    trials: int | None = None,
    seconds: float | None = None,
    screenshot: Path | None = None,
    report: Callable[[TrialResult], None] = print,
) -> list[TrialResult]:
    """Run trials in the viewer until the window closes (or ``trials`` / ``seconds`` are done).

    ``screenshot``: after 1 s of the first trial, the screen is saved there and the session ends
    (the check that the overlay shows under a virtual display).
    """
    import mujoco.viewer

    results: list[TrialResult] = []
    pacer = RealTimePacer(session.dt_s)
    began = time.monotonic()
    before = set(threading.enumerate())
    with mujoco.viewer.launch_passive(
        session.core.physics.model,
        session.core.physics.data,
        key_callback=key_router(session),
        show_left_ui=False,
        show_right_ui=False,
    ) as viewer:
        shot_due = [screenshot is not None]
        with viewer.lock():
            _look_into_the_box(viewer.cam, session)

        def between() -> bool:
            state = session.display_state()
            viewer.set_texts(overlay_texts(state, keys=SESSION_KEYS_HELP))  # takes the viewer's lock itself
            with viewer.lock():
                draw_feedback_arrow(viewer.user_scn, state)
            viewer.sync()
            if shot_due[0] and state.time_s >= 1.0:
                time.sleep(0.3)  # let the render thread draw the synced frame
                assert screenshot is not None
                grab_screen(screenshot)
                shot_due[0] = False
                return False
            out_of_time = seconds is not None and time.monotonic() - began >= seconds
            return viewer.is_running() and not out_of_time

        while viewer.is_running():
            result = session.run_trial(pacer=pacer, between=between)
            results.append(result)
            report(result)
            if result.reason == "interrupted" or (trials is not None and len(results) >= trials):
                break
            time.sleep(BETWEEN_TRIALS_S)
    # The viewer renders on a daemon thread; GLFW is terminated at exit, which must not happen
    # while that thread still tears its window down.
    for thread in set(threading.enumerate()) - before:
        thread.join(timeout=5.0)
    return results


def _look_into_the_box(camera: object, session: TeleopSession) -> None:
    """Start on the front camera, through the panel as the operator sees the box ([ and ] or Esc change it)."""
    import mujoco

    model = session.core.physics.model
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED  # type: ignore[attr-defined]
    camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "front_camera")  # type: ignore[attr-defined]
