"""The ANSYS APDL script of one sample (``arm.apdl``): BEAM188 elements, a static and a modal solution.

Each link gets its material (``MP``) and a general section (``SECTYPE, , BEAM, ASEC`` with A, Iyy, Izz
and J: any section, not only solid ones); each element an orientation node ``K`` on its local z axis
(the element's x-z plane holds K); the clamped base and, for a planar arm, the out-of-plane translation
of every node are held (``D``); the sample's nodal loads are ``F``; rigid bodies are MASS21 elements
with their mass and rotary inertia about the node (the centre offset coupling is left out, noted);
rigid links are ``CERIG`` constraints.
"""

from __future__ import annotations

import numpy as np

from flexpin.errors import ModelError
from flexpin.export.model import DeckModel
from flexpin.export.sections import density, poisson_ratio

__all__ = ["apdl_script"]

_LABELS = ("FX", "FY", "FZ", "MX", "MY", "MZ")
_ZERO = 1e-12


def _num(x: float) -> str:
    return f"{float(x):.12g}"


def apdl_script(model: DeckModel, frequencies: int = 6, title: str = "flexpin arm") -> tuple[str, list[str]]:
    """The APDL script of the model.

    Args:
        model: The sample's model (:func:`flexpin.export.deck_model`).
        frequencies: Number of modes of the modal solution.
        title: The ``/TITLE``.

    Returns:
        (the script text, notes on what the script leaves out).

    Raises:
        ModelError: The elements of a link have different sections.
    """
    n_nodes, notes = len(model.nodes_m), []
    out = [
        f"! {title}: whole-arm structure at sample {model.sample}, SI units, FE coordinates",
        "/PREP7",
        f"/TITLE, {title} sample {model.sample}",
        "ET, 1, BEAM188",
        "KEYOPT, 1, 3, 3  ! cubic shape functions along the element",
    ]
    out += [f"N, {i + 1}, {_num(p[0])}, {_num(p[1])}, {_num(p[2])}" for i, p in enumerate(model.nodes_m)]
    orient = n_nodes
    for s, (name, elements) in enumerate(model.links, start=1):
        prop = model.properties[int(elements[0])]
        if any(model.properties[int(e)] != prop for e in elements):
            raise ModelError(f"export: link {name}: its elements have different sections")
        out += [
            f"! link {name}",
            f"MP, EX, {s}, {_num(prop.youngs_modulus_pa)}",
            f"MP, PRXY, {s}, {_num(poisson_ratio(prop))}",
            f"MP, DENS, {s}, {_num(density(prop))}",
            f"SECTYPE, {s}, BEAM, ASEC",
            f"SECDATA, {_num(prop.area_m2)}, {_num(prop.iy_m4)}, 0, {_num(prop.iz_m4)}, 0, {_num(prop.j_m4)}",
            f"MAT, {s}",
            f"SECNUM, {s}",
            "TYPE, 1",
        ]
        for e in elements:
            i, j = (int(x) for x in model.elements[int(e)])
            length = float(np.linalg.norm(model.nodes_m[j] - model.nodes_m[i]))
            orient += 1
            k = model.nodes_m[i] + length * model.element_axes[int(e)][:, 2]
            out.append(f"N, {orient}, {_num(k[0])}, {_num(k[1])}, {_num(k[2])}  ! orientation node")
            out.append(f"EN, {int(e) + 1}, {i + 1}, {j + 1}, {orient}")
    for b, (node, m6) in enumerate(zip(model.body_nodes, model.body_masses, strict=True)):
        real = 100 + b
        if np.abs(m6[:3, 3:]).max() > _ZERO * max(1.0, float(m6[0, 0])):
            notes.append(
                f"rigid body {b} on node {node + 1}: its centre offset coupling is not in the script"
            )
        inertia = m6[3:, 3:]
        out += [
            f"ET, {real}, MASS21",
            f"R, {real}, {_num(m6[0, 0])}, {_num(m6[0, 0])}, {_num(m6[0, 0])}, "
            f"{_num(inertia[0, 0])}, {_num(inertia[1, 1])}, {_num(inertia[2, 2])}",
            f"TYPE, {real}",
            f"REAL, {real}",
            f"E, {node + 1}",
        ]
        if np.abs(inertia - np.diag(np.diag(inertia))).max() > _ZERO * max(1.0, np.abs(inertia).max()):
            notes.append(f"rigid body {b} on node {node + 1}: its products of inertia are not in the script")
    out += [f"CERIG, {m + 1}, {sl + 1}, ALL  ! rigid link" for m, sl in model.rigid_links]
    out += [f"D, {c + 1}, ALL, 0" for c in model.clamped]
    if model.planar:
        out.append("! planar arm: the out-of-plane translation of every node is held (not the rotations)")
        out += [f"D, {i + 1}, UZ, 0" for i in range(n_nodes) if i not in model.clamped]
    out += ["FINISH", "/SOLU", "ANTYPE, STATIC"]
    for i, f in enumerate(model.loads):
        if i not in model.clamped:
            out += [f"F, {i + 1}, {_LABELS[d]}, {_num(f[d])}" for d in range(6) if abs(f[d]) > 0.0]
    out += ["SOLVE", "FINISH", "/POST1", "SET, LAST", "PRNSOL, U, COMP", "FINISH"]
    out += ["/SOLU", "ANTYPE, MODAL", "FDELE, ALL, ALL", f"MODOPT, LANB, {int(frequencies)}"]
    out += [f"MXPAND, {int(frequencies)}", "SOLVE", "FINISH", "/POST1", "SET, LIST", "FINISH"]
    out = out[:1] + [f"! note: {n}" for n in notes] + out[1:]
    return "\n".join(out) + "\n", notes
