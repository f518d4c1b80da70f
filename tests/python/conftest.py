"""Fixtures of the Python module's tests (run by ctest: tests/CMakeLists.txt, python.*)."""
import os
import subprocess

import pytest

SOURCE_DIR = os.environ.get("DRIVEPOP_SOURCE_DIR",
                            os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BINARY = os.environ.get("DRIVEPOP_BINARY", os.path.join(SOURCE_DIR, "build", "app", "drivepop"))

# A small study that still has axes, replicates and a non-trivial population: 2 x 3 variants x
# 40 drivers x 2 replicates, 20 s windows.
SMALL_TOML = """\
seed = 7

[population]
n = 40

[simulation]
duration_s = 20.0
warmup_s = 5.0
replicates = 2

[[sweep.axis]]
parameter = "vehicle.speed_ft_per_s"
values = [60.0, 80.67]

[[sweep.axis]]
parameter = "vehicle.gain_scale"
values = [0.000726, 0.00145, 0.0025]
"""


@pytest.fixture
def small_toml(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(SMALL_TOML)
    return path


def run_cli(*args):
    """drivepop's command line: (status, stdout, stderr)."""
    p = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True, timeout=600)
    return p.returncode, p.stdout, p.stderr
