"""The deflection devices (keyboard, SpaceMouse, gamepad) and the registry, driven by fake events."""

import os
import runpy
import sys
import types
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from glovebox_env.devices.gamepad import GamepadDevice, GamepadLayout, GamepadState
from glovebox_env.devices.keyboard import (
    ASSIST_TOGGLE_KEY,
    KEY_HELP,
    RESET_KEY,
    KeyboardDevice,
)
from glovebox_env.devices.protocol import DeviceUnavailableError, MasterSample, sample_action
from glovebox_env.devices.registry import DEVICES, open_device
from glovebox_env.devices.spacemouse import SpaceMouseDevice, SpaceMouseMapping
from glovebox_env.devices.stream import StreamDevice, write_stream
from glovebox_env.errors import ConfigurationError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
IDENTITY_POSE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def _action(sample: MasterSample) -> np.ndarray:
    return sample_action(
        sample, master_pose=IDENTITY_POSE, max_handle_speed_m_s=0.5, max_handle_rate_rad_s=1.5, dt_s=0.01
    )


def _unit(entry: int, value: float) -> np.ndarray:
    motion = np.zeros(6)
    motion[entry] = value
    return motion


class FakeClock:
    def __init__(self, now: float = 100.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


# --- keyboard ---------------------------------------------------------------------------------


def test_the_keyboard_starts_at_rest_with_the_hand_on_the_handle():
    sample = KeyboardDevice(clock=FakeClock()).poll(0.0)
    np.testing.assert_array_equal(sample.motion, np.zeros(6))
    assert (sample.clutch, sample.gripper_closure, sample.deadman) == (False, 0.0, True)


@pytest.mark.parametrize(
    ("key", "entry", "value"),
    [
        ("W", 1, 0.6),
        ("S", 1, -0.6),
        ("A", 0, -0.6),
        ("D", 0, 0.6),
        ("R", 2, 0.6),
        ("F", 2, -0.6),
        ("Q", 5, 0.6),
        ("E", 5, -0.6),
    ],
)
def test_each_movement_key_nudges_one_motion_entry(key, entry, value):
    keyboard = KeyboardDevice(clock=FakeClock())
    keyboard.on_key(ord(key))
    np.testing.assert_array_equal(keyboard.poll(0.0).motion, _unit(entry, value))


def test_a_nudge_lasts_its_time_on_the_injected_clock_then_wears_off():
    clock = FakeClock(0.0)
    keyboard = KeyboardDevice(clock=clock)
    keyboard.on_key(ord("W"))
    clock.now = 0.15
    assert keyboard.poll(0.0).motion[1] == 0.6  # the nudge's last instant still moves
    clock.now = 0.1501
    np.testing.assert_array_equal(keyboard.poll(0.0).motion, np.zeros(6))


def test_pressing_again_extends_the_nudge_and_each_entry_wears_off_on_its_own():
    clock = FakeClock(0.0)
    keyboard = KeyboardDevice(clock=clock)
    keyboard.on_key(ord("W"))
    clock.now = 0.1
    keyboard.on_key(ord("W"))
    keyboard.on_key(ord("D"))
    clock.now = 0.2  # past the first press's nudge, within the second's
    np.testing.assert_array_equal(keyboard.poll(0.0).motion, [0.6, 0.6, 0.0, 0.0, 0.0, 0.0])
    keyboard.on_key(ord("S"))  # the opposite key takes the entry over
    clock.now = 0.26
    np.testing.assert_array_equal(keyboard.poll(0.0).motion, [0.0, -0.6, 0.0, 0.0, 0.0, 0.0])


def test_space_g_and_x_toggle_the_clutch_gripper_and_dead_man():
    keyboard = KeyboardDevice(clock=FakeClock())
    for key in (" ", "G", "X"):
        keyboard.on_key(ord(key))
    sample = keyboard.poll(0.0)
    assert (sample.clutch, sample.gripper_closure, sample.deadman) == (True, 1.0, False)
    np.testing.assert_array_equal(_action(sample)[6:], [1.0, 1.0, -1.0])
    for key in (" ", "G", "X"):
        keyboard.on_key(ord(key))
    sample = keyboard.poll(0.0)
    assert (sample.clutch, sample.gripper_closure, sample.deadman) == (False, 0.0, True)
    np.testing.assert_array_equal(_action(sample)[6:], [-1.0, -1.0, 1.0])


def test_a_keyboard_nudge_becomes_the_documented_action_entries():
    keyboard = KeyboardDevice(clock=FakeClock())
    keyboard.on_key(ord("Q"))
    np.testing.assert_array_equal(_action(keyboard.poll(0.0)), [0, 0, 0, 0, 0, 0.6, -1.0, -1.0, 1.0])


def test_the_session_keys_and_unknown_keys_leave_the_device_alone():
    keyboard = KeyboardDevice(clock=FakeClock())
    for keycode in (ASSIST_TOGGLE_KEY, RESET_KEY, ord("Z"), 265):
        keyboard.on_key(keycode)
    sample = keyboard.poll(0.0)
    np.testing.assert_array_equal(sample.motion, np.zeros(6))
    assert (sample.clutch, sample.gripper_closure, sample.deadman) == (False, 0.0, True)


def test_the_session_keys_are_two_keys_the_viewer_and_the_device_leave_free():
    viewer_keys = {*range(290, 297), 256, 257, 258, 259, 262, 263, 266, ord("["), ord("]"), *map(ord, "012345")}
    device_keys = {ord(letter) for letter in "WSADRFQEGX"} | {ord(" ")}
    assert ASSIST_TOGGLE_KEY != RESET_KEY
    assert not {ASSIST_TOGGLE_KEY, RESET_KEY} & (viewer_keys | device_keys)


def test_the_key_help_names_exactly_the_keys_the_device_reads():
    named = {name for label, _ in KEY_HELP for name in label.split(" / ")}
    assert named == set("WSADRFQEGX") | {"space"}
    keyboard = KeyboardDevice(clock=FakeClock())
    for name in named:  # each one does something
        before = keyboard.poll(0.0)
        keyboard.on_key(32 if name == "space" else ord(name))
        after = keyboard.poll(0.0)
        assert not np.array_equal(_action(before), _action(after)), name
        keyboard = KeyboardDevice(clock=FakeClock())


def test_a_keyboard_refuses_a_nudge_of_no_time():
    with pytest.raises(ConfigurationError, match="positive time"):
        KeyboardDevice(nudge_s=0.0)


# --- SpaceMouse -------------------------------------------------------------------------------


def _puck(buttons=(0, 0), **axes):
    values = dict.fromkeys(("x", "y", "z", "roll", "pitch", "yaw"), 0.0) | axes
    return SimpleNamespace(buttons=list(buttons), **values)


class FakeMouse:
    """Replays puck states, one per read; the last one stays once they run out."""

    def __init__(self, *states):
        self.states = list(states)
        self.closed = False

    def read(self):
        if isinstance(self.states[0], Exception):
            raise self.states[0]
        return self.states.pop(0) if len(self.states) > 1 else self.states[0]

    def close(self):
        self.closed = True


@pytest.mark.parametrize(("axis", "entry"), [("x", 0), ("y", 1), ("z", 2), ("roll", 3), ("pitch", 4), ("yaw", 5)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_each_puck_axis_drives_its_motion_entry_with_its_sign(axis, entry, sign):
    motion = SpaceMouseMapping().motion(_puck(**{axis: sign}))
    np.testing.assert_array_equal(motion, _unit(entry, sign))


def test_the_puck_dead_band_cuts_out_small_deflections_and_rises_from_its_edge():
    mapping = SpaceMouseMapping()  # 0.1 by default
    motion = mapping.motion(_puck(x=0.09, y=-0.1, z=0.55, roll=-0.55, pitch=1.3, yaw=-2.0))
    np.testing.assert_allclose(motion, [0.0, 0.0, 0.5, -0.5, 1.0, -1.0], atol=1e-12)


def test_the_puck_gains_scale_translation_and_rotation_apart():
    mapping = SpaceMouseMapping(dead_band=0.0, translation_gain=0.5, rotation_gain=0.25)
    np.testing.assert_allclose(mapping.motion(_puck(x=1.0, yaw=-1.0)), [0.5, 0, 0, 0, 0, -0.25])


def test_the_left_button_is_a_held_clutch_and_the_dead_man_is_always_engaged():
    mapping = SpaceMouseMapping()
    held = mapping.sample(_puck(buttons=(1, 0)), gripper_closed=False)
    released = mapping.sample(_puck(buttons=(0, 0), x=1.0), gripper_closed=False)
    assert (held.clutch, held.deadman) == (True, True)
    assert (released.clutch, released.deadman) == (False, True)
    one_button = mapping.sample(_puck(buttons=(1,)), gripper_closed=True)  # a device without a right button
    assert one_button.clutch and one_button.gripper_closure == 1.0


def test_the_right_button_toggles_the_gripper_on_each_press_edge_only():
    up, down = _puck(buttons=(0, 0)), _puck(buttons=(0, 1))
    device = SpaceMouseDevice(FakeMouse(up, down, down, down, up, down, up))
    closures = [device.poll(0.0).gripper_closure for _ in range(7)]
    assert closures == [0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0]


def test_a_right_button_held_when_the_puck_opens_does_not_toggle_the_gripper():
    up, down = _puck(buttons=(0, 0)), _puck(buttons=(0, 1))
    device = SpaceMouseDevice(FakeMouse(down, down, up, down))
    assert [device.poll(0.0).gripper_closure for _ in range(4)] == [0.0, 0.0, 0.0, 1.0]


def test_a_poll_reads_every_queued_report_and_maps_the_newest():
    reports = [_puck(x=1.0), _puck(y=1.0), _puck(buttons=(1, 0), z=1.0)]
    for stamp, report in enumerate(reports):
        report.t = float(stamp)
    device = SpaceMouseDevice(FakeMouse(*reports))
    sample = device.poll(0.0)
    np.testing.assert_array_equal(sample.motion, _unit(2, 1.0))
    assert sample.clutch
    np.testing.assert_array_equal(_action(sample), [0, 0, 1.0, 0, 0, 0, 1.0, -1.0, 1.0])


def test_an_unplugged_puck_holds_the_arm_still_with_the_dead_man_open():
    device = SpaceMouseDevice(FakeMouse(OSError("read error")))
    sample = device.poll(0.0)
    np.testing.assert_array_equal(sample.motion, np.zeros(6))
    assert not sample.deadman and not device.connected
    device.close()
    assert device.mouse.closed


def test_spacemouse_samples_give_the_documented_action_entries():
    up, pressed = _puck(x=0.55, yaw=1.0), _puck(buttons=(0, 1), x=0.55, yaw=1.0)
    device = SpaceMouseDevice(FakeMouse(up, pressed))
    np.testing.assert_allclose(_action(device.poll(0.0)), [0.5, 0, 0, 0, 0, 1.0, -1.0, -1.0, 1.0])
    np.testing.assert_allclose(_action(device.poll(0.0)), [0.5, 0, 0, 0, 0, 1.0, -1.0, 1.0, 1.0])


@pytest.mark.parametrize("options", [{"dead_band": 1.0}, {"dead_band": -0.1}, {"translation_gain": 0.0}])
def test_a_spacemouse_mapping_refuses_a_bad_dead_band_or_gain(options):
    with pytest.raises(ConfigurationError):
        SpaceMouseMapping(**options)


# --- gamepad ----------------------------------------------------------------------------------

# An Xbox-style pad at rest: sticks centred, triggers out (-1); RB (button 5) held, the dead-man.
REST_AXES = (0.0, 0.0, -1.0, 0.0, 0.0, -1.0)


def _pad(axes=None, held=(5,)):
    values = list(REST_AXES)
    for axis, value in (axes or {}).items():
        values[axis] = value
    return GamepadState(axes=tuple(values), buttons=tuple(index in held for index in range(11)))


class FakeJoystick:
    def __init__(self, *states):
        self.states = list(states)
        self.current = self.states[0]
        self.closed = False

    def advance(self):
        self.current = self.states.pop(0) if self.states else self.current
        return True

    def get_numaxes(self):
        return len(self.current.axes)

    def get_axis(self, axis):
        return self.current.axes[axis]

    def get_numbuttons(self):
        return len(self.current.buttons)

    def get_button(self, index):
        return self.current.buttons[index]

    def quit(self):
        self.closed = True


@pytest.mark.parametrize(
    ("axis", "value", "entry", "expected"),
    [
        (0, 1.0, 0, 1.0),
        (0, -1.0, 0, -1.0),
        (1, -1.0, 1, 1.0),
        (1, 1.0, 1, -1.0),
        (4, -1.0, 2, 1.0),
        (4, 1.0, 2, -1.0),
        (3, 1.0, 5, -1.0),
        (3, -1.0, 5, 1.0),
    ],
)
def test_each_stick_axis_drives_its_motion_entry_with_its_sign(axis, value, entry, expected):
    np.testing.assert_array_equal(GamepadLayout().motion(_pad({axis: value})), _unit(entry, expected))


def test_the_pad_at_rest_and_its_triggers_give_no_motion():
    layout = GamepadLayout()
    np.testing.assert_array_equal(layout.motion(_pad()), np.zeros(6))
    np.testing.assert_array_equal(layout.motion(_pad({2: 1.0, 5: 1.0})), np.zeros(6))


def test_the_stick_dead_band_cuts_out_drift_and_rises_from_its_edge():
    layout = GamepadLayout()  # 0.2 by default
    np.testing.assert_allclose(layout.motion(_pad({0: 0.19, 1: -0.6, 3: 0.6})), [0, 0.5, 0, 0, 0, -0.5], atol=1e-12)


def test_the_bumpers_are_a_held_clutch_and_a_held_dead_man():
    layout = GamepadLayout()
    assert (layout.sample(_pad(held=(4, 5)), gripper_closed=False).clutch) is True
    assert (layout.sample(_pad(held=(5,)), gripper_closed=False).clutch) is False
    assert layout.sample(_pad(held=(5,)), gripper_closed=False).deadman is True
    assert layout.sample(_pad(held=()), gripper_closed=False).deadman is False
    always = GamepadLayout(deadman_button=None)
    assert always.sample(_pad(held=()), gripper_closed=False).deadman is True


def test_a_layout_with_other_numbering_reads_those_axes():
    # A PlayStation 4 pad under pygame 2: the right stick is axes 2 (x) and 3 (y).
    layout = GamepadLayout(motion_axes=((0, 1.0), (1, -1.0), (3, -1.0), None, None, (2, -1.0)))
    at_rest_but_right_stick_up = GamepadState(axes=(0.0, 0.0, 0.0, -1.0, -1.0, -1.0), buttons=())  # triggers 4, 5
    np.testing.assert_array_equal(layout.motion(at_rest_but_right_stick_up), _unit(2, 1.0))


def test_a_pad_with_fewer_axes_or_buttons_reads_them_as_at_rest():
    sample = GamepadLayout().sample(GamepadState(axes=(1.0, 0.0), buttons=(False,)), gripper_closed=False)
    np.testing.assert_array_equal(sample.motion, _unit(0, 1.0))
    assert not sample.clutch and not sample.deadman


def test_the_a_button_toggles_the_gripper_on_each_press_edge_only():
    up, down = _pad(held=(5,)), _pad(held=(5, 0))
    joystick = FakeJoystick(up, down, down, up, down)
    device = GamepadDevice(joystick, pump=joystick.advance)
    assert [device.poll(0.0).gripper_closure for _ in range(5)] == [0.0, 1.0, 1.0, 1.0, 0.0]


def test_gamepad_samples_give_the_documented_action_entries():
    joystick = FakeJoystick(_pad({0: 0.6, 4: -1.0}, held=(4, 5)), _pad({0: 0.6, 4: -1.0}, held=(4, 5, 0)))
    device = GamepadDevice(joystick, pump=joystick.advance)
    np.testing.assert_allclose(_action(device.poll(0.0)), [0.5, 0, 1.0, 0, 0, 0, 1.0, -1.0, 1.0])
    np.testing.assert_allclose(_action(device.poll(0.0)), [0.5, 0, 1.0, 0, 0, 0, 1.0, 1.0, 1.0])


def test_an_unplugged_pad_holds_the_arm_still_with_the_dead_man_open():
    joystick = FakeJoystick(_pad({0: 1.0}))
    device = GamepadDevice(joystick, pump=lambda: False)
    sample = device.poll(0.0)
    np.testing.assert_array_equal(sample.motion, np.zeros(6))
    assert not sample.deadman and not device.connected
    device.close()
    assert joystick.closed


@pytest.mark.parametrize(
    "options",
    [
        {"motion_axes": ((0, 1.0),) * 5},
        {"motion_axes": ((0, 2.0), None, None, None, None, None)},
        {"dead_band": 1.0},
        {"gain": -1.0},
    ],
)
def test_a_gamepad_layout_refuses_a_bad_numbering_dead_band_or_gain(options):
    with pytest.raises(ConfigurationError):
        GamepadLayout(**options)


# --- the registry -----------------------------------------------------------------------------


@pytest.mark.parametrize(("device", "module"), [("spacemouse", "pyspacemouse"), ("gamepad", "pygame")])
def test_a_missing_extra_is_one_line_naming_it(monkeypatch, device, module):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(DeviceUnavailableError) as raised:
        open_device(device)
    message = str(raised.value)
    assert "\n" not in message and "pip install 'glovebox[teleop]'" in message and module in message


def test_a_missing_extra_matters_only_to_the_device_that_needs_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyspacemouse", None)
    monkeypatch.setitem(sys.modules, "pygame", None)
    device = open_device("keyboard", clock=FakeClock())
    assert isinstance(device, KeyboardDevice) and device.name == "keyboard"


def _fake_pyspacemouse(monkeypatch, open_function, *, conventions=True):
    module = types.ModuleType("pyspacemouse")
    module.open = open_function
    if conventions:
        module.AxisConvention = SimpleNamespace(HID_Z_UP="hid_z_up")
    monkeypatch.setitem(sys.modules, "pyspacemouse", module)


def _raise(message):
    def open_function(**_):
        raise RuntimeError(message)

    return open_function


@pytest.mark.parametrize(
    ("open_function", "expected"),
    [
        (_raise("No connected or supported devices found."), "no SpaceMouse found"),
        (lambda **_: None, "no SpaceMouse found"),
        (_raise("HID API is probably not installed. See https://spacemouse.kubaandrysek.cz for details."), "hidapi"),
    ],
)
def test_no_spacemouse_is_one_line_saying_what_is_missing(monkeypatch, open_function, expected):
    _fake_pyspacemouse(monkeypatch, open_function)
    with pytest.raises(DeviceUnavailableError, match=expected) as raised:
        open_device("spacemouse")
    assert "\n" not in str(raised.value)


def test_an_old_pyspacemouse_is_named(monkeypatch):
    _fake_pyspacemouse(monkeypatch, lambda **_: None, conventions=False)
    with pytest.raises(DeviceUnavailableError, match=r"pyspacemouse 2\.1 or later"):
        open_device("spacemouse")


def test_the_spacemouse_is_opened_in_the_z_up_convention(monkeypatch):
    opened = {}

    def open_function(**options):
        opened.update(options)
        return FakeMouse(_puck(y=1.0))

    _fake_pyspacemouse(monkeypatch, open_function)
    device = open_device("spacemouse", mapping=SpaceMouseMapping(dead_band=0.0))
    assert opened == {"axis_convention": "hid_z_up"} and device.name == "spacemouse"
    np.testing.assert_array_equal(device.poll(0.0).motion, _unit(1, 1.0))


def test_the_real_pyspacemouse_without_a_puck_is_a_device_unavailable_error():
    pytest.importorskip("pyspacemouse", reason="the teleop extra is not installed")
    try:
        device = open_device("spacemouse")
    except DeviceUnavailableError as error:
        assert "\n" not in str(error) and "SpaceMouse" in str(error)
    else:
        device.close()
        pytest.skip("a SpaceMouse is connected here")


def test_the_real_pygame_without_a_pad_is_a_device_unavailable_error(monkeypatch):
    pygame = pytest.importorskip("pygame", reason="the teleop extra is not installed")
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    try:
        with pytest.raises(DeviceUnavailableError, match="no gamepad"):
            open_device("gamepad", index=64)
        try:
            device = open_device("gamepad")
        except DeviceUnavailableError as error:
            assert str(error) == "no gamepad found: plug one in (pygame sees no joystick)"
        else:
            device.close()
            pytest.skip("a gamepad is connected here")
        assert "SDL_VIDEODRIVER" not in os.environ  # SDL's settings are put back
    finally:
        pygame.quit()


def test_the_udp_device_is_imported_by_name_and_gets_the_options(monkeypatch):
    module = types.ModuleType("glovebox_env.devices.udp")

    class UdpDevice:
        name = "udp"

        def __init__(self, **options):
            self.options = options

    module.UdpDevice = UdpDevice
    monkeypatch.setitem(sys.modules, "glovebox_env.devices.udp", module)
    device = open_device("udp", port=47001, host="127.0.0.1")
    assert isinstance(device, UdpDevice) and device.options == {"port": 47001, "host": "127.0.0.1"}


def test_replay_opens_a_stream_file(tmp_path):
    samples = [MasterSample(motion=_unit(0, 0.5)), MasterSample(motion=_unit(1, -0.5), clutch=True)]
    write_stream(tmp_path / "stream.csv", [0.0, 0.5], samples)
    device = open_device("replay", stream=tmp_path / "stream.csv")
    assert isinstance(device, StreamDevice) and device.name == "replay"
    np.testing.assert_array_equal(device.poll(0.5).motion, _unit(1, -0.5))
    np.testing.assert_array_equal(device.poll(0.6).motion, np.zeros(6))  # past the end: the hand stops
    with pytest.raises(ConfigurationError, match="stream file"):
        open_device("replay")


def test_an_unknown_device_names_the_valid_ones():
    with pytest.raises(ConfigurationError) as raised:
        open_device("joystick")
    assert all(name in str(raised.value) for name in DEVICES)


def test_each_device_reports_its_registry_name():
    assert KeyboardDevice.name == "keyboard" and SpaceMouseDevice.name == "spacemouse"
    assert GamepadDevice.name == "gamepad" and StreamDevice.name == "replay"
    assert {KeyboardDevice.name, SpaceMouseDevice.name, GamepadDevice.name, StreamDevice.name} < set(DEVICES)


def test_the_keyboard_example_imports_and_uses_the_keyboard_device():
    namespace = runpy.run_path(str(EXAMPLES / "keyboard_teleop.py"))  # not as __main__: main() does not run
    assert namespace["KeyboardDevice"] is KeyboardDevice and callable(namespace["main"])
    assert "glovebox teleop" in namespace["__doc__"]
