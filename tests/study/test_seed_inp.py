import numpy as np
import pytest

from flexpin.base.fourier import resample
from flexpin.errors import StudyError
from flexpin.study.seed_inp import read_seed_inp, write_seed_inp


def _circle(n):
    t = np.arange(n) * 0.1 / n
    w = 2 * np.pi * 10
    p = np.stack([0.396 + 0.1 * np.cos(w * t), 0.059 + 0.1 * np.sin(w * t), 0 * t], axis=1)
    v = np.stack([-0.1 * w * np.sin(w * t), 0.1 * w * np.cos(w * t), 0 * t], axis=1)
    a = np.stack([-0.1 * w**2 * np.cos(w * t), -0.1 * w**2 * np.sin(w * t), 0 * t], axis=1)
    f = -50 * v / np.linalg.norm(v, axis=1)[:, None]
    return t, p, v, a, f


def test_round_trip_keeps_the_samples(tmp_path):
    t, p, v, a, f = _circle(32)
    write_seed_inp(tmp_path / "M2L.INP", t, p, v, a, f)
    text = (tmp_path / "M2L.INP").read_text().splitlines()
    assert text[0] == "32, 4"
    assert text[2].startswith("3, 0.496, 0, -394.78")  # the paper's File 1, first step
    got = read_seed_inp(tmp_path / "M2L.INP")
    assert got.period_s == pytest.approx(0.1, rel=1e-9)
    np.testing.assert_allclose(got.position_m, p, atol=1e-11)
    np.testing.assert_allclose(got.acceleration_m_s2, a, atol=1e-9)
    np.testing.assert_allclose(got.payload_force_n, f, atol=1e-9)


def test_fourier_resampling_is_exact_for_the_circle():
    _, p, _, _, _ = _circle(32)
    _, p_fine, _, _, _ = _circle(256)
    np.testing.assert_allclose(resample(p, 256), p_fine, atol=1e-13)
    np.testing.assert_allclose(resample(p_fine, 32), p, atol=1e-13)


def test_a_malformed_line_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.INP"
    bad.write_text("4, 2\n1, T=0\n3, 0.4, 0, 0\n1, x\n" + "2, T=1\n3, 0, 0, 0\n1, 0\n" * 3)
    with pytest.raises(StudyError, match=r"bad.INP:4"):
        read_seed_inp(bad)
    with pytest.raises(StudyError, match="missing.INP. does not exist"):
        read_seed_inp(tmp_path / "missing.INP")
