"""The bridge's network outputs: UDP both ways, a TCP stream that reconnects, clear errors."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from emberline.cli import main
from ground.links import LinkError, TcpStream, UdpLink, parse_mavlink_spec, parse_tak_spec
from ground.web import WebMap


def test_specs_parse_or_name_what_is_wrong():
    assert parse_mavlink_spec("udpout:127.0.0.1:14550") == ("udpout", ("127.0.0.1", 14550))
    assert parse_tak_spec("tcp://tak.local:8087") == ("tcp", ("tak.local", 8087))
    for bad in ("udp:1.2.3.4:5", "udpout:host", "udpin:h:99999"):
        with pytest.raises(LinkError, match="--mavlink"):
            parse_mavlink_spec(bad)
    with pytest.raises(LinkError, match="--tak"):
        parse_tak_spec("http://x:1")


def test_udpin_answers_whoever_spoke_last():
    link = UdpLink(("127.0.0.1", 0), "in")
    port = link.sock.getsockname()[1]
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.settimeout(5)
    try:
        link.send([b"nobody yet"])  # no peer: nothing sent, nothing raised
        client.sendto(b"hello", ("127.0.0.1", port))
        deadline = time.monotonic() + 5
        got = []
        while not got and time.monotonic() < deadline:
            got = link.poll()
        assert got == [b"hello"]
        link.send([b"answer"])
        assert client.recv(100) == b"answer"
        assert link.counts == {"sent": 1, "received": 1, "send_errors": 0}
    finally:
        client.close()
        link.close()


def test_a_port_in_use_is_a_named_error():
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        with pytest.raises(LinkError, match="cannot bind UDP"):
            UdpLink(taken.getsockname(), "in")
    finally:
        taken.close()


def test_a_tcp_stream_sends_backs_off_while_refused_and_reconnects():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    port = server.getsockname()[1]
    stream = TcpStream(("127.0.0.1", port), max_backoff_s=4.0)
    stream.send([b"lost"], now_s=0.0)  # not listening yet: refused, dropped, retried later
    assert stream.counts["connect_failures"] == 1 and stream.counts["dropped"] == 1
    stream.send([b"still lost"], now_s=0.5)  # backing off: no new attempt before 1 s
    assert stream.counts["connect_failures"] == 1
    server.listen(1)
    received = []

    def accept():
        conn, _ = server.accept()
        conn.settimeout(5)
        data = b""
        while b"two" not in data:
            data += conn.recv(100)
        received.append(data)
        conn.close()

    t = threading.Thread(target=accept)
    t.start()
    stream.send([b"one ", b"two"], now_s=1.5)
    t.join(10)
    assert received == [b"one two"] and stream.counts["sent"] == 2
    stream.close()
    server.close()


def test_ground_with_its_http_port_taken_says_so_in_one_line(tmp_path, capsys):
    web = WebMap("127.0.0.1", 0)
    port = web.url.rsplit(":", 1)[1].strip("/")
    try:
        argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3", "--quiet"]
        assert main([*argv, "--http", f"127.0.0.1:{port}", "--duration", "1"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("emberline ground: error: --http") and "cannot listen" in err
        assert err.count("\n") == 1
        assert main(["swarm", "--inproc", "--ground", "--http", f"127.0.0.1:{port}"]) == 2
        assert "drop --inproc" in capsys.readouterr().err
        assert (
            main(["swarm", "--ground", "--http", f"127.0.0.1:{port}", "--out", str(tmp_path)]) == 2
        )
        assert "cannot listen" in capsys.readouterr().err
        assert main(["swarm", "--geojson", str(tmp_path / "x.geojson"), "--inproc"]) == 2
        assert "add --ground" in capsys.readouterr().err
    finally:
        web.close()


def test_a_tcp_output_never_holds_up_its_caller():
    from ground.links import TcpOutput

    out = TcpOutput(("127.0.0.1", 9), queue_batches=2)
    slow = threading.Event()

    def stuck_send(payloads, now_s):  # a server that takes forever to answer
        slow.wait(5)

    out.stream.send = stuck_send
    t0 = time.monotonic()
    for _ in range(10):
        out.send([b"<event/>"])
    assert time.monotonic() - t0 < 0.5
    assert out.counts["dropped"] >= 7  # the queue holds 2 batches, one is in the writer
    slow.set()
    out.close()
