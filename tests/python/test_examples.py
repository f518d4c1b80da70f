"""examples/python/: each runs at small size and writes a non-trivial PNG."""
import os
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR

EXAMPLES = os.path.join(SOURCE_DIR, "examples", "python")


@pytest.mark.parametrize("script,args,expect", [
    ("default_study.py", ["40"], "speed_ft_per_s"),
    ("vehicle_design_loop.py", ["60"], "5 % of drivers unstable"),
    ("fit_subjects.py", ["300"], "family"),
])
def test_example_runs(script, args, expect, tmp_path):
    png = tmp_path / "out.png"
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), *args, str(png)],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert expect in p.stdout
    assert png.stat().st_size > 5000
    with open(os.path.join(EXAMPLES, script)) as f:
        assert f.read().startswith("#!/usr/bin/python3")
