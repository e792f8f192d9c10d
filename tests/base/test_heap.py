"""flexpin's own processes keep the memory they free (glibc): no page faults on the next analysis."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from flexpin.base.heap import retain_freed_memory

_PROBE = textwrap.dedent(
    """
    import resource, sys
    import numpy as np
    from flexpin.base.heap import retain_freed_memory

    if sys.argv[1] == "retain":
        assert retain_freed_memory() and retain_freed_memory()  # once; later calls report the same
    faults = []
    for _ in range(4):  # as an analysis: several 1 MB stacks alive together, then all freed
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        stacks = [np.ones(1 << 17) for _ in range(8)]
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
        del stacks
    print(min(faults[1:]))
    """
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_memory_is_reused_without_page_faults():
    def faults(mode: str) -> int:
        out = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True, check=True)
        return int(out.stdout)

    assert retain_freed_memory() is True
    # 8 MB is 2048 pages: by default the freed top of the heap is trimmed and touched afresh each
    # time; retained, it is reused
    assert faults("retain") < 50
    assert faults("default") > 500
