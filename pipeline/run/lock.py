"""One run at a time per deployment: an advisory ``fcntl`` lock on ``DIR/<deployment>/.lock``.

The kernel releases the lock when the holder exits, however it exits (SIGKILL included), so a
crashed run never leaves a stale lock behind. The file records the holder's pid and start time
for the message a second run prints.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

from pipeline.errors import LockedError
from pipeline.layout import DeploymentLayout
from pipeline.log import console, get_logger

log = get_logger(__name__)


@contextlib.contextmanager
def deployment_lock(deployment_dir: Path, wait_s: float = 0.0, poll_s: float = 0.2) -> Iterator[Path]:
    """Hold the deployment's lock for the duration of the ``with`` block.

    Parameters
    ----------
    deployment_dir : Path
        ``DIR/<deployment>``; created when missing.
    wait_s : float
        Seconds to wait for another run to finish; 0 refuses at once.
    poll_s : float
        Seconds between attempts while waiting.

    Raises
    ------
    LockedError
        Another process still holds the lock after ``wait_s`` seconds.
    """
    deployment_dir = Path(deployment_dir)
    deployment_dir.mkdir(parents=True, exist_ok=True)
    path = DeploymentLayout(deployment_dir).lock
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        deadline = time.monotonic() + wait_s
        waited = False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                holder = path.read_text().strip() or "another process"
                if time.monotonic() >= deadline:
                    raise LockedError(
                        f"{deployment_dir}: another run ({holder}) is working on this deployment "
                        f"(lock {path}); wait for it to finish, or pass --wait-s SECONDS to queue behind it"
                    ) from None
                if not waited:
                    console("%s: waiting up to %.0f s for the run holding %s (%s)", deployment_dir.name,
                             wait_s, path, holder)
                    waited = True
                time.sleep(poll_s)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}, since {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock
