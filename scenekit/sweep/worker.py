"""A local sweep worker: ``python -m scenekit.sweep.worker FD THREADS`` (started by the
local executor; FD is its end of a socket pair)."""

from __future__ import annotations

import sys
from multiprocessing.connection import Connection

from scenekit.sweep.executors import _worker_main


def main(argv: list[str]) -> None:
    """Serve tasks on the connection at file descriptor ``argv[0]``."""
    _worker_main(Connection(int(argv[0])), int(argv[1]))


if __name__ == "__main__":
    main(sys.argv[1:])
