"""Channel selections: which columns of a recording a model reads, by name or glob pattern.

``--channels`` on the command line (and ``channels=`` of :func:`intent.recordings.load_recordings`)
takes comma-separated column names and shell-style patterns, so recordings of another arm or
sensor set load without a manifest.
"""

from __future__ import annotations

from collections.abc import Sequence
from fnmatch import fnmatchcase

from intent.recording import RecordingError

#: Characters that make an item of a channel selection a glob pattern (when no column has its name).
_GLOB_CHARACTERS = frozenset("*?[")


def parse_channel_selection(text: str) -> tuple[str, ...]:
    """A comma-separated channel selection (``--channels``) as its items, spaces around them dropped.

    Each item is a channel name or a glob pattern (see :func:`select_channels`); an empty item
    (``a,,b``, a trailing comma) is an error.
    """
    items = tuple(item.strip() for item in text.split(","))
    if not text.strip() or any(not item for item in items):
        raise RecordingError(f"channel selection {text!r} has an empty item: give comma-separated names or patterns")
    return items


def select_channels(selection: Sequence[str], available: Sequence[str], *, source: str) -> tuple[str, ...]:
    """The channels a selection picks from a recording's columns, in model input order.

    Args:
        selection: channel names and glob patterns (shell-style, case-sensitive: ``*`` any
            characters, ``?`` one, ``[seq]`` one of seq; not regular expressions). An item that
            is a column's exact name is that column; otherwise an item with ``*``, ``?`` or ``[``
            is a pattern and picks every matching column, in the columns' order. ``time_s`` is
            never a channel.
        available: the recording's column names (a CSV header, or :data:`~intent.recording.JOINT_CHANNELS` for a bag).
        source: the file or bag, for error messages.

    Returns:
        (C,) channel names: the items' picks in the order of the selection.

    Raises:
        RecordingError: a name that is not a column, a pattern that matches none, or a channel
            picked twice; the message names them.
    """
    columns = [name for name in available if name != "time_s"]
    chosen: list[str] = []
    missing: list[str] = []
    unmatched: list[str] = []
    for item in selection:
        if item in columns:
            picked = [item]
        elif _GLOB_CHARACTERS & set(item):
            picked = [name for name in columns if fnmatchcase(name, item)]
            if not picked:
                unmatched.append(item)
        else:
            missing.append(item)
            continue
        twice = [name for name in picked if name in chosen]
        if twice:
            raise RecordingError(f"{source}: channel selection picks {twice[:6]} more than once (at {item!r})")
        chosen += picked
    if missing or unmatched:
        problems = []
        if missing:
            problems.append(f"missing channels {missing[:6]}{' ...' if len(missing) > 6 else ''}")
        if unmatched:
            problems.append(f"patterns {unmatched} match no column")
        shown = ", ".join(columns[:8]) + (" ..." if len(columns) > 8 else "")
        raise RecordingError(f"{source}: {'; '.join(problems)} (its columns: {shown})")
    if not chosen:
        raise RecordingError(f"{source}: the channel selection picks no channels")
    return tuple(chosen)
