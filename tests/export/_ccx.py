"""Running CalculiX on a deck in a temporary folder (the tests skip where ``ccx`` is missing)."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexpin.export import read_dat

CCX = shutil.which("ccx")
needs_ccx = pytest.mark.skipif(
    CCX is None, reason="CalculiX (ccx) is not installed (Debian: apt-get install -y calculix-ccx)"
)


def run_ccx(text: str, folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """``ccx -i arm`` on the deck in ``folder``: ((n, 3) static node displacements, frequencies [Hz])."""
    assert CCX is not None
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "arm.inp").write_text(text)
    done = subprocess.run([CCX, "-i", "arm"], cwd=folder, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    disp, freqs = read_dat((folder / "arm.dat").read_text())
    return np.array([disp[i] for i in sorted(disp)]), freqs
