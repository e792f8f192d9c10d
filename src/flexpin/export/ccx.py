"""The CalculiX input deck of one sample (``arm.inp``) and the reader of its ``.dat`` output.

The deck (Abaqus-style keywords, SI units) holds the nodes, one element set of B31 beams per link with
its ``*BEAM SECTION`` (a solid rectangle or circle, the section's 1-axis along the element's local y),
its material, the clamped base (``*BOUNDARY``), the rigid bodies as point masses (``*MASS``), a static
step with the sample's nodal loads (``*CLOAD``, printing the displacements with ``*NODE PRINT``) and a
frequency step. A rigid link between two flexible links is a stiff, nearly massless beam
(:data:`RIGID_FACTOR`), since CalculiX's ``*RIGID BODY`` ties only the translations of beam nodes. A planar
arm's deck holds the out-of-plane translation (dof 3) of every node but those
of point masses (CalculiX refuses a hold on a beam node that carries a mass element), and no rotation.
"""

from __future__ import annotations

import re

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import ModelError
from flexpin.export.model import DeckModel
from flexpin.export.sections import density, poisson_ratio, solid_section

__all__ = ["ccx_deck", "read_dat"]

FloatArray = NDArray[np.float64]
_ZERO = 1e-12


def _num(x: float) -> str:
    return f"{float(x):.12g}"


def _line(*values: float | int | str) -> str:
    return ", ".join(
        v if isinstance(v, str) else (str(v) if isinstance(v, (int, np.integer)) else _num(v)) for v in values
    )


def _body_notes(model: DeckModel) -> tuple[list[str], list[str]]:
    """``*MASS`` cards of the rigid bodies and the notes of the inertia a point mass cannot carry."""
    cards: list[str] = []
    notes: list[str] = []
    for b, (node, m6) in enumerate(zip(model.body_nodes, model.body_masses, strict=True)):
        mass = float(m6[0, 0])
        rest = np.abs(m6[:3, 3:]).max() + np.abs(m6[3:, 3:]).max()
        if rest > _ZERO * max(1.0, mass):
            notes.append(
                f"rigid body {b} on node {node + 1}: its rotary inertia and centre offset are not in "
                "the deck (CalculiX has no rotary inertia element); only its mass is"
            )
        if mass > 0.0:
            cards += [f"*ELEMENT, TYPE=MASS, ELSET=BODY{b + 1}", f"{len(model.elements) + b + 1}, {node + 1}"]
            cards += [f"*MASS, ELSET=BODY{b + 1}", _num(mass)]
    return cards, notes


def ccx_deck(model: DeckModel, frequencies: int = 6, title: str = "flexpin arm") -> tuple[str, list[str]]:
    """The CalculiX deck of the model.

    Args:
        model: The sample's model (:func:`flexpin.export.deck_model`).
        frequencies: Number of modes of the frequency step.
        title: A comment line at the top.

    Returns:
        (the deck text, notes on what the deck leaves out).

    Raises:
        ModelError: A section is neither a solid rectangle nor a solid circle.
    """
    out = [f"** {title}: whole-arm structure at sample {model.sample}, SI units, FE coordinates"]
    out += ["*NODE, NSET=NALL"] + [_line(i + 1, *p) for i, p in enumerate(model.nodes_m)]
    for name, elements in model.links:
        tag = _tag(name)
        out.append(f"*ELEMENT, TYPE=B31, ELSET=E_{tag}")
        out += [
            _line(int(e) + 1, int(model.elements[e, 0]) + 1, int(model.elements[e, 1]) + 1) for e in elements
        ]
    for name, elements in model.links:
        tag, first = _tag(name), int(elements[0])
        prop = model.properties[first]
        if any(model.properties[int(e)] != prop for e in elements):
            raise ModelError(f"export: link {name}: its elements have different sections")
        shape, dims = solid_section(prop, name)
        n1 = model.element_axes[first][:, 1]
        if np.abs(model.element_axes[elements] - model.element_axes[first]).max() > 1e-9:
            raise ModelError(f"export: link {name}: its elements are not aligned")
        out += [
            f"*MATERIAL, NAME=M_{tag}",
            "*ELASTIC",
            _line(prop.youngs_modulus_pa, poisson_ratio(prop)),
            "*DENSITY",
            _line(density(prop)),
            f"*BEAM SECTION, ELSET=E_{tag}, MATERIAL=M_{tag}, SECTION={shape}",
            _line(*(dims if shape == "RECT" else (dims[0], dims[0]))),
            _line(*n1),
        ]
    cards, notes = _body_notes(model)
    out += cards
    out += _rigid_links(model)
    out.append("*BOUNDARY")
    out += [f"{c + 1}, 1, 6" for c in model.clamped]
    if model.planar:
        out.append("** planar arm: the out-of-plane translation of every node is held (not the rotations),")
        out.append("** except at the nodes of point masses (CalculiX refuses the hold there)")
        free = set(model.clamped) | {
            n for n, m6 in zip(model.body_nodes, model.body_masses, strict=True) if m6[0, 0] > 0
        }
        out += [f"{i + 1}, 3, 3" for i in range(len(model.nodes_m)) if i not in free]
    out += ["*STEP", "*STATIC", "*CLOAD"]
    for i, f in enumerate(model.loads):
        if i in model.clamped:
            continue
        out += [_line(i + 1, d + 1, f[d]) for d in range(6) if abs(f[d]) > 0.0]
    out += ["*NODE PRINT, NSET=NALL", "U", "*END STEP"]
    out += ["*STEP", "*FREQUENCY", str(int(frequencies)), "*END STEP"]
    out = out[:1] + [f"** note: {n}" for n in notes] + out[1:]
    return "\n".join(out) + "\n", notes


