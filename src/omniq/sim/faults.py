"""Faults of the simulated robot: parameters that make it worse than the nominal model.

`Faults` holds them, validated, and parses the command line's ``--fault NAME=VALUE``. Where each acts:

- `floor_friction`, `payload_kg` (at `payload_offset_m`), `wheel_torque_scale` (of wheel `weak_wheel`)
  change the model: `faulted_model` edits the MJCF through `mujoco.MjSpec` before it is compiled
  (`OmniPhysics.load(path, faults=...)`), so masses and inertias are MuJoCo's own;
- `latency_s` delays the twist command in the physics drive (`CommandDelay`, used by `OmniPhysics.step`);
- `sensor_noise_m`, `sensor_noise_deg` perturb what the agent observes (the task layer's observation);
  the goal check, the reward and the logs keep the true state.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, fields

import mujoco
import numpy as np

from omniq.errors import ConfigError
from omniq.inputs import json_number
from omniq.sim.structure import BASE_BODY, WHEEL_ACTUATORS

CHASSIS_RADIUS = 0.15  # m: a payload offset must lie within the chassis disc
PAYLOAD_HALF_SIZE = 0.02  # m: the payload is a small box (a point mass, nearly)
PAYLOAD_HEIGHT = 0.06  # m above the axles: the chassis plate's centre
QUALIFIERS = {"payload_offset_m": "payload_kg", "weak_wheel": "wheel_torque_scale"}  # qualifier -> fault


@dataclass(frozen=True)
class Faults:
    """Faults of the simulated robot; the defaults are the nominal robot. Units: m, deg, kg, s."""

    sensor_noise_m: float = 0.0  # std of Gaussian noise on the observed target distance
    sensor_noise_deg: float = 0.0  # std of Gaussian noise on the observed target angle
    floor_friction: float = 1.0  # sliding friction of the roller-floor contact
    payload_kg: float = 0.0  # extra mass on the chassis
    payload_offset_m: tuple[float, float] = (0.0, 0.0)  # where, in the chassis frame (x forward, y left)
    wheel_torque_scale: float = 1.0  # factor on the torque limit of wheel `weak_wheel`
    weak_wheel: int = 1  # 1..3, as numbered in the model
    latency_s: float = 0.0  # delay from decision to wheels (rounded to the physics timestep)

    def __post_init__(self) -> None:
        offset = tuple(float(v) for v in self.payload_offset_m)
        object.__setattr__(self, "payload_offset_m", offset)
        checks = (
            ("sensor_noise_m", 0 <= self.sensor_noise_m <= 1, "must be between 0 and 1 m"),
            ("sensor_noise_deg", 0 <= self.sensor_noise_deg <= 180, "must be between 0 and 180 deg"),
            ("floor_friction", 0 < self.floor_friction <= 5, "must be in (0, 5]"),
            ("payload_kg", 0 <= self.payload_kg <= 20, "must be between 0 and 20 kg"),
            (
                "payload_offset_m",
                len(offset) == 2 and math.hypot(*offset) <= CHASSIS_RADIUS,
                f"must be X,Y within the chassis ({CHASSIS_RADIUS:g} m from its centre)",
            ),
            ("wheel_torque_scale", 0 < self.wheel_torque_scale <= 1, "must be in (0, 1]"),
            ("weak_wheel", self.weak_wheel in (1, 2, 3), "must be 1, 2 or 3"),
            ("latency_s", 0 <= self.latency_s <= 1, "must be between 0 and 1 s"),
        )
        for name, ok, rule in checks:
            value = getattr(self, name)
            if not ok or (name != "payload_offset_m" and not np.isfinite(value)):
                raise ConfigError(f"fault {name} {rule}, got {value!r}")

    @property
    def nominal(self) -> bool:
        """No fault set: the robot as modelled."""
        return self == Faults()

    @property
    def changes_model(self) -> bool:
        """Whether the compiled model differs from the nominal one (friction, payload, wheel torque)."""
        return self.floor_friction != 1.0 or self.payload_kg > 0 or self.wheel_torque_scale != 1.0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form (every field)."""
        data = asdict(self)
        data["payload_offset_m"] = list(self.payload_offset_m)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, object] | None) -> Faults:
        """Inverse of `to_dict`; None or {} is nominal; ConfigError for an unknown name."""
        data = dict(data or {})
        unknown = sorted(set(data) - {f.name for f in fields(cls)})
        if unknown:
            raise ConfigError(f"unknown fault {unknown[0]!r}")
        for name, value in data.items():  # read from JSON: the kinds first, the ranges in __post_init__
            if name == "payload_offset_m":
                if not isinstance(value, (list, tuple)) or len(value) != 2:
                    raise ConfigError(f"fault payload_offset_m must be a pair [x, y], got {value!r}"[:200])
                data[name] = tuple(float(json_number(v, f"fault {name}")) for v in value)
            else:
                json_number(value, f"fault {name}", integer=name == "weak_wheel")
        return cls(**data)  # type: ignore[arg-type]

    @classmethod
    def parse(cls, items: Iterable[str] | None) -> Faults:
        """Faults from ``NAME=VALUE`` strings (the command line's ``--fault``); ConfigError for an unknown
        name, a value that is not a number, a name given twice or a qualifier without its fault."""
        known = {f.name for f in fields(cls)}
        values: dict[str, object] = {}
        for item in items or ():
            name, sep, text = item.partition("=")
            name = name.strip()
            if name not in known:
                raise ConfigError(
                    f"unknown fault {name!r} (known: {', '.join(sorted(known))}); use NAME=VALUE"
                )
            if not sep or not text.strip():
                raise ConfigError(f"fault {name} needs a value: use {name}=VALUE")
            if name in values:
                raise ConfigError(f"fault {name} given twice")
            values[name] = _parse_value(name, text.strip())
        check_qualifiers(values)
        return cls(**values)  # type: ignore[arg-type]


