"""What a result reports per flexible link: its frequency alone, its internal forces, and warnings.

A link's first frequency is that of the link alone, clamped at its root (its own element matrices along
one straight axis); the internal force diagrams follow from the element end forces; resonance and large
deflection warnings flag where the linear periodic analysis needs care.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.elastic.response import ElasticResponse
from flexpin.elastic.whole_arm import ArmStructure

__all__ = ["link_frequency_hz", "link_diagrams", "resonance_warnings"]

FloatArray = NDArray[np.float64]


def link_frequency_hz(structure: ArmStructure, link: int) -> float:
    """First natural frequency of one flexible link alone, clamped at its root [Hz].

    The link's elements form a chain along one straight axis, so its frequencies do not depend on
    where the link points: the element matrices of the frame (element frame) are assembled densely
    along the chain, the root node's dofs removed.
    """
    mesh, frame = structure.links[link], structure.frame
    dpn, ne = frame.dpn, len(mesh.elements)
    size = (ne + 1) * dpn
    K, M = np.zeros((size, size)), np.zeros((size, size))
    for k, e in enumerate(mesh.elements):
        block = slice(k * dpn, (k + 2) * dpn)
        K[block, block] += frame.k_local[e]
        M[block, block] += frame.m_local[e]
    return float(fem.frequencies(K[dpn:, dpn:], M[dpn:, dpn:], 1)[0])


def resonance_warnings(
    structure: ArmStructure,
    period_s: float,
    arm_frequencies_hz: FloatArray,
    excited: Sequence[int] | None = None,
) -> list[str]:
    """One warning per arm mode that harmonics of the load lie near.

    ``excited``: the modes the loads excite (a planar arm analysed in 3-D keeps its out-of-plane modes
    at rest: no harmonic rings them); ``None``: every mode.

    A harmonic counts when it carries > 1 % of the largest harmonic amplitude and lies within 20 % of
    the mode; the warning names the range of such harmonics and the strongest of them (a near-singular
    path rings many harmonics at once: one line per mode, not one per harmonic).
    """
    spectrum = np.fft.rfft(structure.F, axis=0)
    amplitude = np.linalg.norm(spectrum, axis=1)[1:]
    if amplitude.size == 0 or not amplitude.max() > 0.0:
        return []
    strong = np.flatnonzero(amplitude > 0.01 * amplitude.max())
    out = []
    for m, f_m in enumerate(arm_frequencies_hz):
        if excited is not None and m not in excited:
            continue
        near = [int(k) for k in strong if abs((k + 1) / period_s - f_m) <= 0.2 * f_m]
        if not near:
            continue
        k = max(near, key=lambda i: _amplified(amplitude[i], (i + 1) / period_s / f_m))
        f_k = (k + 1) / period_s
        share = amplitude[k] / amplitude.max()
        text = (
            f"harmonic {k + 1} of the motion ({f_k:.1f} Hz, {share:.0%} of the largest load harmonic) "
            f"lies within {abs(f_k - f_m) / f_m:.0%} of arm mode {m + 1} ({f_m:.1f} Hz)"
        )
        if len(near) > 1:
            text = (
                f"harmonics {near[0] + 1} to {near[-1] + 1} of the motion ({len(near)} of them) lie within "
                f"20% of arm mode {m + 1} ({f_m:.1f} Hz); the worst, harmonic {k + 1} ({f_k:.1f} Hz, "
                f"{share:.0%} of the largest load harmonic), within {abs(f_k - f_m) / f_m:.0%}"
            )
        out.append(f"resonance: {text}; the response depends strongly on the damping")
    return out


def _amplified(amplitude: float, ratio: float, zeta: float = 0.02) -> float:
    """A harmonic's amplitude times the mode's amplification 1 / |1 - r^2| (capped at 1 / 2 zeta)."""
    return float(amplitude) / max(abs(1.0 - ratio * ratio), 2.0 * zeta)


def link_diagrams(
    structure: ArmStructure, response: ElasticResponse, sample: int
) -> dict[str, dict[str, Any]]:
    """Internal forces along each flexible link at one sample, at both ends of every element.

    Section forces on the positive face (axial N > 0 in tension); in 3D the shear and bending moment
    are the magnitudes of their two components.

    Returns:
        Per link: ``s_m`` (distance from the link's root), ``axial_n``, ``shear_n``, ``moment_nm``,
        ``stress_pa`` (the element's largest extreme-fibre stress), arrays of length 2 n_el.
    """
    sec = fem.section_forces(response.end_forces[sample])  # (ne, 2, dpn)
    out: dict[str, dict[str, Any]] = {}
    for mesh in structure.links:
        f = sec[mesh.elements]  # (n_el, 2, dpn)
        if structure.planar:
            shear, moment = f[..., 1], f[..., 2]
        else:
            shear = np.hypot(f[..., 1], f[..., 2])
            moment = np.hypot(f[..., 4], f[..., 5])
        s = np.stack([mesh.s_m[:-1], mesh.s_m[1:]], axis=1)
        stress = np.repeat(response.stress_pa[sample, mesh.elements][:, None], 2, axis=1)
        out[mesh.name] = {
            "s_m": s.ravel(),
            "axial_n": f[..., 0].ravel(),
            "shear_n": shear.ravel(),
            "moment_nm": moment.ravel(),
            "stress_pa": stress.ravel(),
        }
    return out
