"""A sweep pool whose only worker is stopped between a result's header and its body.

Run by ``tests/test_signals.py``: the worker prints ``stalled`` once the header of a
1 MiB result is on the result pipe; the test then sends Ctrl-C to the process group.
The script exits 130 if the pool's threads all ended, 1 (at once, without the exit
handlers) if one was still reading the result that never comes.
"""

from __future__ import annotations

import os
import signal
import struct
import sys
import threading
import time


def stall(manifest: dict, lo: int, hi: int, mods: list[str]) -> bytes:
    """In the worker: the header of a result and then nothing, as a worker killed between
    the two writes of a result over 16 KiB (``Connection._send_bytes``) leaves it."""
    # the caller, concurrent.futures.process._process_worker, holds the result queue
    queue = sys._getframe(1).f_locals["result_queue"]
    queue._writer._send(struct.pack("!i", 1 << 20))
    print("stalled", flush=True)
    time.sleep(600)
    return b""


def main() -> int:
    from mesc import sweep

    # a Ctrl-C is a KeyboardInterrupt here also where the test runner ignores SIGINT (an
    # ignored signal stays ignored across exec, and Python then installs no handler)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sweep.run_rows = stall  # pickled by reference: the worker imports this module
    try:
        sweep._run_pool({}, iter([(0, 0, 1)]), 1, lambda block, data: None, [])
    except KeyboardInterrupt:
        pass
    else:
        print("the pool ended without the interrupt", flush=True)
        os._exit(1)
    alive = [
        t.name for t in threading.enumerate() if t.is_alive() and t is not threading.main_thread()
        and not t.daemon
    ]  # fmt: skip
    if alive:
        print(f"threads still running: {alive}", flush=True)
        os._exit(1)  # the exit handlers would wait for them for ever
    return 130


if __name__ == "__main__":
    sys.exit(main())
