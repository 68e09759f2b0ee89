"""Run the mesc CLI with a signal landed inside one writer (tests/test_signal_writers.py).

    python signal_landing.py SIGNUM MODE K MODULE:ATTR MARKER -- mesc arguments...

MODE ``finaliser``: the signal is sent from a ``__del__`` run at the K-th Python call
inside the writer (the handler's exception is lost there, as in h5py's finalisers);
``call``: it is sent at that call (the exception rises in the writer's code).
"""

from __future__ import annotations

import importlib
import os
import sys

SIG, MODE, K, TARGET, MARKER = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), *sys.argv[4:6]
ARGS = sys.argv[7:]  # after the "--"


class _Bomb:
    """Sends the signal from its finaliser (the handler runs, and raises, inside it)."""

    def __del__(self):
        os.kill(os.getpid(), SIG)


def _wrap(f):
    def writer(*a, **kw):
        n = [0]

        def prof(frame, event, arg):
            if event != "call":
                return
            n[0] += 1
            if n[0] == K:
                sys.setprofile(None)
                with open(MARKER, "a") as fh:  # where it landed (the test asks that it did)
                    fh.write(f"{frame.f_code.co_qualname}\n")
                if MODE == "finaliser":
                    _Bomb()
                else:
                    os.kill(os.getpid(), SIG)

        sys.setprofile(prof)
        try:
            return f(*a, **kw)
        finally:
            sys.setprofile(None)

    return writer


mod_name, path = TARGET.split(":")
owner = importlib.import_module(mod_name)
*parents, attr = path.split(".")
for p in parents:
    owner = getattr(owner, p)
setattr(owner, attr, _wrap(getattr(owner, attr)))

from mesc.cli import entry  # noqa: E402

sys.argv = ["mesc", *ARGS]
entry()
