"""replay() of the recorded TUM fr3/cabinet keyframes gives one cabinet within 5 cm of the
truth. The data: SEMMAP_CABINET_DIR, else SEMMAP_DATA_DIR/tum-fr3-cabinet, else
SEMMAP_TEST_DATA_DIR/tum-fr3-cabinet (ctest sets it); skipped with a message when absent."""
import math
import os

import pytest

import semmap


def cabinet_dir():
    if os.environ.get("SEMMAP_CABINET_DIR"):
        return os.environ["SEMMAP_CABINET_DIR"]
    for var in ("SEMMAP_DATA_DIR", "SEMMAP_TEST_DATA_DIR"):
        if os.environ.get(var):
            return os.path.join(os.environ[var], "tum-fr3-cabinet")
    return ""


def test_replay_of_the_cabinet_gives_one_cabinet_at_its_box(client):
    d = cabinet_dir()
    if not os.path.exists(os.path.join(d, "rgb.txt")):
        pytest.skip("recorded cabinet data not found at %r (set SEMMAP_CABINET_DIR)" % d)
    result = semmap.replay(client, d, "cabinet")
    assert result.posted > 50 and result.already_in_session == 0
    objects = client.objects(result.session).objects
    assert [o.class_name for o in objects] == ["cabinet"], objects
    with open(os.path.join(d, "truth_objects.txt")) as f:
        truth = [float(v) for v in f.read().split()[:3]]
    error = math.dist(objects[0].box.centre, truth)
    print("cabinet box centre %.1f cm from the truth" % (error * 100))
    assert error < 0.05
    assert client.nearest(result.session, "cabinet").object.id == objects[0].id
    # Again: every frame is already there, none is posted twice.
    again = semmap.replay(client, d, "cabinet")
    assert again.posted == 0 and again.already_in_session == result.posted
    assert client.session(result.session).frames == result.posted
