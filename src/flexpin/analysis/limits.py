"""Memory estimate of an analysis, checked before the heavy stages so that a too-large study is refused.

The estimate counts what grows with the study (float64, 8 bytes each):

    stacks    = STACKS * N * nf^2           dense (N, nf, nf) stacks at the structure's N samples:
                                            K(t), M(t), the co-rotational G(t) and the solvers' temporaries
    steps     = n * (r (2 r + 1) + 4 nf)    the reduced step maps and the resampled fields at every one of
                                            the n solver steps per period
    transient = 8 * cycles * N * r          the transient's states at every sample of every period
    series    = SERIES * S * nf             a move's loads, responses and element fields at every one of
                                            its S output samples (its matrices are at N nodes)

(nf = dpn * sum_links (elements + 1), dpn = 3 for a planar arm, 6 for a spatial one, slightly more than
the free dofs; r <= min(nf, 2 N) the reduced basis; N the output samples when they resolve the motion,
else the solver steps). It is compared with ``LIMIT_FRACTION`` of the memory the process can still
take (:func:`available_memory_bytes`: the smallest of the kernel's ``MemAvailable``, a cgroup limit
less the cgroup's usage, and ``ulimit -v`` less the address space in use), or with the byte count in
the environment variable ``FLEXPIN_MEMORY_LIMIT_BYTES`` when given. A refusal names the study key that
drives the largest term.
"""

from __future__ import annotations

import os
import resource
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexpin.errors import ResourceError, StudyError

__all__ = [
    "STACKS",
    "SERIES",
    "LIMIT_FRACTION",
    "ENV_LIMIT",
    "Estimate",
    "physical_memory_bytes",
    "available_memory_bytes",
    "memory_limit_bytes",
    "free_dofs",
    "estimate",
    "estimate_bytes",
    "check_memory",
]

#: Dense (N, nf, nf) float64 stacks alive at the same time (K, M, G and the solvers' temporaries;
#: measured: 3.4 to 4.4 at 25 to 100 elements a link).
STACKS = 5
#: Values a free dof a move keeps at each output sample: loads, displacements, rates, element frames,
#: end forces and the result's fields (measured on the seed arm: 16 KB a sample at 96 dofs, 21).
SERIES = 24
#: Share of the available memory an analysis may plan to use (the interpreter, the libraries and the
#: smaller arrays take the rest).
LIMIT_FRACTION = 0.8
#: Environment variable that sets the limit in bytes (overrides the available-memory rule).
ENV_LIMIT = "FLEXPIN_MEMORY_LIMIT_BYTES"
#: A limit above this (2^60 bytes) means "no limit" (cgroup v1 writes 2^63 - 4096).
_UNLIMITED = 2**60
_CGROUP = Path("/sys/fs/cgroup")


def _read_int(path: Path) -> int | None:
    """An integer file of /proc or /sys (``None``: missing, ``max`` or unlimited)."""
    try:
        text = path.read_text().strip()
    except (OSError, ValueError):
        return None
    return int(text) if text.isdigit() and int(text) < _UNLIMITED else None


