"""The `--address` of a Ray cluster, checked before Ray starts: its form (host:port, ray://host:port,
auto or local), then, for a host and port, a TCP connection with a timeout, so that an address
where nothing listens, a name that does not resolve or a host that never answers ends in seconds
in one line, instead of Ray's own retries and warnings. Ray is not imported here."""

from __future__ import annotations

import os
import re
import socket
import threading

from omniq.errors import ConfigError, OmniqError

PROBE_TIMEOUT_S = 5.0  # a cluster's head answers a TCP connection in milliseconds
# HTTP/2's client preface and an empty SETTINGS frame: a gRPC server (Ray's GCS, Ray Client's server)
# answers with its own SETTINGS frame at once; what answers nothing, or otherwise, is no Ray head node
_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
_SETTINGS = 4  # the frame type, byte 3 of a frame's header
RAY_LOGS = "/tmp/ray/session_latest/logs"  # where Ray writes its own log lines (none reach the terminal)
_HOST = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?)$")
_KEYWORDS = ("auto", "local")  # the cluster `ray start` runs on this machine; a new private one
_FORMS = "host:port (e.g. 10.0.0.5:6379), ray://host:port (Ray Client, port 10001), or auto"


def parse_address(address: str) -> tuple[str, int] | None:
    """The host and port of `address`, None for auto or local; ConfigError (one line) for anything else."""
    text = address.strip()
    if text in _KEYWORDS:
        return None
    rest = text.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or not 1 <= int(port) <= 65535 or not _HOST.match(host):
        raise ConfigError(f"--address {address!r} is not a Ray address; give {_FORMS}"[:300])
    return host.strip("[]"), int(port)


def check_reachable(address: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """OmniqError, within about `timeout` seconds, naming `address` and what to check, when nothing
    answers a TCP connection there, or what answers does not speak gRPC as a Ray head node does (a port
    where something else listens: Ray itself retries for minutes). auto and local: nothing to probe."""
    target = parse_address(address)
    if target is None:
        return
    outcome: list[BaseException | bytes] = []
    connected: list[bool] = []

    def connect() -> None:
        try:
            with socket.create_connection(target, timeout=timeout) as connection:
                connected.append(True)
                if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
                    outcome.append(bytes([0, 0, 0, _SETTINGS]))  # TLS: the preface is not ours to send
                    return
                connection.sendall(_PREFACE)
                outcome.append(connection.recv(9))
        except OSError as exc:
            outcome.append(exc)

    probe = threading.Thread(target=connect, daemon=True)  # a name lookup that hangs is left behind
    probe.start()
    probe.join(timeout + 1.0)
    answer = outcome[0] if outcome else None
    if isinstance(answer, bytes) and len(answer) >= 4 and answer[3] == _SETTINGS:
        return
    check = (
        f"check that the head node runs (`ray start --head --port {target[1]}` there, `ray status --address "
        f"{address}` here) and that no firewall closes the port"
    )
    if connected:  # something listens, and answered otherwise, or not in time
        raise OmniqError(
            f"something listens at --address {address}, but it does not answer as a Ray head node (gRPC) "
            f"within {timeout:g} s; check the host and the port (the head's GCS port, 6379 unless `ray start "
            "--port` said otherwise; ray://: the Ray Client port, 10001)"
        )
    if answer is None:
        why = f"no answer within {timeout:g} s"
    elif isinstance(answer, socket.gaierror):
        why = f"the name {target[0]} does not resolve"
    else:
        why = answer.strerror or type(answer).__name__
    raise OmniqError(f"cannot reach a Ray cluster at --address {address}: {why}; {check}")
