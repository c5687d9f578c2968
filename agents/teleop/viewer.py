"""The MuJoCo viewer around a teleop session: trials one after another, the overlay, the keys.

The passive viewer (``mujoco.viewer.launch_passive``) renders in its own thread, a copy of the
simulation's data that a display thread of this module refreshes at :data:`DISPLAY_RATE_HZ`
with the overlay and the feedback arrow; the session steps in the calling thread, paced to the
wall clock, and never waits on the renderer. F8 switches the assist off and on, F10 ends the
trial (kept as partial) and starts the next; with the keyboard as the device every other key
goes to it. A trial that ends by itself (the task done, the time limit) is followed by the next
after a short pause; closing the window ends the session, the trial then open kept as partial.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents.teleop.overlay import draw_feedback_arrow, overlay_texts
from agents.teleop.session import DisplayState, RealTimePacer, TeleopSession, TrialResult
from glovebox_env.devices.keyboard import ASSIST_TOGGLE_KEY, RESET_KEY, KeyboardDevice
from glovebox_env.devices.protocol import DeviceUnavailableError

#: The pause between one trial's end and the next trial's start [s].
BETWEEN_TRIALS_S = 1.5
#: How often the overlay is updated and the viewer synced [Hz]: a screen's rate, not the
#: loop's 100 Hz (each sync waits for the render thread's lock, and a software renderer is slow).
DISPLAY_RATE_HZ = 30.0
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

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DeviceUnavailableError(
            "the viewer needs a display (DISPLAY is not set): run where one is, or use --headless with a "
            "UDP, SpaceMouse, gamepad or replayed device"
        )
    results: list[TrialResult] = []
    pacer = RealTimePacer(session.dt_s)
    before = set(threading.enumerate())
    # The viewer shows a copy of the simulation's data, refreshed by the display thread, so that
    # the render thread never reads the data while a step writes it.
    display_data = mujoco.MjData(session.core.physics.model)
    mujoco.mj_copyData(display_data, session.core.physics.model, session.core.physics.data)
    try:
        handle = mujoco.viewer.launch_passive(
            session.core.physics.model,
            display_data,
            key_callback=key_router(session),
            show_left_ui=False,
            show_right_ui=False,
        )
    except mujoco.FatalError as error:  # no OpenGL context on this display
        raise DeviceUnavailableError(f"the MuJoCo viewer cannot open a window here: {error}") from None
    try:
        with handle as viewer:
            began = time.monotonic()  # the session's time counts from the window's opening
            with viewer.lock():
                _look_into_the_box(viewer.cam, session)
            display = _Display(viewer, session, display_data, screenshot=screenshot)
            display.start()
            next_frame = [0.0]

            def between() -> bool:
                now = time.monotonic()
                if now >= next_frame[0]:
                    next_frame[0] = now + 1.0 / DISPLAY_RATE_HZ
                    display.offer()
                out_of_time = seconds is not None and now - began >= seconds
                return viewer.is_running() and not out_of_time and not display.done.is_set()

            try:
                while viewer.is_running():
                    result = session.run_trial(pacer=pacer, between=between)
                    results.append(result)
                    report(result)
                    display.raise_failure()
                    if result.reason == "interrupted" or (trials is not None and len(results) >= trials):
                        break
                    time.sleep(BETWEEN_TRIALS_S)
            finally:
                display.stop()
    finally:
        _join_the_viewer(before)
    return results


def _join_the_viewer(before: set[threading.Thread]) -> None:
    """Wait for the viewer's threads to end (it has been closed).

    The viewer renders on a daemon thread, and GLFW is terminated at exit, which must not
    happen while that thread still tears its window down.
    """
    for thread in set(threading.enumerate()) - before:
        thread.join(timeout=5.0)


class _Display:
    """Feeds the viewer from its own thread: the paced loop never waits on the renderer.

    Each sync and overlay update waits for the viewer's render thread to finish its frame (tens
    of milliseconds with a software renderer). The loop only offers a frame (a copy of the data
    and the display state, skipped while the last one is still being shown); this thread hands
    it to the viewer.
    """

    def __init__(self, viewer: Any, session: TeleopSession, data: Any, *, screenshot: Path | None) -> None:
        self.viewer = viewer
        self.session = session
        self.data = data
        self.screenshot = screenshot
        #: Set once the screenshot is saved, or the display failed (:meth:`raise_failure`).
        self.done = threading.Event()
        self._failure: BaseException | None = None
        self._lock = threading.Lock()
        self._fresh = threading.Event()
        self._stopping = threading.Event()
        self._state: DisplayState | None = None
        self._thread = threading.Thread(target=self._run, name="teleop display", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def offer(self) -> None:
        """The loop's side: copy the current frame, unless the last one is still being shown."""
        import mujoco

        if not self._lock.acquire(blocking=False):
            return
        try:
            physics = self.session.core.physics
            mujoco.mj_copyData(self.data, physics.model, physics.data)
            self._state = self.session.display_state()
        finally:
            self._lock.release()
        self._fresh.set()

    def stop(self) -> None:
        self._stopping.set()
        self._fresh.set()
        self._thread.join(timeout=5.0)

    def raise_failure(self) -> None:
        """Raise what ended the display thread, as one line."""
        if self._failure is not None:
            raise DeviceUnavailableError(f"the viewer's display failed: {self._failure}") from None

    def _run(self) -> None:
        try:
            self._show()
        except Exception as error:  # the loop ends the trial and reports it; no frozen window
            self._failure = error
            self.done.set()

    def _show(self) -> None:
        viewer = self.viewer
        while not self._stopping.is_set():
            self._fresh.wait()
            self._fresh.clear()
            with self._lock:
                state = self._state
                if state is None or self._stopping.is_set():
                    continue
                viewer.set_texts(overlay_texts(state, keys=SESSION_KEYS_HELP))  # takes the viewer's lock itself
                with viewer.lock():
                    draw_feedback_arrow(viewer.user_scn, state)
                viewer.sync()
            if self.screenshot is not None and not self.done.is_set() and state.time_s >= 1.0:
                time.sleep(0.5)  # let the render thread draw the synced frame
                grab_screen(self.screenshot)
                self.done.set()


def _look_into_the_box(camera: object, session: TeleopSession) -> None:
    """Start on the front camera, through the panel as the operator sees the box ([ and ] or Esc change it)."""
    import mujoco

    model = session.core.physics.model
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED  # type: ignore[attr-defined]
    camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "front_camera")  # type: ignore[attr-defined]
