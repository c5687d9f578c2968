"""The devices by name, as ``glovebox teleop --device`` spells them, opened through one factory.

Each device's module is imported only when that device is asked for, so an optional package
(``pyspacemouse``, ``pygame``: the teleop extra) matters only to the device that needs it, and
its absence is a :class:`~glovebox_env.devices.protocol.DeviceUnavailableError` of one line.

| name | device | options |
|---|---|---|
| keyboard | :class:`~glovebox_env.devices.keyboard.KeyboardDevice` | ``clock``, ``nudge_s``, ``deflection`` |
| spacemouse | :class:`~glovebox_env.devices.spacemouse.SpaceMouseDevice` | ``mapping`` |
| gamepad | :class:`~glovebox_env.devices.gamepad.GamepadDevice` | ``index``, ``layout`` |
| udp | ``glovebox_env.devices.udp.UdpDevice`` (the bridge to a lab's haptic master) | passed through |
| replay | :class:`~glovebox_env.devices.stream.StreamDevice` | ``stream`` (the file) |
"""

from __future__ import annotations

import importlib
from pathlib import Path

from glovebox_env.devices.protocol import InputDevice
from glovebox_env.errors import ConfigurationError

DEVICES = ("keyboard", "spacemouse", "gamepad", "udp", "replay")


def open_device(name: str, **options: object) -> InputDevice:
    """Open device ``name`` (one of :data:`DEVICES`) with its ``options`` (keyword arguments).

    Raises :class:`~glovebox_env.devices.protocol.DeviceUnavailableError` when its package or
    the device itself is missing, and :class:`ConfigurationError` for an unknown name.
    """
    if name == "keyboard":
        from glovebox_env.devices.keyboard import KeyboardDevice

        return KeyboardDevice(**options)  # type: ignore[arg-type]
    if name == "spacemouse":
        from glovebox_env.devices.spacemouse import SpaceMouseDevice

        return SpaceMouseDevice.open(**options)  # type: ignore[arg-type]
    if name == "gamepad":
        from glovebox_env.devices.gamepad import GamepadDevice

        return GamepadDevice.open(**options)  # type: ignore[arg-type]
    if name == "udp":
        # By name: the bridge's module is its own, and only this device needs it.
        udp = importlib.import_module("glovebox_env.devices.udp")
        device: InputDevice = udp.UdpDevice(**options)
        return device
    if name == "replay":
        from glovebox_env.devices.stream import StreamDevice

        stream = options.pop("stream", None)
        if stream is None:
            raise ConfigurationError("the replay device needs a stream file (--stream FILE)")
        if options:
            raise ConfigurationError(f"the replay device takes only a stream file, not {sorted(options)}")
        return StreamDevice.from_file(Path(str(stream)))
    raise ConfigurationError(f"unknown device {name!r}; the devices are: {', '.join(DEVICES)}")
