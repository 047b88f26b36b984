"""The `--address` of a Ray cluster, checked before Ray starts: its form (host:port, ray://host:port,
auto or local), then, for a host and port, a TCP connection with a timeout, so that an address
where nothing listens, a name that does not resolve or a host that never answers ends in seconds
in one line, instead of Ray's own retries and warnings. Ray is not imported here."""

from __future__ import annotations

import re
import socket
import threading

from omniq.errors import ConfigError, OmniqError

PROBE_TIMEOUT_S = 5.0  # a cluster's head answers a TCP connection in milliseconds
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
    answers a TCP connection there (auto and local: nothing to probe; Ray itself says)."""
    target = parse_address(address)
    if target is None:
        return
    outcome: list[BaseException | None] = []

    def connect() -> None:
        try:
            socket.create_connection(target, timeout=timeout).close()
            outcome.append(None)
        except OSError as exc:
            outcome.append(exc)

    probe = threading.Thread(target=connect, daemon=True)  # a name lookup that hangs is left behind
    probe.start()
    probe.join(timeout + 1.0)
    if outcome and outcome[0] is None:
        return
    error = outcome[0] if outcome else None
    if error is None or isinstance(error, TimeoutError):
        why = f"no answer within {timeout:g} s"
    elif isinstance(error, socket.gaierror):
        why = f"the name {target[0]} does not resolve"
    else:
        why = error.strerror or type(error).__name__
    raise OmniqError(
        f"cannot reach a Ray cluster at --address {address}: {why}; check that the head node runs "
        f"(`ray start --head --port {target[1]}` there, `ray status --address {address}` here) and that "
        "no firewall closes the port"
    )
