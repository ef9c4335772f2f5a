"""Retries follow the C++ client's rule: idempotent calls are repeated; a POST is repeated only
when the server answered 503 or no connection was made, never when its answer was lost.

A stand-in HTTP server on 127.0.0.1 counts the requests and answers as each test asks."""
import http.server
import json
import socket
import threading

import numpy as np
import pytest

import semmap
import scene


class Counting(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def handle_one_request(self):
        # Read the request line, headers and body, then act as the server's mode says.
        self.raw_requestline = self.rfile.readline(65537)
        if not self.raw_requestline:
            self.close_connection = True
            return
        if not self.parse_request():
            return
        length = int(self.headers.get("Content-Length", 0))
        if length:
            self.rfile.read(length)
        srv = self.server
        with srv.lock:
            srv.count += 1
            n = srv.count
        mode = srv.mode(n)
        if mode == "drop":  # took the request, answer lost
            self.close_connection = True
            self.connection.shutdown(socket.SHUT_RDWR)
            return
        if mode == "503":
            body = json.dumps({"error": {"code": "unavailable", "message": "queue full"}})
            self.send_response(503)
            self.send_header("Retry-After", "0")
        else:
            body = json.dumps({"status": "ok"}) if self.command == "GET" else json.dumps(
                {"sequence": 1, "stamp": 0.0, "detections": [], "objects": 0,
                 "fusion": {"observed_cells": 0, "decayed_cells": 0, "pruned_cells": 0,
                            "cells": 0},
                 "T_map_sensor": {"translation": [0, 0, 0], "rotation": [0, 0, 0, 1]},
                 "times_ms": {"total": 1.0}})
            self.send_response(200 if self.command == "GET" else 201)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body.encode())

    def log_message(self, *args):
        pass


@pytest.fixture
def standin():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Counting)
    srv.lock, srv.count, srv.mode = threading.Lock(), 0, lambda n: "ok"
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()
    thread.join(10)


def client_of(srv, attempts=4):
    return semmap.Client("http://127.0.0.1:%d" % srv.server_address[1], max_attempts=attempts,
                         backoff_initial_s=0.01, backoff_max_s=0.05, timeout_s=10)


def post(c):
    return c.post_frame("0123456789ab", 0.0, intrinsics=scene.K, depth=scene.depth_m(),
                        instances=[])


def test_a_frame_whose_answer_was_lost_is_not_posted_again(standin):
    standin.mode = lambda n: "drop"
    with pytest.raises(semmap.TransportError):
        post(client_of(standin))
    assert standin.count == 1


def test_an_idempotent_call_whose_answer_was_lost_is_repeated(standin):
    standin.mode = lambda n: "drop"
    with pytest.raises(semmap.TransportError):
        client_of(standin, attempts=3).health()
    assert standin.count == 3
    standin.count, standin.mode = 0, (lambda n: "drop" if n == 1 else "ok")
    assert client_of(standin).health() is True
    assert standin.count == 2


def test_a_frame_refused_with_503_is_posted_again(standin):
    standin.mode = lambda n: "503" if n < 3 else "ok"
    answer = post(client_of(standin))
    assert answer.sequence == 1 and standin.count == 3
    standin.count, standin.mode = 0, (lambda n: "503")
    with pytest.raises(semmap.Unavailable) as e:
        post(client_of(standin, attempts=2))
    assert e.value.status == 503 and e.value.code == "unavailable" and e.value.retry_after == 0
    assert standin.count == 2


def test_a_frame_that_could_not_connect_is_posted_again():
    # A port nobody listens on: nothing was sent, so every attempt is made.
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    c = semmap.Client("http://127.0.0.1:%d" % port, max_attempts=3, backoff_initial_s=0.01)
    calls = []
    original = c._http.request

    def counting(*a, **k):
        calls.append(a[0])
        return original(*a, **k)

    c._http.request = counting
    with pytest.raises(semmap.TransportError):
        post(c)
    assert calls == ["POST"] * 3
    assert np.isfinite(scene.depth_m()).all()


def test_the_next_server_is_tried_when_one_refuses_the_connection(standin):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        gone = s.getsockname()[1]
    live = standin.server_address[1]
    c = semmap.Client("http://127.0.0.1:%d,http://127.0.0.1:%d" % (gone, live), max_attempts=3,
                      backoff_initial_s=0.01)
    # A frame too: a refused connection took nothing.
    assert post(c).sequence == 1
    assert standin.count == 1 and c.server == "http://127.0.0.1:%d" % live
    assert c.health() is True and standin.count == 2
    with pytest.raises(ValueError):
        semmap.Client("http://127.0.0.1:1,ftp://host")
