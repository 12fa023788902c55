"""Malformed deployment files, field by field: ``python -m aiotlib evaluate`` either evaluates the
file (status 0) or refuses it with one ``error:`` line (status 2, or 1 for a solver failure), never a
traceback. Every field of a valid file, nested ones included, is replaced in turn by each odd value
(or removed); a handful of whole-file cases follow. About 400 cases, in the test process."""

import copy
import json
import math

import pytest

ODD_VALUES = [None, "abc", -1, 0, 1e300, math.inf, math.nan, [], {}, [1, 2], True, 1.5, -1e-9, 10**30]
REMOVED = object()


def field_paths(node, prefix=()):
    """Every key path of a deployment file; of a list, its first element (devices, counts, region)."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,)
            if key not in ("config", "reported"):  # provenance: read by no evaluation
                yield from field_paths(value, prefix + (key,))
    elif isinstance(node, list) and node:
        yield prefix + (0,)
        yield from field_paths(node[0], prefix + (0,))


def replaced(data, path, value):
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is REMOVED:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


@pytest.fixture(scope="module")
def valid_file(tmp_path_factory):
    from aiotlib.__main__ import main

    path = tmp_path_factory.mktemp("fuzz") / "valid.json"
    assert main(["optimize", "method=grid", "scenario.n_devices=6", "scenario.region_m=8", "profile=tiny",
                 f"output={path}"]) == 0
    return json.loads(path.read_text())


def test_every_mutated_field_is_evaluated_or_refused_in_one_line(valid_file, tmp_path, cli_in_process):
    cases = [(".".join(map(str, p)) + (" removed" if v is REMOVED else f"={v!r}"), json.dumps(replaced(valid_file, p, v)))
             for p in field_paths(valid_file) for v in (*ODD_VALUES, REMOVED)]
    counts = valid_file["activity_counts"]
    cases += [
        ("not JSON", "{"), ("empty", ""), ("a list", "[]"), ("a number", "3"), ("null", "null"),
        ("no devices", json.dumps({**valid_file, "devices": []})),
        ("fewer count rows than devices", json.dumps({**valid_file, "activity_counts": counts[:2]})),
        ("ragged counts", json.dumps({**valid_file, "activity_counts": [c[:3] for c in counts]})),
        ("counts above the window", json.dumps({**valid_file, "activity_counts": [[10**6] * len(c) for c in counts]})),
        ("a device outside the region", json.dumps({**valid_file, "devices": [
            {**valid_file["devices"][0], "x_m": 100.0}, *valid_file["devices"][1:]]})),
    ]
    assert len(cases) > 300
    path = tmp_path / "case.json"
    failures, accepted = [], set()
    for label, text in cases:
        path.write_text(text)
        res = cli_in_process("evaluate", str(path))
        errors = [line for line in res.stderr.splitlines() if line.startswith("error: ")]
        if res.returncode == 0:
            accepted.add(label)
            continue
        if res.returncode not in (1, 2) or len(errors) != 1 or "Traceback" in res.stderr:
            failures.append(f"{label}: status {res.returncode}, stderr {res.stderr[-300:]!r}")
    assert not failures, "\n".join(failures)
    # every other case is refused: a newly accepted odd value (or a newly refused good one) fails here
    assert accepted == ACCEPTED, (f"newly accepted: {sorted(accepted - ACCEPTED)}; "
                                  f"newly refused: {sorted(ACCEPTED - accepted)}")


#: The mutations of the valid file that are still a valid deployment, each for a reason: a FoV, range,
#: decay, position or orientation that is legal (a 1.5 deg FoV, eta = 0: no decay, eta = 1e300: sensing
#: only at the device, a device on the border, any angle); a device that never senses; counts of 0; an
#: optional block removed or emptied (the evaluation simulates without counts, the battery, horizon and
#: schedule take their defaults, method, config and reported are provenance).
ACCEPTED = {
    "sensor.fov_deg=1.5", "sensor.r_max_m=1.5", "sensor.eta_per_m=0", "sensor.eta_per_m=1e+300",
    "sensor.eta_per_m=1.5", "devices.0.x_m=0", "devices.0.x_m=1.5", "devices.0.y_m=0", "devices.0.y_m=1.5",
    "devices.0.orientation_deg=-1", "devices.0.orientation_deg=0", "devices.0.orientation_deg=1.5",
    "devices.0.orientation_deg=-1e-09", "devices.0.duty_cycle=0", "activity_counts removed",
    "activity_counts.0.0=0", "energy removed", "energy.battery_capacity_e_act removed", "horizon_tti removed",
    "schedule={}", "schedule removed", "schedule.t_on_tti removed", "schedule.policy removed", "method='abc'",
    "method removed", "config={}", "config removed", "reported={}", "reported removed",
}


@pytest.mark.parametrize("args", [
    ["--resolution-m", "0"], ["--resolution-m", "-1"], ["--resolution-m", "nan"], ["--resolution-m", "1e-6"],
    ["--resolution-m", "abc"], ["--resolution-m", "100"], ["--seed", "-1"], ["--seed", "abc"], ["--seed", "1e300"],
    ["--precision", "x"], ["--bogus"],
])
def test_odd_evaluate_options_are_refused_in_one_line(valid_file, tmp_path, cli_in_process, args):
    path = tmp_path / "valid.json"
    path.write_text(json.dumps(valid_file))
    res = cli_in_process("evaluate", str(path), *args)
    assert res.returncode == 2, res
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr, res.stderr