#: How much stiffer than the stiffest link a rigid link's beam is (CalculiX's rigid bodies tie only the
#: translations of beam nodes, so a rigid link is a stiff massless beam).
RIGID_FACTOR = 1e4


def _rigid_links(model: DeckModel) -> list[str]:
    """Each rigid link as a stiff, nearly massless B31 beam from its master to its slave node."""
    if not model.rigid_links:
        return []
    stiff = max(model.properties, key=lambda p: p.youngs_modulus_pa * min(p.iy_m4, p.iz_m4))
    shape, dims = solid_section(stiff, "rigid link")
    out = [
        "** rigid links: stiff massless beams (CalculiX's rigid bodies leave beam nodes free to twist)",
        "*MATERIAL, NAME=M_RIGID",
        "*ELASTIC",
        _line(stiff.youngs_modulus_pa * RIGID_FACTOR, poisson_ratio(stiff)),
        "*DENSITY",
        _line(density(stiff) * 1e-9),
    ]
    first = len(model.elements) + len(model.body_nodes) + 1
    for r, (master, slave) in enumerate(model.rigid_links):
        d = model.nodes_m[slave] - model.nodes_m[master]
        x = d / np.linalg.norm(d)
        ref = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
        n1 = np.cross(ref, x)
        n1 /= np.linalg.norm(n1)
        out += [
            f"*ELEMENT, TYPE=B31, ELSET=RIGID{r + 1}",
            _line(first + r, master + 1, slave + 1),
            f"*BEAM SECTION, ELSET=RIGID{r + 1}, MATERIAL=M_RIGID, SECTION={shape}",
            _line(*(dims if shape == "RECT" else (dims[0], dims[0]))),
            _line(*n1),
        ]
    return out


def _tag(name: str) -> str:
    """A link name as a set-name part (letters, digits, underscores)."""
    return re.sub(r"[^A-Za-z0-9_]", "_", name).upper()[:60]


_FLOAT = r"[-+]?\d*\.?\d+(?:[eEdD][-+]?\d+)?"


def read_dat(text: str) -> tuple[dict[int, FloatArray], FloatArray]:
    """The static displacements and the frequencies in a CalculiX ``.dat`` file of :func:`ccx_deck`'s deck.

    Args:
        text: The ``.dat`` file's text.

    Returns:
        (node number (1-based) -> (3,) displacement [m] of the first displacement block (the static
        step; the frequency step's mode shapes follow it), (n_modes,) frequencies [Hz] in mode order).

    Raises:
        ModelError: The text has neither displacements nor eigenvalues.
    """
    blocks: list[dict[int, FloatArray]] = []
    freqs: list[float] = []
    mode = ""
    row = re.compile(rf"^\s*(\d+)\s+({_FLOAT})\s+({_FLOAT})\s+({_FLOAT})(?:\s+({_FLOAT}))?\s*$")
    for line in text.splitlines():
        low = " ".join(line.lower().split())
        if low.startswith("displacements"):
            mode = "u"
            blocks.append({})
            continue
        if low.startswith("e i g e n v a l u e o u t p u t"):
            mode, freqs = "f", []
            continue
        match = row.match(line)
        if match is None:
            if low and (mode == "u" and blocks[-1] or mode == "f" and freqs):
                mode = ""
            continue
        if mode == "u":
            blocks[-1][int(match.group(1))] = np.array([float(match.group(g)) for g in (2, 3, 4)])
        elif mode == "f" and match.group(5) is not None:
            freqs.append(float(match.group(4)))
    if not blocks and not freqs:
        raise ModelError("read_dat: the CalculiX output holds no displacements and no eigenvalues")
    return (blocks[0] if blocks else {}), np.array(freqs)
