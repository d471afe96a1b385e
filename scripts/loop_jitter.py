#!/usr/bin/env python3
"""Measure the control loop's period jitter from a running urmotion server.

Subscribes to the robot's event stream at the full loop rate and reads the measured
period that every state sample carries (`loop_period`, wall-clock seconds between tick
starts). Python standard library only.

    python3 scripts/loop_jitter.py --url http://127.0.0.1:8080 --robot ur10 --seconds 30
"""
import argparse
import json
import statistics
import time
import urllib.request


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--url", default="http://127.0.0.1:8080")
    parser.add_argument("--robot", default="ur10")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--metrics-only", action="store_true",
                        help="no per-sample client: read the server's jitter histogram before and after")
    args = parser.parse_args()
    if args.metrics_only:
        return from_metrics(args)

    with urllib.request.urlopen(f"{args.url}/v1/robots") as r:
        robots = {robot["id"]: robot for robot in json.load(r)}
    rate = robots[args.robot]["rate_hz"]
    nominal = 1.0 / rate
    periods, ticks, skipped = [], [], 0
    deadline = time.monotonic() + args.seconds
    with urllib.request.urlopen(f"{args.url}/v1/robots/{args.robot}/events?rate={rate}") as stream:
        event = None
        for raw in stream:
            line = raw.decode().rstrip("\n")
            if line.startswith("event:"):
                event = line[6:].strip()
            elif line.startswith("data:"):
                data = json.loads(line[5:])
                if event == "state":
                    periods.append(data["loop_period"])
                    ticks.append(data["tick"])
                elif event == "lagged":
                    skipped += data["skipped"]
            if time.monotonic() > deadline:
                break
    periods = periods[1:]  # the first sample is the state at subscription time
    gaps = sum(1 for a, b in zip(ticks, ticks[1:]) if b != a + 1)
    ordered = sorted(periods)

    def pct(p: float) -> float:
        return ordered[min(len(ordered) - 1, int(p / 100.0 * len(ordered)))]

    dev = [abs(p - nominal) for p in periods]
    print(f"robot {args.robot}: nominal period {nominal * 1e3:.3f} ms ({rate:g} Hz), {len(periods)} ticks over {args.seconds:g} s")
    print(f"  mean {statistics.fmean(periods) * 1e3:.4f} ms, std {statistics.pstdev(periods) * 1e6:.1f} us")
    print(f"  min {ordered[0] * 1e3:.4f} ms, p50 {pct(50) * 1e3:.4f} ms, p99 {pct(99) * 1e3:.4f} ms, "
          f"p99.9 {pct(99.9) * 1e3:.4f} ms, max {ordered[-1] * 1e3:.4f} ms")
    print(f"  |period - nominal|: p99 {sorted(dev)[int(0.99 * len(dev))] * 1e6:.1f} us, max {max(dev) * 1e6:.1f} us")
    print(f"  samples not delivered to this client: {gaps} gaps, {skipped} reported skipped")


def jitter_buckets(url: str, robot: str) -> dict:
    """Cumulative counts of urmotion_loop_jitter_seconds by upper bound `le`."""
    with urllib.request.urlopen(f"{url}/metrics") as r:
        text = r.read().decode()
    buckets = {}
    for line in text.splitlines():
        if line.startswith("urmotion_loop_jitter_seconds_bucket{") and f'robot="{robot}"' in line:
            le = line.split('le="')[1].split('"')[0]
            buckets[float("inf") if le == "+Inf" else float(le)] = float(line.rsplit(" ", 1)[1])
    return buckets


def from_metrics(args) -> None:
    before = jitter_buckets(args.url, args.robot)
    time.sleep(args.seconds)
    after = jitter_buckets(args.url, args.robot)
    total = after[float("inf")] - before[float("inf")]
    print(f"robot {args.robot}: {total:.0f} ticks in {args.seconds:g} s, |period - nominal| from the server's histogram:")
    for le in sorted(after):
        share = (after[le] - before.get(le, 0.0)) / total
        if le != float("inf"):
            print(f"  <= {le * 1e6:8.0f} us: {share * 100:7.3f} %")


if __name__ == "__main__":
    main()
