"""Progress bars leave nothing behind a process that is terminated or killed."""

import subprocess
import sys

SCRIPT = """
import multiprocessing
multiprocessing.set_start_method("spawn")   # as in a spawned worker: locks are named semaphores
from multiprocessing import resource_tracker
made = []
resource_tracker.register = lambda name, rtype: made.append(rtype)
from ppc_flight.util.progress import Progress
for enabled in (True, False):
    with Progress(2, "bar", enabled=enabled) as bar:
        bar.update(1, "one")
print(made)
"""


def test_bars_make_no_named_semaphore():
    """tqdm's default lock is a multiprocessing lock: a named POSIX semaphore that a worker
    terminated while it holds a bar leaks (``/dev/shm``, and a resource_tracker warning)."""
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"
