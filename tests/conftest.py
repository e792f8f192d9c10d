import os

import pytest
from hypothesis import settings

from tests.helpers import EXAMPLES

# CI explores the same examples on every run (a red CI then always means a change of code); developers'
# runs keep exploring new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def seed_files():
    return {"circle": EXAMPLES / "seed_circle.toml", "line": EXAMPLES / "seed_line.toml"}
