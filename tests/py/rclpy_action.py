#!/usr/bin/env python3
"""rclpy's own ActionClient against motion_node's /generate_motion, as a ROS 2 user calls it:
reindiffuse_msgs built for rclpy by scripts/build-msgs.sh (run with that venv's python, inside a
loopback-only netns; tests/ros_node.rs drives it).

Goal A: feedback and the result. Goal B: cancelled once it has sampled a few steps; its cancel
response and CANCELED result. Every wait is for discovery or data, never a fixed sleep. Prints one
JSON object.
"""
import argparse
import json
import time

import rclpy
from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from rclpy.action import ActionClient
from reindiffuse_msgs.action import GenerateMotion


def spin_until(node, fut_or_cond, timeout_s, what):
    """Spins `node` until the future is done (or the condition holds)."""
    end = time.monotonic() + timeout_s
    done = fut_or_cond.done if hasattr(fut_or_cond, "done") else fut_or_cond
    while not done():
        if time.monotonic() > end:
            raise SystemExit(f"timed out waiting for {what}")
        rclpy.spin_once(node, timeout_sec=0.01)
    return fut_or_cond.result() if hasattr(fut_or_cond, "result") else None


def goal(text, duration_s):
    g = GenerateMotion.Goal()
    g.text, g.duration_s, g.seed = text, duration_s, 3
    return g


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--action", default="/generate_motion")
    ap.add_argument("--cancel-after-step", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=60)
    a = ap.parse_args()
    T = a.timeout
    rclpy.init()
    node = rclpy.create_node("rclpy_action_client")
    client = ActionClient(node, GenerateMotion, a.action)
    if not client.wait_for_server(timeout_sec=T):
        raise SystemExit(f"no action server {a.action}")
    res = {}
    feedback = {"a": [], "b": []}

    def on_feedback(key):
        return lambda m: feedback[key].append(
            (m.feedback.stage, m.feedback.step, m.feedback.total_steps))

    # A: accepted, feedback per step, SUCCEEDED with the trajectory.
    handle = spin_until(node, client.send_goal_async(goal("a person walks forward", 2.0),
                                                     feedback_callback=on_feedback("a")), T, "goal A's response")
    res["a_accepted"] = handle.accepted
    r = spin_until(node, handle.get_result_async(), T, "goal A's result")
    res["a_status"] = r.status
    res["a_result"] = {"status": r.result.result.status, "goal_id": r.result.result.goal_id,
                       "points": len(r.result.trajectory.points),
                       "joints": len(r.result.trajectory.joint_names)}
    res["a_goal_id"] = bytes(handle.goal_id.uuid).hex()
    res["a_feedback"] = feedback["a"]

    # B: cancelled once it has sampled `cancel_after_step` steps.
    handle = spin_until(node, client.send_goal_async(goal("a person runs", 2.0),
                                                     feedback_callback=on_feedback("b")), T, "goal B's response")
    res["b_accepted"] = handle.accepted
    spin_until(node, lambda: any(s == "sampling" and k >= a.cancel_after_step for s, k, _ in feedback["b"]),
               T, "goal B sampling")
    t0 = time.monotonic()
    cancel = spin_until(node, handle.cancel_goal_async(), T, "goal B's cancel response")
    res["b_cancel_return_code"] = cancel.return_code
    res["b_cancel_error_none"] = cancel.return_code == CancelGoal.Response.ERROR_NONE
    res["b_goals_canceling"] = [bytes(g.goal_id.uuid).hex() for g in cancel.goals_canceling]
    res["b_goal_id"] = bytes(handle.goal_id.uuid).hex()
    r = spin_until(node, handle.get_result_async(), T, "goal B's result")
    res["b_cancel_to_result_ms"] = (time.monotonic() - t0) * 1e3
    res["b_status"] = r.status
    res["b_status_canceled"] = r.status == GoalStatus.STATUS_CANCELED
    res["b_result"] = {"status": r.result.result.status, "status_message": r.result.result.status_message,
                       "points": len(r.result.trajectory.points)}
    res["b_last_step"] = max(k for s, k, _ in feedback["b"] if s == "sampling")
    client.destroy()
    node.destroy_node()
    rclpy.shutdown()
    print(json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
