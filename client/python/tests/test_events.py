"""The event stream as a generator, resuming with Last-Event-ID across a server restart."""
import queue
import threading

import numpy as np

import semmap
import scene


def test_events_follow_frames_and_resume_after_a_restart(own_server):
    own_server.start()
    c = semmap.Client(own_server.url, timeout_s=60)
    s = c.create_session("events", **scene.SPEC)
    listener = semmap.Client(own_server.url, backoff_initial_s=0.05, backoff_max_s=0.25)
    got, connected = queue.Queue(), queue.Queue()
    stream = listener.events(s.id, max_reconnects=400, on_connect=lambda: connected.put(True))

    def listen():
        try:
            for event in stream:
                got.put(event)
                if event.type == "frame" and event.data["sequence"] == 2:
                    return
        except Exception as e:  # handed to the test
            got.put(e)

    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    assert connected.get(timeout=60)

    def post(stamp):
        return c.post_frame(s, stamp, intrinsics=scene.K, depth=scene.depth_m(),
                            colour=scene.colour(), transforms=[scene.ROBOT, scene.CAMERA],
                            instances=[semmap.Instance("chair", mask=scene.board_mask())])

    def wait_for(kind, sequence):
        seen = []
        for _ in range(100):
            event = got.get(timeout=60)
            assert not isinstance(event, Exception), event
            seen.append(event)
            if event.type == kind and event.data.get("sequence") == sequence:
                return seen
        raise AssertionError("no %s event of frame %d in %s" % (kind, sequence, seen))

    post(0.0)
    first = wait_for("frame", 1)
    assert all(isinstance(e, semmap.Event) and e.id for e in first)
    assert first[-1].data["detections"][0]["class"] == "chair"
    ids = [int(e.id) for e in first]
    assert ids == sorted(ids)
    more = wait_for("objects", 1)
    assert isinstance(more[-1].data["objects"], list)  # no object yet after one frame

    # The server stops (the stream ends) and starts again on the same port and data.
    assert own_server.stop() == 0
    own_server.start()
    assert connected.get(timeout=120)
    post(1.0)
    after = wait_for("frame", 2)
    # The generator resumed after the last id it had: the new ids are larger.
    assert all(int(e.id) > ids[-1] for e in after)
    thread.join(30)
    assert not thread.is_alive()
    stream.close()
    assert np.isfinite(scene.depth_m()).all()


def test_a_deleted_session_ends_the_stream(server):
    c = semmap.Client(server.url)
    s = c.create_session("events-deleted")
    connected = threading.Event()
    events = []

    def listen():
        for event in c2.events(s.id, on_connect=connected.set):
            events.append(event)

    c2 = semmap.Client(server.url)
    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    assert connected.wait(60)
    c.delete_session(s)
    thread.join(60)
    assert not thread.is_alive()
    assert events and events[-1].type == "deleted" and events[-1].data["session"] == s.id
