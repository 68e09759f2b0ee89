"""``python -m mesc``: the ``mesc`` command."""

from .cli import entry

entry()