def _meminfo(field: str) -> int | None:
    """A field of /proc/meminfo [bytes]."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def physical_memory_bytes() -> int | None:
    """Physical memory [bytes]: ``os.sysconf``, else ``/proc/meminfo``, capped by a cgroup limit."""
    total: int | None = None
    try:
        total = int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        total = _meminfo("MemTotal")
    for limit, _ in _cgroup_limits():
        total = min(total, limit) if total else limit
    return total if total and total > 0 else None


def _cgroup_dirs() -> list[tuple[Path, str, str]]:
    """(folder, limit file, usage file) of this process's memory cgroup, v2 and v1, that exist.

    The process's own cgroup (``/proc/self/cgroup``) and its ancestors, and the mount's root (inside a
    container the mount is the container's own cgroup).
    """
    own: dict[str, str] = {}
    try:
        for line in Path("/proc/self/cgroup").read_text().splitlines():
            _, controllers, path = line.split(":", 2)
            if controllers == "":
                own["v2"] = path
            elif "memory" in controllers.split(","):
                own["v1"] = path
    except (OSError, ValueError):
        pass
    out = []
    for version, root, limit, usage in (
        ("v2", _CGROUP, "memory.max", "memory.current"),
        ("v1", _CGROUP / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes"),
    ):
        folder = root / own.get(version, "/").lstrip("/")
        seen = set()
        while True:
            if folder not in seen and (folder / limit).is_file():
                seen.add(folder)
                out.append((folder, limit, usage))
            if folder == root or root not in folder.parents:
                break
            folder = folder.parent
        if root not in seen and (root / limit).is_file():
            out.append((root, limit, usage))
    return out


def _cgroup_limits() -> list[tuple[int, int]]:
    """(limit, usage) [bytes] of every memory cgroup of this process that sets a limit."""
    out = []
    for folder, limit_file, usage_file in _cgroup_dirs():
        limit = _read_int(folder / limit_file)
        if limit is not None:
            out.append((limit, _read_int(folder / usage_file) or 0))
    return out


def _address_space_left() -> int | None:
    """``ulimit -v`` (RLIMIT_AS) less the address space this process holds [bytes], or ``None``."""
    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ValueError, OSError):
        return None
    if soft == resource.RLIM_INFINITY or soft < 0 or soft >= _UNLIMITED:
        return None
    used = _status_bytes("VmSize") or 0
    return max(0, int(soft) - used)


def _status_bytes(field: str) -> int | None:
    """A field of /proc/self/status [bytes]."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def available_memory_bytes() -> tuple[int | None, str]:
    """The memory this process can still allocate [bytes], and which limit sets it.

    The smallest of: ``MemAvailable`` of /proc/meminfo (free and reclaimable memory), each memory
    cgroup's limit less its usage (v2 ``memory.max`` / ``memory.current``, v1
    ``memory.limit_in_bytes`` / ``memory.usage_in_bytes``), and ``ulimit -v`` less the address space
    in use (``VmSize``). ``(None, "")`` when none is known.
    """
    found: list[tuple[int, str]] = []
    avail = _meminfo("MemAvailable")
    if avail is not None:
        found.append((avail, "MemAvailable"))
    for limit, usage in _cgroup_limits():
        found.append((max(0, limit - usage), "the cgroup limit less its usage"))
    left = _address_space_left()
    if left is not None:
        found.append((left, "ulimit -v less the address space in use"))
    if not found:
        total = physical_memory_bytes()
        return (total, "the physical memory") if total else (None, "")
    return min(found)


def memory_limit_bytes() -> int | None:
    """The planning limit [bytes]: ``FLEXPIN_MEMORY_LIMIT_BYTES``, or 80 % of the available memory.

    Raises:
        StudyError: The environment variable is not a positive number of bytes.
    """
    return _limit()[0]


def planning_limit() -> tuple[int | None, str]:
    """The planning limit [bytes] (``None``: none known) and what it is, for the message.

    Reads the environment, /proc and the cgroup files: an analysis reads it once
    (``check_memory(..., limit=...)``).
    """
    return _limit()


def _limit() -> tuple[int | None, str]:
    """The planning limit [bytes] and what it is, for the message."""
    given = os.environ.get(ENV_LIMIT)
    if given is not None:
        try:
            value = float(given)
        except ValueError:
            value = 0.0
        if not 0.0 < value < 2.0**63:
            raise StudyError(f"{ENV_LIMIT} must be a positive number of bytes, got {given!r}", key=ENV_LIMIT)
        return int(value), ENV_LIMIT
    avail, what = available_memory_bytes()
    if avail is None:
        return None, ""
    return int(LIMIT_FRACTION * avail), f"{LIMIT_FRACTION:.0%} of {what}, or {ENV_LIMIT}"


def free_dofs(arm: Any, spatial: bool = False) -> int:
    """Upper estimate of the free degrees of freedom of the whole-arm structure of ``arm``."""
    dpn = 3 if arm.plane_normal is not None and not spatial else 6
    return dpn * sum(b.elements + 1 for b in arm.beams)


@dataclass(frozen=True)
class Estimate:
    """The memory an analysis needs, by term [bytes] (see the module docstring).

    Attributes:
        samples: N, the structure's samples (its dense stacks).
        steps: n, the solver steps per period.
        n_free: nf, the structure's degrees of freedom (an upper estimate).
        cycles: Periods of a transient (0: not a transient).
        reduced: r, the reduced basis (an upper estimate).
        series: S, a move's output samples (0: not a move).
        stacks_bytes, steps_bytes, transient_bytes, series_bytes: The terms.
    """

    samples: int
    steps: int
    n_free: int
    cycles: int
    reduced: int
    stacks_bytes: int
    steps_bytes: int
    transient_bytes: int
    series: int = 0
    series_bytes: int = 0

    @property
    def total_bytes(self) -> int:
        """The sum of the terms."""
        return self.stacks_bytes + self.steps_bytes + self.transient_bytes + self.series_bytes

    @property
    def largest(self) -> str:
        """Which term is largest: ``"stacks"``, ``"steps"``, ``"transient"`` or ``"series"``."""
        terms = {
            "stacks": self.stacks_bytes,
            "steps": self.steps_bytes,
            "transient": self.transient_bytes,
            "series": self.series_bytes,
        }
        return max(terms, key=lambda k: terms[k])


def estimate(
    samples: int,
    n_free: int,
    steps: int | None = None,
    cycles: int = 0,
    series: int = 0,
) -> Estimate:
    """The memory of an analysis of ``samples`` structure samples, ``n_free`` dofs, ``steps`` solver steps.

    Args:
        samples: N, the samples of the structure's stacks.
        n_free: nf.
        steps: Solver steps per period (default N).
        cycles: Periods of a transient from rest (0: a periodic or quasi-static analysis).
        series: A move's output samples (its fields at each).
    """
    N, nf = int(samples), int(n_free)
    n = N if steps is None else int(steps)
    r = min(nf, 2 * N)
    return Estimate(
        samples=N,
        steps=n,
        n_free=nf,
        cycles=int(cycles),
        reduced=r,
        stacks_bytes=8 * STACKS * N * nf * nf,
        steps_bytes=8 * n * (r * (2 * r + 1) + 4 * nf) if n > N else 0,
        transient_bytes=8 * 8 * int(cycles) * N * r,
        series=int(series),
        series_bytes=8 * SERIES * int(series) * nf,
    )


def estimate_bytes(samples: int, n_free: int, steps: int | None = None, cycles: int = 0) -> int:
    """Bytes of an analysis (:func:`estimate`); with the defaults ``STACKS * samples * n_free^2 * 8``."""
    return estimate(samples, n_free, steps, cycles).total_bytes


def check_memory(
    arm: Any,
    samples: int,
    what: str = "trajectory.samples",
    spatial: bool = False,
    *,
    steps: int | None = None,
    cycles: int = 0,
    steps_cause: str | None = None,
    steps_key: str = "analysis.steps_per_period",
    series: int = 0,
    limit: tuple[int | None, str] | None = None,
) -> int:
    """Refuse an analysis whose arrays would not fit in the memory available.

    Args:
        arm: The :class:`flexpin.robot.model.ArmModel` (beams and their element counts).
        samples: The structure's samples N (its dense stacks).
        what: The study key that sets N (``trajectory.samples``, or ``analysis.steps_per_period``
            when the structure is built at every solver step).
        spatial: The study forces the spatial model (6 dofs per node for a planar arm too).
        steps: Solver steps per period (default N).
        cycles: Periods of a transient (0: not a transient).
        steps_cause: Where ``steps`` comes from and what to change, for the message (default: the key
            ``analysis.steps_per_period``).
        steps_key: The study key that drives ``steps`` (the error's ``key`` when the steps dominate).
        series: A move's output samples (``what`` is then ``trajectory.output_step_s``).
        limit: :func:`planning_limit`, when the caller read it already (one analysis checks often).

    Returns:
        The estimate [bytes].

    Raises:
        ResourceError: The estimate exceeds the limit; the message names the keys that drive it.
    """
    nf = free_dofs(arm, spatial)
    est = estimate(samples, nf, steps, cycles, series)
    limit_bytes, limit_what = _limit() if limit is None else limit
    if limit_bytes is None or est.total_bytes <= limit_bytes:
        return est.total_bytes
    elements = ", ".join(f"{b.name}: {b.elements}" for b in arm.beams)
    steps_text = steps_cause or f"reduce analysis.steps_per_period ({est.steps})"
    largest = est.largest
    if largest == "transient":
        detail = f"states of {est.cycles} periods of {est.samples} samples"
        key, advice = "analysis.cycles", f"reduce analysis.cycles ({est.cycles})"
    elif largest == "series":
        detail = f"{SERIES} values a dof at each of {est.series} output samples"
        key = "trajectory.output_step_s"
        advice = "raise trajectory.output_step_s, or shorten trajectory.move_s or trajectory.hold_s"
    elif largest == "steps":
        detail = f"step maps at {est.steps} solver steps per period"
        key, advice = steps_key, steps_text
    else:
        detail = f"{STACKS} stacks of {est.samples} x {nf} x {nf} float64"
        nf_default = (3 if arm.plane_normal is not None and not spatial else 6) * 9 * max(1, len(arm.beams))
        grew_dofs = (nf / nf_default) ** 2 > est.samples / 32  # against the defaults: 8 elements, 32 samples
        key = "links.elements" if grew_dofs else what
        if what == "trajectory.samples":
            advice = f"reduce trajectory.samples ({est.samples}) or links.elements ({elements})"
        elif what == "trajectory.output_step_s":
            advice = (
                "raise trajectory.output_step_s, shorten trajectory.move_s or trajectory.hold_s, or "
                f"reduce links.elements ({elements})"
            )
        else:
            advice = f"reduce links.elements ({elements}), or {steps_text}"
    raise ResourceError(
        f"the analysis would need about {_gib(est.total_bytes)} but the limit is {_gib(limit_bytes)} "
        f"({limit_what}): {advice} ({detail})",
        key=key,
        need_bytes=est.total_bytes,
        limit_bytes=limit_bytes,
    )


def _gib(count: int) -> str:
    """A byte count in GiB, short."""
    return f"{count / 2**30:.3g} GiB"
