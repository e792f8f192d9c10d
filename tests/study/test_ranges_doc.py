"""docs/study.md states the accepted range of every numeric key, as study/ranges.py checks it."""

from flexpin.study.ranges import INT_RANGES, RANGES
from tests.helpers import ROOT


def test_every_range_is_documented():
    text = (ROOT / "docs" / "study.md").read_text()
    for key, rng in RANGES.items():
        assert f"| `{key}` | {rng.text()} |" in text, key
    for key, irng in INT_RANGES.items():
        assert f"| `{key}` | integer {irng.text()} |" in text, key
