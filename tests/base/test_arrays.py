"""Where sampled arrays come to rest."""

from __future__ import annotations

import numpy as np

from flexpin.base.arrays import repeats_last_from


def test_repeats_last_from_finds_the_first_sample_of_the_final_rest():
    q = np.array([[0.0, 1.0], [0.5, 1.0], [1.0, 2.0], [1.0, 2.0], [1.0, 2.0]])
    v = np.array([1.0, 1.0, 0.0, 0.0, 0.0])
    assert repeats_last_from(q, v) == 2
    assert repeats_last_from(q, np.array([1.0, 1.0, 0.0, 1e-300, 0.0])) == 4  # any change counts
    assert repeats_last_from(np.ones((3, 2, 2))) == 0  # nothing moves
    assert repeats_last_from(np.arange(4.0)) == 3  # no rest: the last sample alone
