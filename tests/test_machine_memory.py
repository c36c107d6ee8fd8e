"""machine.reuse_freed_memory: a process started with MALLOC_TRIM_THRESHOLD_ (a ``dask worker``'s, set by its nanny)
serves image-sized arrays from glibc's heap again instead of mapping each afresh."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

#: Bytes glibc holds in mmapped blocks while a 12 MB array (a 1 MP RGB float32 image) is alive, in a child process that
#: calls reuse_freed_memory() or not (argv[1]). mallinfo2 is glibc's own account (2.33 and later).
MAPPED_WHILE_ALIVE = """
import ctypes, sys
import numpy as np
from mixmedia.engine.runtime import machine

class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = MallInfo2
changed = machine.reuse_freed_memory() if sys.argv[1] == "reuse" else False
before = libc.mallinfo2().hblkhd
image = np.ones((817, 1224, 3), np.float32)
print(changed, libc.mallinfo2().hblkhd - before)
"""


def mapped_while_alive(reuse: bool, trim_variable: bool) -> tuple[str, int]:
    env = {key: value for key, value in os.environ.items() if key != "MALLOC_TRIM_THRESHOLD_"}
    if trim_variable:
        env["MALLOC_TRIM_THRESHOLD_"] = "65536"
    done = subprocess.run([sys.executable, "-c", MAPPED_WHILE_ALIVE, "reuse" if reuse else "keep"], env=env,
                          capture_output=True, text=True, check=True)
    changed, mapped = done.stdout.split()[-2:]
    return changed, int(mapped)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's allocator")
def test_a_dask_workers_trim_threshold_no_longer_maps_each_image_afresh():
    changed, mapped = mapped_while_alive(reuse=False, trim_variable=True)
    assert changed == "False" and mapped >= 817 * 1224 * 3 * 4  # mapped afresh, and unmapped again when freed
    assert mapped_while_alive(reuse=True, trim_variable=True) == ("True", 0)
    assert mapped_while_alive(reuse=True, trim_variable=False)[0] == "False"  # nothing to undo: glibc's own defaults kept