def check_qualifiers(names: Iterable[str], given: Iterable[str] | None = None) -> None:
    """ConfigError for a qualifier among `names` whose fault is neither among them nor in `given`."""
    names = set(names)
    present = names | set(given or ())
    for qualifier, fault in QUALIFIERS.items():
        if qualifier in names and fault not in present:
            raise ConfigError(f"fault qualifier {qualifier} needs {fault} too")


def _parse_value(name: str, text: str) -> object:
    if name == "weak_wheel" and text not in ("1", "2", "3"):
        raise ConfigError(f"fault weak_wheel must be 1, 2 or 3, got {text!r}")
    try:
        if name == "payload_offset_m":
            x, y = (float(part) for part in text.split(","))
            return (x, y)
        if name == "weak_wheel":
            return int(text)
        return float(text)
    except ValueError:
        form = "X,Y in metres" if name == "payload_offset_m" else "a number"
        raise ConfigError(f"fault {name} must be {form}, got {text!r}") from None


def faulted_model(path: str | os.PathLike[str], faults: Faults) -> tuple[mujoco.MjModel, str]:
    """Compile the MJCF at `path` with the model-changing faults: the sliding friction of every contact
    (each explicit `<pair>`'s, and every colliding geom's so that MuJoCo's max-of-two is the fault's
    value in a model without pairs), the payload as a small non-colliding box on the chassis, and the
    weak wheel's actuator force range. Returns the model and its MJCF text (what an episode log
    attaches, so that a replay shows the faulty robot)."""
    spec = mujoco.MjSpec.from_file(str(path))
    if faults.floor_friction != 1.0:
        for geom in spec.geoms:
            if geom.contype or geom.conaffinity:
                geom.friction[0] = faults.floor_friction
        for pair in spec.pairs:
            pair.friction[0] = faults.floor_friction
            pair.friction[1] = faults.floor_friction  # elliptic cones: both tangential directions
    if faults.payload_kg > 0:
        x, y = faults.payload_offset_m
        spec.body(BASE_BODY).add_geom(
            name="payload",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[PAYLOAD_HALF_SIZE] * 3,
            pos=[x, y, PAYLOAD_HEIGHT + PAYLOAD_HALF_SIZE],
            mass=faults.payload_kg,
            contype=0,
            conaffinity=0,
            group=2,
            rgba=[0.8, 0.6, 0.2, 1.0],
        )
    if faults.wheel_torque_scale != 1.0:
        actuator = spec.actuator(WHEEL_ACTUATORS[faults.weak_wheel - 1])
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = np.asarray(actuator.forcerange) * faults.wheel_torque_scale
    model = spec.compile()
    return model, spec.to_xml()


class CommandDelay:
    """A queue of twist commands: the one applied now is the one given `steps` physics steps ago."""

    def __init__(self, steps: int = 0) -> None:
        self.steps = int(steps)
        self.applied = np.zeros(3)  # the command the drive follows now
        self._queue: deque[tuple[int, np.ndarray]] = deque()  # (release step, twist)
        self._clock = 0

    def push(self, twist: np.ndarray) -> None:
        """A new decision: applied at once without latency, else after `steps` steps."""
        if self.steps == 0:
            self.applied = twist
        else:
            self._queue.append((self._clock + self.steps, twist))

    def steps_to_release(self) -> int:
        """Physics steps until the next queued command applies (a large number when none waits)."""
        return self._queue[0][0] - self._clock if self._queue else 1 << 30

    def releases(self, within: int) -> list[tuple[int, np.ndarray]]:
        """The queued commands that apply within the next `within` steps: (steps from now, twist), in
        order (several at one step apply together, the last one winning, as `advance` applies them)."""
        return [(step - self._clock, twist) for step, twist in self._queue if step - self._clock <= within]

    @property
    def idle(self) -> bool:
        """Nothing waits in the queue."""
        return not self._queue

    def advance(self, steps: int) -> None:
        """`steps` physics steps have passed: apply every command whose time has come."""
        self._clock += steps
        while self._queue and self._queue[0][0] <= self._clock:
            self.applied = self._queue.popleft()[1]

    def reset(self) -> None:
        """Forget every queued command; apply zero."""
        self._queue.clear()
        self.applied = np.zeros(3)
