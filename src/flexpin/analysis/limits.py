"""Memory estimate of an analysis, checked before the heavy stages so that a too-large study is refused.

The time-varying solvers hold dense stacks of shape (N, nf, nf) in float64: stiffness K(t), mass M(t),
geometric stiffness G(t), damping C(t) and the solver's step operators. The estimate is

    bytes = STACKS * N * nf^2 * 8,    nf = dpn * sum_links (elements + 1)

(N: solver samples per period; dpn = 3 for a planar arm, 6 for a spatial one), which slightly
over-counts nf (the clamped base node). It is compared with ``LIMIT_FRACTION`` of the physical memory
(the smaller of ``os.sysconf`` and a cgroup limit when one is set), or with the byte count in the
environment variable ``FLEXPIN_MEMORY_LIMIT_BYTES`` when given.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from flexpin.errors import StudyError

__all__ = [
    "STACKS",
    "LIMIT_FRACTION",
    "ENV_LIMIT",
    "physical_memory_bytes",
    "memory_limit_bytes",
    "free_dofs",
    "estimate_bytes",
    "check_memory",
]

#: Dense (N, nf, nf) float64 stacks alive at the same time (K, M, G, C and solver operators).
STACKS = 6
#: Share of the physical memory an analysis may plan to use.
LIMIT_FRACTION = 0.75
#: Environment variable that sets the limit in bytes (overrides the physical-memory rule).
ENV_LIMIT = "FLEXPIN_MEMORY_LIMIT_BYTES"


def physical_memory_bytes() -> int | None:
    """Physical memory [bytes]: ``os.sysconf``, else ``/proc/meminfo``, capped by a cgroup v2 limit."""
    total: int | None = None
    try:
        total = int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        try:
            for line in Path("/proc/meminfo").read_text().splitlines():
                if line.startswith("MemTotal:"):
                    total = int(line.split()[1]) * 1024
        except (OSError, ValueError, IndexError):
            total = None
    try:
        text = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if text.isdigit():
            total = min(total, int(text)) if total else int(text)
    except OSError:
        pass
    return total if total and total > 0 else None


def memory_limit_bytes() -> int | None:
    """The planning limit [bytes]: ``FLEXPIN_MEMORY_LIMIT_BYTES`` or 75 % of physical memory.

    Raises:
        StudyError: The environment variable is not a positive integer.
    """
    given = os.environ.get(ENV_LIMIT)
    if given is not None:
        try:
            value = int(float(given))
        except ValueError:
            value = 0
        if value <= 0:
            raise StudyError(f"{ENV_LIMIT} must be a positive number of bytes, got {given!r}", key=ENV_LIMIT)
        return value
    total = physical_memory_bytes()
    return int(LIMIT_FRACTION * total) if total else None


def free_dofs(arm: Any, spatial: bool = False) -> int:
    """Upper estimate of the free degrees of freedom of the whole-arm structure of ``arm``."""
    dpn = 3 if arm.plane_normal is not None and not spatial else 6
    return dpn * sum(b.elements + 1 for b in arm.beams)


def estimate_bytes(samples: int, n_free: int) -> int:
    """Bytes of the dense solver stacks: ``STACKS * samples * n_free^2 * 8``."""
    return STACKS * int(samples) * int(n_free) ** 2 * 8


def check_memory(arm: Any, samples: int, what: str = "trajectory.samples", spatial: bool = False) -> int:
    """Refuse an analysis whose solver stacks would not fit in memory.

    Args:
        arm: The :class:`flexpin.robot.model.ArmModel` (beams and their element counts).
        samples: Samples per period the solver will hold.
        what: Where ``samples`` comes from, for the message.
        spatial: The study forces the spatial model (6 dofs per node for a planar arm too).

    Returns:
        The estimate [bytes].

    Raises:
        StudyError: The estimate exceeds the limit; the message names the keys to reduce.
    """
    nf = free_dofs(arm, spatial)
    need = estimate_bytes(samples, nf)
    limit = memory_limit_bytes()
    if limit is not None and need > limit:
        raise StudyError(
            f"the analysis would need about {need / 2**30:.3g} GiB ({STACKS} stacks of {samples} x {nf} x "
            f"{nf} float64 from {what}) but the limit is {limit / 2**30:.3g} GiB (75 % of physical memory "
            f"or {ENV_LIMIT}); reduce trajectory.samples, analysis.steps_per_period or links.elements",
            key=what,
        )
    return need
