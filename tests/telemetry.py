"""A telemetry reader nobody on the project wrote the client of: the
`eclipse-zenoh` package (PyPI) subscribes to `fc/<mission>/telemetry/*`
and checks what the agents published against the run's own files.

usage: python telemetry.py LISTEN_ENDPOINT MISSION

1. Opens a Zenoh session in peer mode, listening on LISTEN_ENDPOINT (the
   launcher's `--zenoh-connect` makes every process connect to it),
   multicast scouting off, and subscribes.
2. Prints `ready` on stdout once the subscriber is declared.
3. Collects samples until a line arrives on stdin: the run directory.
4. Prints one JSON object: counts, and every mismatch found between the
   samples and the run's trajectory.csv (position and velocity at the
   same simulated time) and steps.csv (group and heading of the step).
"""
import bisect
import csv
import json
import os
import sys
import threading

import zenoh


def main(endpoint, mission):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    lock = threading.Lock()
    samples = []
    bad_keys = []

    def on_sample(sample):
        key = str(sample.key_expr)
        try:
            msg = json.loads(sample.payload.to_bytes())
        except ValueError:
            bad_keys.append(key)
            return
        with lock:
            samples.append((key, msg))

    with zenoh.open(conf) as session:
        session.declare_subscriber(f"fc/{mission}/telemetry/*", on_sample)
        print("ready", flush=True)
        run_dir = sys.stdin.readline().strip()
    with lock:
        got = list(samples)
    print(json.dumps(check(got, bad_keys, mission, run_dir)))


KEYS = ("x", "y", "z", "vx", "vy", "vz")


def check(samples, bad_keys, mission, run_dir):
    # trajectory.csv: per UAV, rows by time (50 Hz, 4 decimals).
    traj = {}
    with open(os.path.join(run_dir, "trajectory.csv")) as f:
        for r in csv.DictReader(f):
            traj.setdefault(int(r["uav"]), []).append(
                (float(r["t"]), [float(r[k]) for k in KEYS]))
    times = {u: [t for t, _ in rows] for u, rows in traj.items()}
    steps = {}
    with open(os.path.join(run_dir, "steps.csv")) as f:
        for r in csv.DictReader(f):
            steps[(int(r["step"]), int(r["group"]))] = r
    last_step = max(k for k, _ in steps)
    out = {
        "samples": len(samples),
        "ids": sorted({m["id"] for _, m in samples}),
        "undecodable": bad_keys,
        "matched_states": 0,
        "matched_steps": 0,
        "after_end": 0,
        "max_position_error_m": 0.0,
        "mismatches": [],
    }
    bad = out["mismatches"]
    for key, m in samples:
        if key != f"fc/{mission}/telemetry/{m['id']}" or m["mission_id"] != mission:
            bad.append(f"{key}: mission {m['mission_id']} id {m['id']}")
            continue
        if m["step"] > last_step:
            # Flown while the launcher was ending the mission: not in
            # the run's files.
            out["after_end"] += 1
            continue
        state_check(m, traj, times, out)
        step = steps.get((m["step"], m["group"]))
        if step is None:
            bad.append(f"uav {m['id']} step {m['step']}: group {m['group']} not in steps.csv")
            continue
        out["matched_steps"] += 1
        members = [int(i) for i in step["members"].split()]
        if m["id"] not in members:
            bad.append(f"uav {m['id']} step {m['step']}: not a member of {members}")
        h = m["heading_deg"]
        want_h = step["heading_deg"]
        if (h is None) != (want_h == "") or (h is not None and abs(h - float(want_h)) > 1e-3):
            bad.append(f"uav {m['id']} step {m['step']}: heading {h} vs steps.csv {want_h}")
    return out


def state_check(m, traj, times, out):
    """Position and velocity against trajectory.csv, interpolated linearly
    between the two rows around the sample's time: 1 mm and 0.05 m/s
    cover the interpolation over 20 ms and the file's 4 decimals."""
    rows, ts = traj.get(m["id"], []), times.get(m["id"], [])
    i = bisect.bisect_left(ts, m["t"] - 5e-4)
    if i >= len(ts):
        return
    if abs(ts[i] - m["t"]) <= 5e-4:
        want = rows[i][1]
    elif i == 0:
        return
    else:
        (t0, a), (t1, b) = rows[i - 1], rows[i]
        w = (m["t"] - t0) / (t1 - t0)
        want = [x + w * (y - x) for x, y in zip(a, b)]
    have = m["position"] + m["velocity"]
    err = max(abs(have[k] - want[k]) for k in range(3))
    verr = max(abs(have[k] - want[k]) for k in range(3, 6))
    out["matched_states"] += 1
    out["max_position_error_m"] = max(out["max_position_error_m"], err)
    if err > 1e-3 or verr > 0.05:
        out["mismatches"].append(
            f"uav {m['id']} t {m['t']}: {have} vs trajectory.csv {want}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
