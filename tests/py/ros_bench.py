#!/usr/bin/env python3
"""Benchmark of a running motion_node through rclpy (run inside a loopback-only netns; see
docs/ros.md): goal -> /motion_trajectory latency for 4 s motions (one goal in flight), sustained
goals per minute (up to --inflight goals in flight, below the node's queue size), and the node's
resident memory (VmRSS of --pid) before and after --n goals. Prints one JSON object."""
import argparse
import os
import json
import statistics
import time

import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pid", type=int, required=True)
    ap.add_argument("--latency-goals", type=int, default=100)
    ap.add_argument("--n", type=int, default=int(os.environ.get("BENCH_N", "1000")))
    ap.add_argument("--inflight", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=60)
    # Pause between goals in the memory phase (0: as fast as --inflight allows), and idle seconds
    # after it before the last RSS sample (RustDDS evicts acknowledged samples every 4-6 s).
    ap.add_argument("--pace-ms", type=float, default=float(os.environ.get("BENCH_PACE_MS", "0")))
    ap.add_argument("--idle-s", type=float, default=float(os.environ.get("BENCH_IDLE_S", "0")))
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("ros_bench")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
    arrived = []
    pub = node.create_publisher(String, "/motion_goal", qos)
    node.create_subscription(JointTrajectory, "/motion_trajectory", lambda m: arrived.append(time.monotonic()), qos)
    end = time.monotonic() + a.timeout
    while not (pub.get_subscription_count() > 0 and node.count_publishers("/motion_trajectory") > 0):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > end:
            raise SystemExit("motion_node not matched")

    def wait_for(count):
        end = time.monotonic() + a.timeout
        while len(arrived) < count:
            rclpy.spin_once(node, timeout_sec=0.01)
            if time.monotonic() > end:
                raise SystemExit(f"timed out at {len(arrived)}/{count} trajectories")

    # Warm-up, then memory baseline.
    for i in range(10):
        pub.publish(String(data="a person walks forward"))
        wait_for(i + 1)
    rss_start = rss_kib(a.pid)
    # Latency: one goal in flight.
    lat = []
    for i in range(a.latency_goals):
        base = len(arrived)
        t0 = time.monotonic()
        pub.publish(String(data=f"a person walks forward {i}"))
        wait_for(base + 1)
        lat.append(arrived[-1] - t0)
    # Throughput: up to `inflight` goals outstanding, n goals in all.
    base = len(arrived)
    sent = 0
    rss_curve = []
    t0 = time.monotonic()
    while len(arrived) - base < a.n:
        while sent < a.n and sent - (len(arrived) - base) < a.inflight:
            pub.publish(String(data=f"a person walks in a circle {sent}"))
            sent += 1
            if a.pace_ms > 0:
                time.sleep(a.pace_ms / 1000)
        rclpy.spin_once(node, timeout_sec=0.01)
        done = len(arrived) - base
        if done >= 250 * (len(rss_curve) + 1):
            rss_curve.append((done, rss_kib(a.pid)))
        if time.monotonic() - t0 > a.timeout * 10:
            raise SystemExit("throughput phase timed out")
    span = time.monotonic() - t0
    rss_end = rss_kib(a.pid)
    idle_end = time.monotonic() + a.idle_s
    while time.monotonic() < idle_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    rss_idle = rss_kib(a.pid)
    lat.sort()
    q = lambda p: lat[min(len(lat) - 1, int(round(p * (len(lat) - 1))))]
    print(json.dumps({
        "latency_goals": len(lat), "p50_ms": 1000 * statistics.median(lat), "p95_ms": 1000 * q(0.95),
        "max_ms": 1000 * lat[-1], "throughput_goals": a.n, "throughput_s": span,
        "goals_per_min": 60 * a.n / span, "rss_start_kib": rss_start, "rss_end_kib": rss_end, "idle_s": a.idle_s, "rss_after_idle_kib": rss_idle, "pace_ms": a.pace_ms, "rss_curve_kib": rss_curve,
        "goals_total": 10 + len(lat) + a.n,
    }))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
