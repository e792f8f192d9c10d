"""Every example and seed-study result against its reference (``tests/golden.py``).

The references were written by the code before the package was reorganised; a change meant to move
the numbers regenerates them (``python -m tests.golden``) and says why.
"""

import json

import numpy as np
import pytest

from tests.golden import CASES, GOLDEN, case_result, seed_study_result

#: Relative agreement asked of every array and number (against the array's largest entry).
RTOL = 1e-12


def _compare(got, want, where, rtol):
    if isinstance(want, dict):
        assert set(want) <= set(got), f"{where}: missing {set(want) - set(got)}"
        for key in want:
            _compare(got[key], want[key], f"{where}.{key}", rtol)
    elif isinstance(want, str) or (isinstance(want, list) and want and isinstance(want[0], str)):
        assert got == want, where
    else:
        x, y = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
        assert x.shape == y.shape, f"{where}: shape {x.shape} != {y.shape}"
        scale = max(float(np.abs(y).max(initial=0.0)), 1e-300)
        assert float(np.abs(x - y).max(initial=0.0)) <= rtol * scale, f"{where} differs"


@pytest.mark.parametrize("name", list(CASES))
def test_result_equals_its_reference(name):
    want = json.loads((GOLDEN / f"{name}.json").read_text())
    got = case_result(name)
    residual = want.pop("equilibrium_residual")  # round-off: its size, not its digits
    assert got.pop("equilibrium_residual") < max(10 * residual, 1e-10)
    _compare(got, want, name, RTOL)


@pytest.mark.slow
def test_seed_studies_equal_their_reference():
    """The seed's Figures 3 and 4, point by point.

    One point agrees to 5e-10 only: the length ratio 1.0, where both links have elements of one length
    (to round-off). The earlier code built the second link's element matrices from the first's (equal
    to 12 digits), the present code from its own length; the first arm frequency moves by 5e-10.
    """
    want = json.loads((GOLDEN / "seed_study.json").read_text())
    got = seed_study_result()
    for name, rows in want.items():
        for k, (row, ref) in enumerate(zip(got[name], rows, strict=True)):
            tight = not (name.endswith("ratio") and ref.get("geometry.length_ratio") == 1.0)
            _compare(row, ref, f"{name}[{k}]", RTOL if tight else 1e-9)
