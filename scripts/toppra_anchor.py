#!/usr/bin/env python3
"""Times urmotion's time-optimal joint paths with TOPP-RA (the `toppra` package) under the
same joint speed and acceleration limits, and compares the durations (BENCHMARKS.md,
"Time-optimal timing").

    cargo run --release --example motion_quality -- --toppra-out /tmp/anchors.json
    python3 -m venv /tmp/topp && /tmp/topp/bin/pip install toppra
    /tmp/topp/bin/python scripts/toppra_anchor.py /tmp/anchors.json

Each path is the one urmotion timed: the joints of the closed-form IK along the straight line,
on urmotion's grid, interpolated by TOPP-RA's cubic spline. TOPP-RA gets the full limits;
urmotion plans to `planning_margin` of them and smooths the result for bounded jerk, so its
duration is expected a few per cent above TOPP-RA's.
"""
import json
import sys

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

ta.setup_logging("WARNING")


def time_path(entry, gridpoints=2000):
    grid = np.array(entry["grid"])
    joints = np.array(entry["joints"])
    v = np.array(entry["speed_limit"])
    a = np.array(entry["acceleration_limit"])
    path = ta.SplineInterpolator(grid, joints)
    velocity = constraint.JointVelocityConstraint(np.vstack([-v, v]).T)
    acceleration = constraint.JointAccelerationConstraint(np.vstack([-a, a]).T)
    instance = algo.TOPPRA(
        [velocity, acceleration],
        path,
        gridpoints=np.linspace(0.0, grid[-1], gridpoints),
        parametrizer="ParametrizeConstAccel",
    )
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        return None
    return trajectory.duration


def main():
    entries = json.load(open(sys.argv[1]))
    print("| example | TOPP-RA (s) | urmotion (s) | urmotion / TOPP-RA |")
    print("|---|---|---|---|")
    worst = 0.0
    for entry in entries:
        reference = time_path(entry)
        ours = entry["urmotion_duration"]
        if reference is None:
            print(f"| {entry['name']} | failed | {ours:.3f} | - |")
            continue
        ratio = ours / reference
        worst = max(worst, ratio)
        print(f"| {entry['name']} | {reference:.3f} | {ours:.3f} | {ratio:.3f} |")
    print(f"\nlargest ratio {worst:.3f}")


if __name__ == "__main__":
    main()
