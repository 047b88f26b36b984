"""The one exception type that the command line turns into a one-line error and exit code 2."""


class OmniqError(Exception):
    """A user-facing error: bad input, a missing or corrupt file, an unusable model."""


class ConfigError(OmniqError, ValueError):
    """A configuration object got a value it cannot hold; raised by every config's `__post_init__`."""


class PhysicsFailure(OmniqError):
    """The simulation left the physics omniq can trust (non-finite state, a tipped or flying chassis,
    MuJoCo's own instability warnings) at simulated time `sim_time` seconds, for `reason`."""

    def __init__(self, sim_time: float, reason: str) -> None:
        super().__init__(f"physics unstable at t={sim_time:.3f} s: {reason}")
        self.sim_time = float(sim_time)
        self.reason = reason

    def __reduce__(self) -> tuple[type, tuple[float, str]]:
        return type(self), (self.sim_time, self.reason)  # survives a worker process's pickling


def reason_of(exc: BaseException) -> str:
    """What cut a run short, in a few words for a log (never "None"): an omniq error's own message,
    else the exception's type and message."""
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (Ctrl-C)"
    text = " ".join(str(exc).split())[:300]
    if isinstance(exc, OmniqError) and text:
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
