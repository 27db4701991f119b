"""The example of docs/python.md (python/examples/tour.py) runs and says what the page says."""
import os
import re
import subprocess
import sys

from conftest import REPO


def test_tour(tmp_path):
    result = subprocess.run([sys.executable, os.path.join(REPO, "python", "examples", "tour.py"),
                             str(tmp_path)], capture_output=True, text=True, check=True)
    assert (tmp_path / "tour.png").stat().st_size > 10000
    assert (tmp_path / "curve2d.yaml").is_file()
    accuracy = dict(re.findall(r"^(al-dmp|dmp): .* (\d+\.\d) %$", result.stdout, re.M))
    assert float(accuracy["al-dmp"]) >= 95.0
    assert float(accuracy["dmp"]) < float(accuracy["al-dmp"])
    assert "stepper: finished" in result.stdout
