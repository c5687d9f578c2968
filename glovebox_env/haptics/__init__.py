"""The haptic master and the teleop loop.

The device, handle, force rendering, delay, workspace, slave controller, the compiled kernel
and the assist channel.

May import :mod:`glovebox_env.sim`.
"""
