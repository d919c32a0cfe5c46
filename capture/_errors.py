"""The project's one exception type.

Every stage raises :class:`EigenbodyError` (a ``ValueError``) for bad input:
the message names the file or argument, what was expected and what was found.
The command line turns it into one red line and a non-zero exit.
"""

from __future__ import annotations

__all__ = ["EigenbodyError"]


class EigenbodyError(ValueError):
    """Bad input or an impossible request, with a message meant for the user."""
