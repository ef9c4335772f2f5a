"""The example script built on the client runs against a real semmapd: frames from its own
arrays, then the nearest chair and a goal next to it."""
import os
import subprocess
import sys

EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples")


def test_the_arrays_example_finds_the_chair_and_a_goal(server):
    env = dict(os.environ, SEMMAP_SERVER=server.url)
    env.pop("PYTHONPATH", None)  # it finds the package beside it, as run from the tree
    run = subprocess.run([sys.executable, os.path.join(EXAMPLES, "python_arrays.py"),
                          "arrays-example"], env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "nearest chair: object" in run.stdout, run.stdout
    assert "goal ['1.40', '0.00', '0.00']" in run.stdout, run.stdout
