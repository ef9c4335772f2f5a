"""pyproject.toml makes a wheel of the package with its two dependencies, offline."""
import os
import re
import subprocess
import sys
import zipfile

import pytest

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def test_the_wheel_holds_the_package_and_names_requests_and_numpy(tmp_path):
    if subprocess.run([sys.executable, "-m", "pip", "--version"],
                      capture_output=True).returncode != 0:
        pytest.skip("pip is not installed for %s (python3-pip)" % sys.executable)
    src = tmp_path / "src"
    # A copy, so that the build leaves nothing in the source tree.
    subprocess.run(["cp", "-r", HERE, str(src)], check=True)
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                          "--no-build-isolation", "--no-index", str(src), "-w",
                          str(tmp_path / "dist")], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    [wheel] = list((tmp_path / "dist").glob("semmap-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        metadata = z.read([n for n in names if n.endswith("METADATA")][0]).decode()
    assert "semmap/client.py" in names and "semmap/replay.py" in names
    requires = sorted(re.match(r"\s*([A-Za-z0-9_.-]+)", line.split(":", 1)[1]).group(1)
                      for line in metadata.splitlines()
                      if line.startswith("Requires-Dist:") and "extra ==" not in line)
    assert requires == ["numpy", "requests"]
