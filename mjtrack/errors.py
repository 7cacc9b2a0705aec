"""The project's one exception class and the helper that suggests close names."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class MjtrackError(Exception):
    """Every error that mjtrack reports to a user.

    The message is one line and names what is wrong (the file, the argument, the value).
    The command line prints it as ``error: <message>`` and exits with status 2.
    """


def unknown_name(kind: str, name: str, valid: Iterable[str], *, where: str = "") -> MjtrackError:
    """An error for an unknown name that suggests close names and lists the valid ones.

    Parameters
    ----------
    kind : str
        What the name names ("joint", "profile", ...).
    name : str
        The name that was given.
    valid : iterable of str
        The names that would have been accepted.
    where : str, optional
        Where the name came from (a file, an option), put in front of the message.
    """
    valid = list(valid)
    close = difflib.get_close_matches(name, valid, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    prefix = f"{where}: " if where else ""
    return MjtrackError(f"{prefix}unknown {kind} {name!r}{hint} (valid: {', '.join(valid)})")
