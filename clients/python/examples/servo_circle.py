#!/usr/bin/env python3
"""Draws a small circle with the effector through Servo: a base-frame twist streamed at 50 Hz,
with a proportional correction toward the ideal circle so it closes.

    python examples/servo_circle.py --addr 127.0.0.1:50051 --radius 0.05 --period 4
"""
import argparse
import math
import sys
import time

import numpy as np

from urmotion import Client, Twist


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--addr", default="127.0.0.1:50051", help="server gRPC address HOST:PORT")
    parser.add_argument("--robot", default="ur10")
    parser.add_argument("--radius", type=float, default=0.05, help="m")
    parser.add_argument("--period", type=float, default=4.0, help="seconds per turn")
    parser.add_argument("--rate", type=float, default=50.0, help="commands per second")
    args = parser.parse_args()

    with Client(args.addr, robot=args.robot) as client:
        start = client.state().pose.position
        center = start - np.array([args.radius, 0.0, 0.0])
        omega = 2 * math.pi / args.period
        latest = {"position": start}

        def commands():
            t0 = time.monotonic()
            # One turn, then half a second of correction only, so the circle closes.
            while (t := time.monotonic() - t0) < args.period + 0.5:
                phase = omega * min(t, args.period)
                ideal = center + args.radius * np.array([math.cos(phase), math.sin(phase), 0.0])
                speed = args.radius * omega if t < args.period else 0.0
                feedforward = speed * np.array([-math.sin(phase), math.cos(phase), 0.0])
                correction = 2.0 * (ideal - latest["position"])
                yield Twist(linear=feedforward + correction)
                time.sleep(1.0 / args.rate)

        worst = 0.0
        replies = 0
        for reply in client.servo(commands()):
            position = reply.state.pose.position
            latest["position"] = position
            worst = max(worst, abs(np.linalg.norm((position - center)[:2]) - args.radius))
            replies += 1
            if replies % 25 == 0:
                print(f"t={reply.state.time:8.3f} mode={reply.state.mode:9s} x={position[0]:+.4f} y={position[1]:+.4f} "
                      f"z={position[2]:+.4f} clamped={reply.clamped}")
        end = client.state()
        closure = np.linalg.norm(end.pose.position - start)
        print(f"circle done: {replies} replies, largest radius error {worst * 1e3:.2f} mm, "
              f"closure {closure * 1e3:.2f} mm, mode {end.mode}")
        return 0 if closure < 0.002 and worst < 0.005 else 1


if __name__ == "__main__":
    sys.exit(main())
