"""The project's one error type.

Every problem a user can cause (a bad preset, an unknown scenario, an unwritable folder, a run
that diverges) raises :class:`HdfrmsError` with a message that names the problem in one line.
The command line turns it into that line on stderr and a non-zero exit, without a traceback.
"""


class HdfrmsError(Exception):
    """A user-facing error whose message is one actionable line."""


class DivergenceError(HdfrmsError):
    """A simulation left its physical range; the message says when and where."""
