"""Deployment files: the JSON contract between methods, the CLI and users.

A deployment file is one JSON object::

    {
      "region_m": [20, 20],                                   # square region, metres
      "sensor": {"fov_deg": 60, "r_max_m": 3, "eta_per_m": 1},
      "window_tti": 1000,                                     # W = t_ev / tau
      "devices": [{"x_m": 1.5, "y_m": 2.0, "orientation_deg": 45, "duty_cycle": 0.1}, ...],
      "activity_counts": [[100, 98, ...], ...],               # optional, N x K ints
      "energy": {"harvest_probability": 0.1, "f_max": 0.1,
                 "battery_capacity_e_act": 10},               # optional; needed to simulate
      "horizon_tti": 10000,                                   # optional; default 10 windows
      "schedule": {"t_on_tti": 1},                            # optional static-pattern settings
      "method": "grid", "config": {...}, "reported": {...}    # optional provenance
    }

Unknown or missing keys, wrong shapes, devices outside the region, NaNs and duty cycles above
``energy.f_max`` are rejected with a :class:`~aiotlib.errors.ConfigError` naming the field, on
reading (:func:`load_deployment`) and on writing (:func:`save_deployment`) alike.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from aiotlib.errors import ConfigError, check_memory
from aiotlib.model.coverage import Layout
from aiotlib.model.energy import EnergyModel, check_t_on_tti
from aiotlib.model.geometry import Sensor

REQUIRED_KEYS = ("region_m", "sensor", "window_tti", "devices")
OPTIONAL_KEYS = ("activity_counts", "energy", "horizon_tti", "schedule", "method", "config", "reported")
SENSOR_KEYS = ("fov_deg", "r_max_m", "eta_per_m")
DEVICE_KEYS = ("x_m", "y_m", "orientation_deg", "duty_cycle")
ENERGY_KEYS = ("harvest_probability", "f_max", "battery_capacity_e_act")
SCHEDULE_KEYS = ("t_on_tti", "policy")
#: ``static``: the periodic (t_on, t_off) pattern at ``duty_cycle`` (paper Sec. IV-A); ``deferred``: the same
#: pattern, a request refused for lack of energy served as soon as the battery allows; ``energy_greedy``:
#: ask in every TTI, so a device senses as soon as its battery holds E_act (aiotlib.methods.decay_greedy).
SCHEDULE_POLICIES = ("static", "deferred", "energy_greedy")


@dataclass
class Deployment:
    """A deployment: where the devices are, which way they look, and how often they sense.

    Attributes:
        region_m: side L of the square region, metres.
        sensor: shared sensing model.
        window_tti: event window W in TTIs.
        x_m, y_m, orientation_deg, duty_cycle: per-device arrays of shape ``(N,)``.
        activity_counts: optional ``n_j(w)``, int array of shape ``(N, K)``.
        energy: optional energy model (needed to simulate a schedule).
        horizon_tti: horizon T in TTIs used when simulating.
        t_on_tti: burst length of the static periodic pattern used when simulating.
        schedule_policy: ``static`` (periodic pattern at ``duty_cycle``), ``deferred`` (the same
            pattern, a request the battery refuses served in the first later TTI that can pay for
            it) or ``energy_greedy`` (ask every TTI; sensing is then limited by the battery alone,
            so the realised duty cycle is at most ``f_max`` and ``duty_cycle`` records that nominal
            rate).
        method, config, reported: free-form provenance written by the optimisers.
    """

    region_m: float
    sensor: Sensor
    window_tti: int
    x_m: np.ndarray
    y_m: np.ndarray
    orientation_deg: np.ndarray
    duty_cycle: np.ndarray
    activity_counts: np.ndarray | None = None
    energy: EnergyModel | None = None
    horizon_tti: int | None = None
    t_on_tti: int = 1
    schedule_policy: str = "static"
    method: str | None = None
    config: dict[str, Any] | None = None
    reported: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Shapes only, cheap enough for every deployment a method builds: the per-device arrays
        are 1-D with one length N >= 1, and ``activity_counts`` is ``(N, K)``. The values are
        checked where a file is written (:func:`save_deployment`) or read (:func:`load_deployment`)."""
        n = np.shape(self.x_m)
        for name in DEVICE_KEYS:
            shape = np.shape(getattr(self, name))
            if len(shape) != 1 or shape[0] < 1:
                raise ConfigError(f"Deployment.{name} must be a non-empty 1-D array (one entry per device), "
                                  f"got shape {shape}")
            if shape != n:
                raise ConfigError(f"Deployment.{name} has shape {shape}, but x_m has {n}: one entry per device")
        if self.activity_counts is not None:
            shape = np.shape(self.activity_counts)
            if len(shape) != 2 or shape[0] != n[0] or shape[1] < 1:
                raise ConfigError(f"Deployment.activity_counts must have shape (N={n[0]}, K >= 1), got {shape}")

    @property
    def n_devices(self) -> int:
        return int(self.x_m.shape[0])

    @property
    def layout(self) -> Layout:
        return Layout(self.x_m, self.y_m, self.orientation_deg, self.sensor)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict in the file format above."""
        out: dict[str, Any] = {
            "region_m": [float(self.region_m), float(self.region_m)],
            "sensor": {
                "fov_deg": float(self.sensor.fov_deg),
                "r_max_m": float(self.sensor.r_max_m),
                "eta_per_m": float(self.sensor.eta_per_m),
            },
            "window_tti": int(self.window_tti),
            "devices": [
                {"x_m": float(x), "y_m": float(y), "orientation_deg": float(o), "duty_cycle": float(d)}
                for x, y, o, d in zip(self.x_m, self.y_m, self.orientation_deg, self.duty_cycle)
            ],
        }
        if self.activity_counts is not None:
            out["activity_counts"] = np.asarray(self.activity_counts, dtype=np.int64).tolist()
        if self.energy is not None:
            out["energy"] = {
                "harvest_probability": self.energy.harvest_probability,
                "f_max": self.energy.f_max,
                "battery_capacity_e_act": self.energy.battery_capacity_e_act,
            }
        if self.horizon_tti is not None:
            out["horizon_tti"] = int(self.horizon_tti)
        out["schedule"] = {"t_on_tti": int(self.t_on_tti), "policy": self.schedule_policy}
        if self.method is not None:
            out["method"] = self.method
        if self.config is not None:
            out["config"] = self.config
        if self.reported:
            out["reported"] = self.reported
        return out


def _number(value: Any, name: str, *, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if isinstance(value, int) and abs(value) > 2**53:  # beyond float's exact integers (and math.isfinite's range)
        raise ConfigError(f"{name} is too large ({len(str(abs(value)))} digits)")
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    if integer and float(value) != int(value):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    return float(value)


def _keys(obj: Any, name: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(obj, dict):
        raise ConfigError(f"{name} must be a JSON object")
    unknown = sorted(set(obj) - set(required) - set(optional))
    if unknown:
        raise ConfigError(f"{name} has unknown key(s) {unknown}; allowed: {list(required + optional)}")
    missing = [k for k in required if k not in obj]
    if missing:
        raise ConfigError(f"{name} is missing key(s) {missing}")
    return obj


def deployment_from_dict(data: Any) -> Deployment:
    """Validate a parsed deployment file and build a :class:`Deployment`."""
    _keys(data, "deployment", REQUIRED_KEYS, OPTIONAL_KEYS)
    region = data["region_m"]
    if not isinstance(region, list) or len(region) != 2:
        raise ConfigError(f"region_m must be a list [L, L] of two numbers, got {region!r}")
    lx, ly = (_number(v, f"region_m[{i}]") for i, v in enumerate(region))
    if lx != ly or lx <= 0:
        raise ConfigError(f"region_m must be a positive square [L, L], got {region!r}")
    s = _keys(data["sensor"], "sensor", SENSOR_KEYS)
    sensor = Sensor(*(_number(s[k], f"sensor.{k}") for k in SENSOR_KEYS))
    from aiotlib.config import MAX_HORIZON_TTI, MAX_WINDOW_TTI

    window = _number(data["window_tti"], "window_tti", integer=True)
    if window < 1:
        raise ConfigError(f"window_tti={int(window)} must be >= 1")
    if window > MAX_WINDOW_TTI:
        raise ConfigError(f"window_tti={window:.6g} is more than the {MAX_WINDOW_TTI:.0e} TTIs this library handles")
    devices = data["devices"]
    if not isinstance(devices, list) or not devices:
        raise ConfigError("devices must be a non-empty list of {x_m, y_m, orientation_deg, duty_cycle}")
    cols: dict[str, list[float]] = {k: [] for k in DEVICE_KEYS}
    for j, dev in enumerate(devices):
        _keys(dev, f"devices[{j}]", DEVICE_KEYS)
        for k in DEVICE_KEYS:
            cols[k].append(_number(dev[k], f"devices[{j}].{k}"))
        x, y, d = cols["x_m"][-1], cols["y_m"][-1], cols["duty_cycle"][-1]
        if not (0.0 <= x <= lx and 0.0 <= y <= ly):
            raise ConfigError(f"devices[{j}] at ({x}, {y}) is outside the region [0, {lx}] x [0, {ly}]")
        if not 0.0 <= d <= 1.0:
            raise ConfigError(f"devices[{j}].duty_cycle={d} is outside [0, 1]")
        if not -360.0 <= cols["orientation_deg"][-1] <= 360.0:  # 1e300 mod 360 would be rounding noise
            raise ConfigError(f"devices[{j}].orientation_deg={cols['orientation_deg'][-1]} is outside [-360, 360]")
    n = len(devices)
    energy = None
    if "energy" in data:
        e = _keys(data["energy"], "energy", ("harvest_probability", "f_max"), ("battery_capacity_e_act",))
        values = {name: _number(value, f"energy.{name}") for name, value in e.items()}  # keys checked by _keys
        try:
            energy = EnergyModel(**values)
        except ConfigError as exc:  # "f_max=2.0 is outside ..." -> "energy.f_max=2.0 is outside ..."
            raise ConfigError(f"energy.{exc}" if str(exc).split("=", 1)[0] in values else f"energy: {exc}") from None
        worst = int(np.argmax(cols["duty_cycle"]))
        if cols["duty_cycle"][worst] > energy.f_max * (1 + 1e-12):
            raise ConfigError(
                f"devices[{worst}].duty_cycle={cols['duty_cycle'][worst]} exceeds energy.f_max={energy.f_max}"
            )
    counts = None
    if "activity_counts" in data:
        raw = data["activity_counts"]
        if not isinstance(raw, list) or len(raw) != n:
            raise ConfigError(f"activity_counts must be a list of N={n} rows (one per device)")
        # at most W sensing TTIs per window, and (with an energy block) at most what a full battery
        # plus a harvest in every TTI can pay for: E_max + W E_H / E_act = E_max + W f_max / lambda
        # (eq. 5); a hard bound, since a window's activity is not bounded by the mean rate f_max
        most, why = int(window), f" (window_tti={int(window)})"
        if energy is not None:
            per_harvest = energy.harvest_e_act
            q_act, q_harvest = energy.quanta  # exact: E_H / E_act = q_harvest / q_act
            paid = (energy.capacity_quanta + int(window) * q_harvest) // q_act
            if paid < most:
                most, why = paid, (f" (a full battery, energy.battery_capacity_e_act={energy.battery_capacity_e_act:g}, "
                                   f"plus a harvest of f_max / harvest_probability = {per_harvest:g} E_act in every "
                                   f"one of the window's {int(window)} TTIs)")
        k = None
        for j, row in enumerate(raw):
            if not isinstance(row, list) or not row:
                raise ConfigError(f"activity_counts[{j}] must be a non-empty list of integers")
            if k is None:
                k = len(row)
            elif len(row) != k:
                raise ConfigError(f"activity_counts[{j}] has {len(row)} windows, but activity_counts[0] has {k}: "
                                  f"every row needs the same number K of windows")
            for w, c in enumerate(row):
                v = _number(c, f"activity_counts[{j}][{w}]", integer=True)
                if not 0 <= v <= most:
                    raise ConfigError(f"activity_counts[{j}][{w}]={int(v)} is outside [0, {most}]{why}")
        counts = np.asarray(raw, dtype=np.int64)
    horizon = None
    if "horizon_tti" in data:
        horizon = int(_number(data["horizon_tti"], "horizon_tti", integer=True))
        if horizon > MAX_HORIZON_TTI:
            raise ConfigError(f"horizon_tti={horizon:.6g} is more than the {MAX_HORIZON_TTI:.0e} TTIs this library handles")
        if horizon < window:
            raise ConfigError(f"horizon_tti={horizon} is shorter than one window (window_tti={int(window)})")
        if counts is not None and counts.shape[1] != horizon // window:
            raise ConfigError(f"activity_counts has K={counts.shape[1]} windows, but horizon_tti={horizon} holds "
                              f"{horizon // int(window)} windows of window_tti={int(window)}")
    t_on = 1
    policy = "static"
    if "schedule" in data:
        sch = _keys(data["schedule"], "schedule", (), SCHEDULE_KEYS)
        t_on = int(_number(sch.get("t_on_tti", 1), "schedule.t_on_tti", integer=True))
        check_t_on_tti(t_on, "schedule.t_on_tti")
        policy = sch.get("policy", "static")
        if policy not in SCHEDULE_POLICIES:
            raise ConfigError(f"schedule.policy={policy!r} must be one of {list(SCHEDULE_POLICIES)}")
    for key, kind, label in (("reported", dict, "a JSON object"), ("config", dict, "a JSON object"),
                             ("method", str, "a string")):
        if key in data and not isinstance(data[key], kind):
            raise ConfigError(f"{key} must be {label}")
    return Deployment(
        region_m=lx,
        sensor=sensor,
        window_tti=int(window),
        x_m=np.asarray(cols["x_m"]),
        y_m=np.asarray(cols["y_m"]),
        orientation_deg=np.asarray(cols["orientation_deg"]),
        duty_cycle=np.asarray(cols["duty_cycle"]),
        activity_counts=counts,
        energy=energy,
        horizon_tti=horizon,
        t_on_tti=t_on,
        schedule_policy=policy,
        method=data.get("method"),
        config=data.get("config"),
        reported=dict(data.get("reported", {})),
    )


def load_deployment(path: str | os.PathLike[str]) -> Deployment:
    """Read and validate a deployment file; errors name the file and the field."""
    p = Path(path)
    if p.exists() and not p.is_file():  # a folder, /dev/zero, a FIFO: nothing to read to its end
        raise ConfigError(f"deployment file {p} is not a regular file")
    if p.is_file():  # json holds a file's text as Python objects: about 16 bytes per character at most
        check_memory(16 * p.stat().st_size, f"deployment file {p} has {p.stat().st_size:,} bytes",
                     "a deployment file holds N devices and N x K activity counts")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read deployment file {p}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p} is not UTF-8 text (byte {exc.start}): not a deployment file") from None
    try:
        # NaN / Infinity become float NaN / inf, which the field checks then reject by name
        data = json.loads(text, parse_constant=_parse_constant, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p} is not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise ConfigError(f"{p} is nested too deeply to be a deployment file") from None
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None
    except ValueError as exc:  # e.g. Python's 4,300-digit limit on integer literals
        raise ConfigError(f"{p} is not a deployment file: {str(exc).split(';')[0]}") from None
    try:
        return deployment_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def _parse_constant(name: str) -> float:
    return float(name)  # 'NaN', 'Infinity', '-Infinity'


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ConfigError(f"key {key!r} appears twice in one JSON object")
        out[key] = value
    return out


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_target(path: str | os.PathLike[str]) -> Path:
    """The file an atomic write of ``path`` creates or replaces: ``path``, or the file a symbolic link
    there points to (the link stays a link). Raises ConfigError for a folder, or for an existing
    file that is not a regular one (``/dev/null``, a FIFO, a socket), which a rename would replace."""
    p = Path(path)
    if p.is_symlink():
        p = Path(os.path.realpath(p))
    if p.is_dir():
        raise ConfigError(f"{os.fspath(path)!r} is a folder; give a file name")
    if p.exists() and not p.is_file():
        raise ConfigError(f"{os.fspath(path)!r} exists and is not a regular file (a device, a FIFO or a socket); "
                          f"writing it atomically would replace it, so give a file name")
    return p


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename), with the
    permissions ``open`` would give a new file (``0666`` less the umask); through a symbolic link, to
    the file it points to, and never over a device or FIFO (:func:`write_target`)."""
    p = write_target(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's file is private (0600); a written file follows the umask
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_deployment(dep: Deployment, path: str | os.PathLike[str]) -> None:
    """Write a deployment file atomically, after checking it as :func:`load_deployment` will: a
    deployment that would not load back (a device outside the region, a duty cycle above
    ``energy.f_max``, counts that do not fit the horizon, ...) raises a ConfigError naming the
    field, and nothing is written."""
    try:
        text = json.dumps(dep.to_dict(), indent=1, allow_nan=False) + "\n"
    except ValueError:
        raise ConfigError(f"cannot save {path}: the deployment holds NaN or inf values") from None
    try:
        deployment_from_dict(json.loads(text))
    except ConfigError as exc:
        raise ConfigError(f"cannot save {path}: {exc}") from None
    atomic_write_text(path, text)
