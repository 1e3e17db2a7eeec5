#!/usr/bin/env python3
"""Real ROS 2 peers of motion_node for tests/ros_node.rs (run inside a loopback-only netns).

rclpy (ROS 2 Kilted from PyPI, Fast DDS) plays `ros2 topic pub` / `ros2 topic echo`; the custom
reindiffuse_msgs are decoded by Cyclone DDS (Python) with types built here from the .msg files
(the repository's msg/msg/ and the ROS packages' share/*/msg/), independently of the Rust structs.
Every wait is for discovery/matching or for data, never a fixed sleep. Prints one JSON object.
"""
import argparse
import json
import math
import os
import re
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


def out(obj):
    print(json.dumps(obj), flush=True)


def deadline_loop(timeout_s, step):
    """Calls step() until it returns True or the time is up; returns whether it succeeded."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if step():
            return True
    return False


# ---------------------------------------------------------------------------------------------
# .msg -> Cyclone DDS types

def msg_path(pkg, name):
    if pkg == "reindiffuse_msgs":
        return os.path.join(REPO, "msg", "msg", name + ".msg")
    return os.path.join(sys.prefix, "share", pkg, "msg", name + ".msg")


_TYPES = {}


def idl_fields(pkg, lines):
    """The fields of one .msg/.srv/.action section as Cyclone DDS types (nested types built from
    their .msg files, relative names in `pkg`)."""
    from cyclonedds.idl import types as t
    prim = {
        "bool": bool, "byte": t.uint8, "char": t.uint8, "uint8": t.uint8, "int8": t.int8,
        "uint16": t.uint16, "int16": t.int16, "uint32": t.uint32, "int32": t.int32,
        "uint64": t.uint64, "int64": t.int64, "float32": t.float32, "float64": t.float64,
        "string": str,
    }
    fields = {}
    for raw in lines:
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        ty, fname = parts[0], parts[1]
        if "=" in fname or (len(parts) > 2 and parts[2].startswith("=")):
            continue  # constant
        m = re.match(r"^([\w/]+?)(?:<=\d+)?(\[(<=)?(\d*)\])?$", ty)
        base, arr, bounded, n = m.group(1), m.group(2), m.group(3), m.group(4)
        if base in prim:
            bt = prim[base]
        else:
            p, _, nm = base.rpartition("/")
            if base == "Header":
                p = "std_msgs"
            bt = idl_type(p or pkg, nm)
        if arr and n and not bounded:
            bt = t.array[bt, int(n)]
        elif arr:
            bt = t.sequence[bt]
        fields[fname] = bt
    return fields


def idl_type(pkg, name):
    """An IdlStruct for pkg/msg/name, built from its .msg file (recursively)."""
    from cyclonedds.idl import make_idl_struct
    key = (pkg, name)
    if key in _TYPES:
        return _TYPES[key]
    with open(msg_path(pkg, name)) as f:
        cls = make_idl_struct(name, f"{pkg}::msg::dds_::{name}_", idl_fields(pkg, f))
    _TYPES[key] = cls
    return cls


def sections(path):
    """The `---`-separated sections of a .srv or .action file, as lists of lines."""
    with open(path) as f:
        secs = [[]]
        for line in f:
            if line.strip() == "---":
                secs.append([])
            else:
                secs[-1].append(line)
    return secs


def with_request_header(fields, mapping):
    """The fields of a service request or reply sample under `mapping`: as they are for
    "fastdds" (rmw_fastrtps's Enhanced mapping: the request id is the DDS sample identity), and
    after rmw_cyclonedds_cpp's request header for "cyclonedds": its serdata writes
    `cdds_request_header_t { uint64_t guid; int64_t seq; }` (the client's id, the request's
    number) in the sample's CDR stream before the request's own fields, and a reply repeats its
    request's header. Two leading CDR fields of a struct give exactly those bytes."""
    from cyclonedds.idl import types as t
    if mapping == "fastdds":
        return fields
    assert mapping == "cyclonedds", mapping
    return {"cdds_guid": t.uint64, "cdds_seq": t.int64, **fields}


def srv_types(pkg, name, mapping):
    """The request and reply types of service pkg/srv/name (from its .srv in the venv's share),
    as rosidl names them on the wire: `<pkg>::srv::dds_::<Name>_Request_` / `_Response_`."""
    from cyclonedds.idl import make_idl_struct
    path = os.path.join(sys.prefix, "share", pkg, "srv", name + ".srv")
    req_f, resp_f = (idl_fields(pkg, s) for s in sections(path))
    ns = f"{pkg}::srv::dds_::{name}"
    return (make_idl_struct(f"{name}_Request", f"{ns}_Request_", with_request_header(req_f, mapping)),
            make_idl_struct(f"{name}_Response", f"{ns}_Response_", with_request_header(resp_f, mapping)))


def action_types(pkg, name, path, mapping="fastdds"):
    """The DDS types of action pkg/action/name, as ROS 2 (rosidl) names them on the wire:
    `<pkg>::action::dds_::<Name>_SendGoal_Request_` etc. (the types ros2-client's
    `create_action_server` uses); the services' requests and replies laid out for `mapping`
    ([`with_request_header`])."""
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t
    goal_f, result_f, feedback_f = (idl_fields(pkg, s) for s in sections(path))
    ns = f"{pkg}::action::dds_::{name}"
    mk = lambda suffix, fields: make_idl_struct(f"{name}{suffix}", f"{ns}{suffix}_", fields)
    srv = lambda suffix, fields: mk(suffix, with_request_header(fields, mapping))
    goal, result, feedback = mk("_Goal", goal_f), mk("_Result", result_f), mk("_Feedback", feedback_f)
    uuid = idl_type("unique_identifier_msgs", "UUID")
    time_t = idl_type("builtin_interfaces", "Time")
    cancel_req, cancel_resp = srv_types("action_msgs", "CancelGoal", mapping)
    return {
        "goal": goal, "result": result, "feedback": feedback, "uuid": uuid,
        "send_goal_req": srv("_SendGoal_Request", {"goal_id": uuid, "goal": goal}),
        "send_goal_resp": srv("_SendGoal_Response", {"accepted": bool, "stamp": time_t}),
        "get_result_req": srv("_GetResult_Request", {"goal_id": uuid}),
        "get_result_resp": srv("_GetResult_Response", {"status": t.int8, "result": result}),
        "feedback_msg": mk("_FeedbackMessage", {"goal_id": uuid, "feedback": feedback}),
        "cancel_req": cancel_req,
        "cancel_resp": cancel_resp,
        "status": idl_type("action_msgs", "GoalStatusArray"),
        "goal_info": idl_type("action_msgs", "GoalInfo"),
        "time": time_t,
    }


def cyclone_participant(domain):
    from cyclonedds.domain import DomainParticipant
    return DomainParticipant(domain)


def cyclone_qos(depth=10):
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration
    return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(depth),
               Policy.DataRepresentation(use_cdrv0_representation=True))


def cyclone_reader(dp, topic, cls, depth=100):
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    return DataReader(dp, Topic(dp, "rt" + topic, cls), qos=cyclone_qos(depth))


def cyclone_writer(dp, topic, cls):
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic
    return DataWriter(dp, Topic(dp, "rt" + topic, cls), qos=cyclone_qos())


def valid(samples):
    """The data samples of a take(), without the InvalidSample notices of a writer's state."""
    from cyclonedds.internal import InvalidSample
    return [m for m in samples if not isinstance(m, InvalidSample)]


class RequestIds:
    """The request ids of one client under a service mapping: for "cyclonedds", rmw_cyclonedds's
    header (a 64-bit client id, as its `pubiid`, and a request counter) put in each request, and
    the test of a reply against it (the client id is ours, the number one we sent); for
    "fastdds", nothing to add and nothing to test (the server answers the DDS sample identity)."""

    def __init__(self, mapping):
        self.mapping = mapping
        self.guid = int.from_bytes(os.urandom(8), "little")
        self.seq = 0
        self.sent = set()

    def make(self, cls, **fields):
        if self.mapping == "cyclonedds":
            self.seq += 1
            self.sent.add(self.seq)
            fields = {"cdds_guid": self.guid, "cdds_seq": self.seq, **fields}
        return cls(**fields)

    def ours(self, reply, seqs=None):
        if self.mapping != "cyclonedds":
            return True
        return reply.cdds_guid == self.guid and (reply.cdds_seq in (seqs if seqs is not None else self.sent))


class CycloneActionClient:
    """A ROS 2 action client on plain Cyclone DDS, as rcl_action lays an action out on DDS: the
    services send_goal, cancel_goal and get_result as request/reply topic pairs
    (`rq<action>/_action/send_goalRequest`, `rr<action>/_action/send_goalReply`, ...) and the
    topics `rt<action>/_action/feedback` and `.../status` (transient local).

    `mapping` "fastdds": requests carry no header (the Enhanced mapping of rmw_fastrtps: the
    server answers the request's sample identity); replies are not matched by identity, so this
    client keeps one request per service in flight and tells results apart by their
    MotionResult.goal_id (the goal's UUID in hex). "cyclonedds": rmw_cyclonedds_cpp's layout
    ([`with_request_header`]); a reply counts only when its header is one of our requests'."""

    def __init__(self, dp, action, pkg="reindiffuse_msgs", name="GenerateMotion", mapping="fastdds"):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration
        self.T = action_types(pkg, name, os.path.join(REPO, "msg", "action", name + ".action"), mapping)
        self.ids = RequestIds(mapping)
        # Replies of other clients (another guid) or of no request of ours: must stay zero.
        self.foreign_replies = 0
        base = action + "/_action/"
        qos = cyclone_qos(100)
        self.pairs = {}
        for srv, req, resp in [("send_goal", "send_goal_req", "send_goal_resp"),
                               ("cancel_goal", "cancel_req", "cancel_resp"),
                               ("get_result", "get_result_req", "get_result_resp")]:
            w = DataWriter(dp, Topic(dp, f"rq{base}{srv}Request", self.T[req]), qos=cyclone_qos())
            r = DataReader(dp, Topic(dp, f"rr{base}{srv}Reply", self.T[resp]), qos=qos)
            self.pairs[srv] = (w, r)
        self.feedback_reader = DataReader(dp, Topic(dp, f"rt{base}feedback", self.T["feedback_msg"]), qos=qos)
        latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1),
                      Policy.Durability.TransientLocal,
                      Policy.DataRepresentation(use_cdrv0_representation=True))
        self.status_reader = DataReader(dp, Topic(dp, f"rt{base}status", self.T["status"]), qos=latched)
        self.feedback = []  # (monotonic time, goal hex, stage, candidate, step, total_steps)
        self.statuses = None
        self.status_times = {}  # (goal hex, status) -> monotonic time it was first seen
        self.results = {}  # goal hex -> (monotonic time, status, result summary)

    def matched(self):
        return (all(w.get_publication_matched_status().current_count > 0
                    and r.get_subscription_matched_status().current_count > 0
                    for w, r in self.pairs.values())
                and self.feedback_reader.get_subscription_matched_status().current_count > 0
                and self.status_reader.get_subscription_matched_status().current_count > 0)

    def pump(self):
        """Takes feedback, statuses and results that arrived."""
        now = time.monotonic()
        for m in valid(self.feedback_reader.take(N=1000)):
            f = m.feedback
            self.feedback.append((now, bytes(m.goal_id.uuid).hex(), f.stage, int(f.candidate),
                                  int(f.step), int(f.total_steps)))
        for m in valid(self.status_reader.take(N=10)):
            self.statuses = {bytes(g.goal_info.goal_id.uuid).hex(): int(g.status) for g in m.status_list}
            for g, st in self.statuses.items():
                self.status_times.setdefault((g, st), now)
        for m in valid(self.pairs["get_result"][1].take(N=100)):
            if not self.ids.ours(m):
                self.foreign_replies += 1
                continue
            self.results[m.result.result.goal_id] = (now, int(m.status), m)

    def call(self, srv, req, timeout_s, retry_s=None):
        """One request and its reply; with `retry_s`, resent that often until a reply comes (the
        first request of a service: our reader may match the server's reply writer before the
        writer matches it). Replies left over from earlier calls are dropped first."""
        w, r = self.pairs[srv]
        r.take(N=100)
        sent = [0.0]
        seqs = set()
        got = []

        def step():
            now = time.monotonic()
            if not sent[0] or (retry_s and now - sent[0] > retry_s):
                sample = req() if callable(req) else req
                if self.ids.mapping == "cyclonedds":
                    seqs.add(sample.cdds_seq)
                w.write(sample)
                sent[0] = now
            for m in valid(r.take(N=1)):
                if self.ids.ours(m, seqs):
                    got.append(m)
                else:
                    self.foreign_replies += 1
            if not got:
                self.pump()
                time.sleep(0.005)
            return bool(got)
        if not deadline_loop(timeout_s, step):
            raise SystemExit(f"no reply from {srv}")
        return got[0]

    def goal_msg(self, text, duration_s=2.0, seed=3, guidance=0.0, num_candidates=0):
        return self.T["goal"](text=text, duration_s=duration_s, seed=seed, guidance=guidance,
                              num_candidates=num_candidates)

    def send_goal(self, goal, timeout_s, retry_s=None):
        """Sends `goal` with a fresh UUID: (its hex, accepted)."""
        ids = []

        def req():
            ids.append(os.urandom(16))
            return self.ids.make(self.T["send_goal_req"], goal_id=self.T["uuid"](uuid=list(ids[-1])), goal=goal)
        resp = self.call("send_goal", req, timeout_s, retry_s)
        return ids[-1].hex(), bool(resp.accepted)

    def cancel(self, goal_hex, timeout_s, retry_s=None):
        info = self.T["goal_info"](goal_id=self.T["uuid"](uuid=list(bytes.fromhex(goal_hex))),
                                   stamp=self.T["time"](sec=0, nanosec=0))
        resp = self.call("cancel_goal", lambda: self.ids.make(self.T["cancel_req"], goal_info=info), timeout_s, retry_s)
        return int(resp.return_code), [bytes(g.goal_id.uuid).hex() for g in resp.goals_canceling]

    def request_result(self, goal_hex):
        w, _ = self.pairs["get_result"]
        w.write(self.ids.make(self.T["get_result_req"], goal_id=self.T["uuid"](uuid=list(bytes.fromhex(goal_hex)))))

    def wait(self, timeout_s, cond, what):
        def step():
            self.pump()
            if cond():
                return True
            time.sleep(0.005)
            return False
        if not deadline_loop(timeout_s, step):
            raise SystemExit(f"timed out waiting for {what}; feedback {self.feedback[-3:]}, "
                             f"results {sorted(self.results)}")

    def feedback_of(self, goal_hex):
        return [f for f in self.feedback if f[1] == goal_hex]


def action_result_summary(status, m):
    r = result_summary(m.result.result)
    tr = m.result.trajectory
    r["action_status"] = status
    r["trajectory_points"] = len(tr.points)
    r["trajectory_joints"] = len(tr.joint_names)
    return r


def cmd_action(a):
    """The action /generate_motion through CycloneActionClient: bad goals rejected, a goal with
    feedback and its result, then a goal cancelled mid-sampling while two wait (one of them
    cancelled in the queue) and a fourth is refused by the full queue; the next goal is served."""
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    c = CycloneActionClient(dp, a.action)
    if not deadline_loop(a.timeout, lambda: c.matched() or time.sleep(0.02)):
        raise SystemExit("cyclone action client never matched motion_node's action")
    T = a.timeout
    res = {}
    # Bad goals get a rejected goal response; the first one is resent until the service answers.
    bad = {"empty": c.goal_msg(""), "zero_duration": c.goal_msg("walk", duration_s=0.0),
           "long": c.goal_msg("walk", duration_s=9.81), "nan_guidance": c.goal_msg("walk", guidance=float("nan")),
           "control": c.goal_msg("walk\x07 forward"), "candidates": c.goal_msg("walk", num_candidates=65)}
    res["bad"] = {}
    for k, g in bad.items():
        res["bad"][k] = c.send_goal(g, T, retry_s=1.0 if not res["bad"] else None)[1]
    unknown = os.urandom(16).hex()
    res["unknown_cancel"] = c.cancel(unknown, T, retry_s=1.0)[0]
    c.request_result(unknown)
    c.wait(T, lambda: "" in c.results, "the result of an unknown goal")
    res["unknown_result_status"] = c.results.pop("")[1]

    # A: feedback while it runs, then its result.
    a_id, ok = c.send_goal(c.goal_msg("a person walks forward", duration_s=2.0), T)
    res["a_accepted"] = ok
    c.request_result(a_id)
    c.wait(T, lambda: a_id in c.results, "the result of goal A")
    res["a_feedback"] = [list(f[2:]) for f in c.feedback_of(a_id)]
    res["a_result"] = action_result_summary(c.results[a_id][1], c.results[a_id][2])
    res["a_id"] = a_id

    # B runs; C and D wait (queue_size 2); E is refused (queue full).
    b_id, _ = c.send_goal(c.goal_msg("a person runs", duration_s=2.0), T)
    c.wait(T, lambda: any(f[2] == "sampling" for f in c.feedback_of(b_id)), "goal B sampling")
    c_id, c_ok = c.send_goal(c.goal_msg("a person walks backward", duration_s=2.0), T)
    d_id, d_ok = c.send_goal(c.goal_msg("a person waves", duration_s=2.0), T)
    _, e_ok = c.send_goal(c.goal_msg("a person jumps", duration_s=2.0), T)
    res["queued_accepted"] = [c_ok, d_ok]
    res["busy_accepted"] = e_ok
    for g in (b_id, c_id, d_id):
        c.request_result(g)
    # D is cancelled while queued; B once it is a few steps in.
    res["d_cancel"] = c.cancel(d_id, T)
    c.wait(T, lambda: any(f[2] == "sampling" and f[4] >= a.cancel_after_step for f in c.feedback_of(b_id)),
           f"goal B at step {a.cancel_after_step}")
    t_cancel = time.monotonic()
    res["b_cancel"] = c.cancel(b_id, T)
    t_cancel_reply = time.monotonic()
    c.wait(T, lambda: b_id in c.results, "the result of the cancelled goal B")
    c.wait(T, lambda: any(f[2] == "sampling" for f in c.feedback_of(c_id)), "goal C sampling")
    t_next = min(f[0] for f in c.feedback_of(c_id) if f[2] == "sampling")
    res["b_last_step_before_cancel"] = max(f[4] for f in c.feedback_of(b_id) if f[0] <= t_cancel)
    res["b_steps"] = [f[4] for f in c.feedback_of(b_id) if f[2] == "sampling"]
    res["b_total_steps"] = max(f[5] for f in c.feedback_of(b_id))
    c.wait(T, lambda: c_id in c.results and d_id in c.results, "the results of goals C and D")
    res["b_result"] = action_result_summary(c.results[b_id][1], c.results[b_id][2])
    res["c_result"] = action_result_summary(c.results[c_id][1], c.results[c_id][2])
    res["d_result"] = action_result_summary(c.results[d_id][1], c.results[d_id][2])
    res["d_feedback_stages"] = sorted({f[2] for f in c.feedback_of(d_id)})
    m = re.search(r"worker free ([0-9.]+) ms", res["b_result"]["status_message"])
    res["node_cancel_latency_ms"] = float(m.group(1)) if m else None
    res["client_cancel_reply_ms"] = (t_cancel_reply - t_cancel) * 1e3
    res["client_cancel_to_result_ms"] = (c.results[b_id][0] - t_cancel) * 1e3
    res["client_cancel_to_next_goal_ms"] = (t_next - t_cancel) * 1e3
    c.wait(T, lambda: c.statuses is not None and all(g in c.statuses for g in (a_id, b_id, c_id, d_id))
           and c.statuses[c_id] == 4, "the final goal statuses")
    res["statuses"] = {k: c.statuses[g] for k, g in (("a", a_id), ("b", b_id), ("c", c_id), ("d", d_id))}
    res["ids"] = {"a": a_id, "b": b_id, "c": c_id, "d": d_id}
    out(res)


def cmd_burst(a):
    """A burst of action goals into a full queue: X runs, Y and Z fill the queue (queue_size 2) and
    F is refused; Y is cancelled while still queued and W, sent right after the cancel response,
    takes Y's slot. The times from the cancel request to its response, to Y's CANCELED status and
    to its result, and the results of X, Z and W (served in that order)."""
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    c = CycloneActionClient(dp, a.action)
    if not deadline_loop(a.timeout, lambda: c.matched() or time.sleep(0.02)):
        raise SystemExit("cyclone action client never matched motion_node's action")
    T = a.timeout
    # The first request is resent until the service answers (discovery); the rest follow at once.
    x_id, x_ok = c.send_goal(c.goal_msg("a person walks forward", duration_s=2.0), T, retry_s=1.0)
    c.wait(T, lambda: any(f[2] == "sampling" for f in c.feedback_of(x_id)), "goal X sampling")
    y_id, y_ok = c.send_goal(c.goal_msg("a person waves", duration_s=2.0), T)
    z_id, z_ok = c.send_goal(c.goal_msg("a person walks backward", duration_s=2.0), T)
    _, f_ok = c.send_goal(c.goal_msg("a person jumps", duration_s=2.0), T)
    res = {"accepted": [x_ok, y_ok, z_ok], "full_queue_accepted": f_ok,
           "ids": {"x": x_id, "y": y_id, "z": z_id}}
    for g in (x_id, y_id, z_id):
        c.request_result(g)
    t_cancel = time.monotonic()
    res["y_cancel"] = c.cancel(y_id, T)
    t_reply = time.monotonic()
    w_id, w_ok = c.send_goal(c.goal_msg("a person sits down", duration_s=2.0), T)
    t_w = time.monotonic()
    res["w_accepted"] = w_ok
    res["ids"]["w"] = w_id
    res["x_running_at_w_accept"] = x_id not in c.results
    res["cancel_reply_to_w_accepted_ms"] = (t_w - t_reply) * 1e3
    c.request_result(w_id)
    c.wait(T, lambda: y_id in c.results and (y_id, 5) in c.status_times,
           "goal Y's CANCELED status and result")
    res["x_running_at_y_end"] = x_id not in c.results
    res["cancel_reply_ms"] = (t_reply - t_cancel) * 1e3
    # From the cancel request (the response came in between): the stricter start.
    res["cancel_to_canceled_status_ms"] = (c.status_times[(y_id, 5)] - t_cancel) * 1e3
    res["cancel_to_result_ms"] = (c.results[y_id][0] - t_cancel) * 1e3
    c.wait(T, lambda: all(g in c.results for g in (x_id, z_id, w_id)),
           "the results of goals X, Z and W")
    for k, g in (("x", x_id), ("y", y_id), ("z", z_id), ("w", w_id)):
        res[k + "_result"] = action_result_summary(c.results[g][1], c.results[g][2])
    res["y_feedback_stages"] = sorted({f[2] for f in c.feedback_of(y_id)})
    first = {g: min(f[0] for f in c.feedback_of(g) if f[2] == "sampling") for g in (z_id, w_id)}
    res["z_sampled_after_x_result"] = first[z_id] >= c.results[x_id][0] - 0.05
    res["w_sampled_after_z_result"] = first[w_id] >= c.results[z_id][0] - 0.05
    ids = (x_id, y_id, z_id, w_id)
    c.wait(T, lambda: c.statuses is not None and all(g in c.statuses for g in ids)
           and c.statuses[w_id] == 4, "the final goal statuses")
    res["statuses"] = {k: c.statuses[g] for k, g in zip("xyzw", ids)}
    out(res)


def cyclone_list_parameters(dp, node, timeout_s):
    """`ros2 param list` as an rmw_cyclonedds_cpp client sends it: ListParameters on
    `rq<node>/list_parametersRequest` with the request header, the reply on
    `rr<node>/list_parametersReply` kept when its header is ours. Resent each second until the
    service answers (discovery). Returns (names, foreign replies seen)."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    req_t, resp_t = srv_types("rcl_interfaces", "ListParameters", "cyclonedds")
    w = DataWriter(dp, Topic(dp, f"rq{node}/list_parametersRequest", req_t), qos=cyclone_qos())
    r = DataReader(dp, Topic(dp, f"rr{node}/list_parametersReply", resp_t), qos=cyclone_qos(100))
    ids = RequestIds("cyclonedds")
    got, foreign, sent = [], [0], [0.0]

    def step():
        now = time.monotonic()
        if now - sent[0] > 1.0:
            w.write(ids.make(req_t, prefixes=[], depth=0))
            sent[0] = now
        for m in valid(r.take(N=10)):
            if ids.ours(m):
                got.append(m)
            else:
                foreign[0] += 1
        if not got:
            time.sleep(0.01)
        return bool(got)
    if not deadline_loop(timeout_s, step):
        raise SystemExit("no reply from list_parameters in the Cyclone DDS mapping")
    return sorted(got[0].result.names), foreign[0]


def cmd_cyclone_mapping(a):
    """rmw_cyclonedds_cpp's request/reply layout against a node started with
    service_mapping:=cyclonedds: list_parameters, a goal with its feedback and result, then a goal
    cancelled while it samples; every reply must carry one of our request headers."""
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    c = CycloneActionClient(dp, a.action, mapping="cyclonedds")
    if not deadline_loop(a.timeout, lambda: c.matched() or time.sleep(0.02)):
        raise SystemExit("cyclone action client never matched motion_node's action")
    T = a.timeout
    res = {}
    res["parameters"], res["foreign_parameter_replies"] = cyclone_list_parameters(dp, a.node, T)
    a_id, ok = c.send_goal(c.goal_msg("a person walks forward", duration_s=2.0), T, retry_s=1.0)
    res["a_accepted"] = ok
    c.request_result(a_id)
    c.wait(T, lambda: a_id in c.results, "the result of goal A")
    res["a_feedback"] = [list(f[2:]) for f in c.feedback_of(a_id)]
    res["a_result"] = action_result_summary(c.results[a_id][1], c.results[a_id][2])
    b_id, b_ok = c.send_goal(c.goal_msg("a person runs", duration_s=2.0), T)
    res["b_accepted"] = b_ok
    c.request_result(b_id)
    c.wait(T, lambda: any(f[2] == "sampling" and f[4] >= a.cancel_after_step for f in c.feedback_of(b_id)),
           f"goal B at step {a.cancel_after_step}")
    t_cancel = time.monotonic()
    res["b_cancel"] = c.cancel(b_id, T)
    c.wait(T, lambda: b_id in c.results, "the result of the cancelled goal B")
    res["b_cancel_to_result_ms"] = (c.results[b_id][0] - t_cancel) * 1e3
    res["b_result"] = action_result_summary(c.results[b_id][1], c.results[b_id][2])
    c.wait(T, lambda: c.statuses is not None and c.statuses.get(b_id) == 5, "goal B's CANCELED status")
    res["statuses"] = {"a": c.statuses.get(a_id), "b": c.statuses.get(b_id)}
    res["unknown_cancel"] = c.cancel(os.urandom(16).hex(), T)[0]
    res["foreign_replies"] = c.foreign_replies
    res["ids"] = {"a": a_id, "b": b_id}
    out(res)


def result_summary(r):
    tr = r.trajectory
    return {
        "goal_id": r.goal_id, "text": r.text, "status": int(r.status),
        "status_message": r.status_message, "generator": r.generator,
        "candidates_tried": int(r.candidates_tried), "frame_id": r.header.frame_id,
        "joint_names": list(tr.joint_names), "points": len(tr.points),
        "times": [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in tr.points],
        "finite": all(math.isfinite(v) for p in tr.points for v in list(p.positions) + list(p.velocities)),
        "root_poses": len(r.root_poses),
        "physics": {"skate_ratio": r.physics.skate_ratio, "float_m": r.physics.float_m,
                    "penetrate_m": r.physics.penetrate_m, "clip_m": r.physics.clip_m,
                    "passed": bool(r.physics.passed), "reward": r.physics.reward,
                    "rapier_checked": bool(r.physics.rapier_checked), "checker": r.physics.checker},
        "timings": {"queue_s": r.timings.queue_s, "total_s": r.timings.total_s},
    }


# ---------------------------------------------------------------------------------------------
# rclpy

def rclpy_node(name):
    import rclpy
    rclpy.init()
    return rclpy, rclpy.create_node(name)


def reliable(depth=10, latched=False):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def wait_graph(rclpy, node, pubs, subs, timeout_s, node_name="motion_node"):
    """Waits until motion_node is in the graph and every publisher/subscription is matched."""
    def ok():
        rclpy.spin_once(node, timeout_sec=0.05)
        names = [n for n, _ in node.get_node_names_and_namespaces()]
        return (node_name in names and all(p.get_subscription_count() > 0 for p in pubs)
                and all(s.get_publisher_count() > 0 for s in subs))
    if not deadline_loop(timeout_s, ok):
        names = node.get_node_names_and_namespaces()
        raise SystemExit(f"timed out waiting for {node_name} and matching; graph nodes: {names}")


def cmd_trajectory(a):
    """A goal on /motion_goal (rclpy), its trajectories, the latched URDF, /diagnostics and the
    node's /rosout lines; with --clock-sec, a simulator's /clock at that time (published all
    along, the goal only once the node's diagnostics carry it)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Log
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
    rclpy, node = rclpy_node("ros_peer_trajectory")
    got = {}
    logs = []
    rosout = node.create_subscription(Log, "/rosout", lambda m: logs.append((m.name, int(m.level), m.msg)),
                                      reliable(100, True))
    clock_pub = node.create_publisher(Clock, "/clock", reliable()) if a.clock_sec is not None else None
    diags = []

    def tick_clock():
        if clock_pub is not None:
            c = Clock()
            c.clock.sec = a.clock_sec
            clock_pub.publish(c)
    pub = node.create_publisher(String, a.goal_topic, reliable())
    sub = node.create_subscription(JointTrajectory, a.trajectory_topic, lambda m: got.setdefault("traj", m), reliable())
    root = node.create_subscription(MultiDOFJointTrajectory, a.root_topic, lambda m: got.setdefault("root", m), reliable())
    desc = node.create_subscription(String, a.description_topic, lambda m: got.setdefault("desc", m.data), reliable(1, True))
    diag = node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, reliable())
    wait_graph(rclpy, node, [pub] + ([clock_pub] if clock_pub else []), [sub, root, desc, diag], a.timeout)
    stamp = lambda h: h.stamp.sec + h.stamp.nanosec * 1e-9
    if clock_pub is not None:
        def clocked():
            tick_clock()
            rclpy.spin_once(node, timeout_sec=0.05)
            return any(stamp(d.header) == a.clock_sec for d in diags)
        if not deadline_loop(a.timeout, clocked):
            raise SystemExit(f"the node's diagnostics never took the /clock time {a.clock_sec}")
    t0 = time.monotonic()
    pub.publish(String(data=a.text))  # what `ros2 topic pub --once /motion_goal std_msgs/msg/String` sends

    def done():
        tick_clock()
        rclpy.spin_once(node, timeout_sec=0.05)
        if diags:
            got.setdefault("diag", diags[-1])
        node_logs = [l for l in logs if l[0].endswith("motion_node") and "goal" in l[2]]
        return all(k in got for k in ("traj", "root", "desc", "diag")) and node_logs
    if not deadline_loop(a.timeout, done):
        raise SystemExit(f"timed out; got {sorted(got)}, rosout {logs[-3:]}")
    latency = time.monotonic() - t0
    tr = got["traj"]
    rt = got["root"]
    types = {n: t for n, t in node.get_topic_names_and_types()}
    d = got["diag"].status[0]
    out({
        "latency_s": latency,
        "joint_names": list(tr.joint_names),
        "points": len(tr.points),
        "frame_id": tr.header.frame_id,
        "stamp_s": tr.header.stamp.sec + tr.header.stamp.nanosec * 1e-9,
        "times": [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in tr.points],
        "n_positions": [len(p.positions) for p in tr.points],
        "n_velocities": [len(p.velocities) for p in tr.points],
        "finite": all(math.isfinite(v) for p in tr.points for v in list(p.positions) + list(p.velocities)),
        "accelerations": [len(p.accelerations) for p in tr.points],
        "root": {
            "frame_id": rt.header.frame_id,
            "stamp_s": rt.header.stamp.sec + rt.header.stamp.nanosec * 1e-9,
            "joint_names": list(rt.joint_names),
            "points": len(rt.points),
            "times": [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in rt.points],
            "n_transforms": [len(p.transforms) for p in rt.points],
            "n_velocities": [len(p.velocities) for p in rt.points],
            "first": [rt.points[0].transforms[0].translation.x, rt.points[0].transforms[0].translation.y,
                      rt.points[0].transforms[0].translation.z, rt.points[0].transforms[0].rotation.w],
            "finite": all(math.isfinite(v) for p in rt.points for t in p.transforms
                          for v in (t.translation.x, t.translation.y, t.translation.z,
                                    t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)),
        },
        "robot_description": got["desc"],
        "diagnostics": {"name": d.name, "message": d.message, "level": int.from_bytes(d.level, "little") if isinstance(d.level, bytes) else int(d.level),
                        "values": {kv.key: kv.value for kv in d.values}},
        "nodes": [n for n, _ in node.get_node_names_and_namespaces()],
        "topic_types": types,
        "diag_stamp_s": stamp(diags[-1].header),
        "rosout": [l for l in logs if l[0].endswith("motion_node")],
    })
    node.destroy_node()
    rclpy.shutdown()


def cmd_flood(a):
    """Bad goals and a flood through rclpy; every answer read back with Cyclone DDS."""
    from std_msgs.msg import String
    Result = idl_type("reindiffuse_msgs", "MotionResult")
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    reader = cyclone_reader(dp, "/motion_result", Result, depth=1000)
    rclpy, node = rclpy_node("ros_peer_flood")
    pub = node.create_publisher(String, "/motion_goal", reliable(depth=1000))
    sub_match = lambda: reader.get_subscription_matched_status().current_count > 0
    wait_graph(rclpy, node, [pub], [], a.timeout)
    if not deadline_loop(a.timeout, lambda: sub_match() or time.sleep(0.02)):
        raise SystemExit("cyclone reader never matched /motion_result")
    bad = ["", "   \t ", "x" * 1001, "walk\x07 forward", "line\nbreak"]
    goals = bad + [f"flood goal {i}" for i in range(a.n)]
    for g in goals:
        pub.publish(String(data=g))
    results = []

    def collect():
        rclpy.spin_once(node, timeout_sec=0.0)
        for s in reader.take(N=100):
            results.append(result_summary(s))
        if len(results) < len(goals):
            time.sleep(0.01)
        return len(results) >= len(goals)
    deadline_loop(a.timeout, collect)
    flood_results = list(results)
    # The node keeps serving after the flood.
    results.clear()
    pub.publish(String(data="a person walks forward after the flood"))
    goals = [None]
    deadline_loop(a.timeout, collect)
    out({"sent": len(bad) + a.n, "bad": bad, "results": flood_results, "after": results})
    node.destroy_node()
    rclpy.shutdown()


def cmd_goal_ex(a):
    """MotionGoal written and MotionResult read with Cyclone DDS only (types from the .msg files)."""
    Goal = idl_type("reindiffuse_msgs", "MotionGoal")
    Result = idl_type("reindiffuse_msgs", "MotionResult")
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    reader = cyclone_reader(dp, "/motion_result", Result)
    writer = cyclone_writer(dp, "/motion_goal_ex", Goal)
    matched = lambda: (reader.get_subscription_matched_status().current_count > 0
                       and writer.get_publication_matched_status().current_count > 0)
    if not deadline_loop(a.timeout, lambda: matched() or time.sleep(0.02)):
        raise SystemExit("cyclone never matched motion_node")
    cases = [("cyc-zero", "walk", 0.0), ("cyc-neg", "walk", -1.0), ("cyc-long", "walk", 9.81),
             ("cyc-nan", "walk", float("nan")), ("cyc-empty", "", 2.0), ("cyc-ok", "a person runs", 2.0)]
    for gid, text, d in cases:
        writer.write(Goal(goal_id=gid, text=text, duration_s=d, seed=7, num_candidates=0, guidance=0.0))
    results = {}

    def collect():
        for s in reader.take(N=50):
            results[s.goal_id] = result_summary(s)
        if len(results) < len(cases):
            time.sleep(0.01)
        return len(results) >= len(cases)
    deadline_loop(a.timeout, collect)
    out({"results": results})


def cmd_playback(a):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    rclpy, node = rclpy_node("ros_peer_playback")
    states = []
    pub = node.create_publisher(String, "/motion_goal", reliable())
    sub = node.create_subscription(JointState, "/joint_states",
                                   lambda m: states.append((time.monotonic(), list(m.name), list(m.position))), reliable())
    wait_graph(rclpy, node, [pub], [sub], a.timeout)
    pub.publish(String(data="a person walks forward"))

    # Wait until the motion starts (positions change), then record one second of it.
    def moving():
        rclpy.spin_once(node, timeout_sec=0.05)
        return len(states) > 2 and any(abs(v) > 1e-6 for v in states[-1][2])
    if not deadline_loop(a.timeout, moving):
        raise SystemExit(f"playback never moved ({len(states)} joint states)")
    start = len(states) - 1
    t_start = states[start][0]
    deadline_loop(a.timeout, lambda: (rclpy.spin_once(node, timeout_sec=0.05), states[-1][0] - t_start >= 1.0)[1])
    window = states[start:]
    types = {n: t for n, t in node.get_topic_names_and_types()}
    out({"count": len(window), "span_s": window[-1][0] - window[0][0], "names": window[-1][1],
         "distinct_positions": len({tuple(round(v, 6) for v in s[2]) for s in window}),
         "topic_types": types})
    node.destroy_node()
    rclpy.shutdown()


def cmd_blend(a):
    """A minimal controller: a JointState of the robot (rclpy) before the second of two identical
    MotionGoals (Cyclone, seed fixed); each JointTrajectory replayed as a joint_trajectory_controller
    does with stamp 0 (start on receipt, linear between points by time_from_start)."""
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
    Goal = idl_type("reindiffuse_msgs", "MotionGoal")
    dp = cyclone_participant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    writer = cyclone_writer(dp, "/motion_goal_ex", Goal)
    rclpy, node = rclpy_node("ros_peer_blend")
    trajs, roots = [], []
    js_pub = node.create_publisher(JointState, a.state_topic, reliable())
    sub = node.create_subscription(JointTrajectory, "/motion_trajectory", trajs.append, reliable())
    root = node.create_subscription(MultiDOFJointTrajectory, "/motion_root_trajectory", roots.append, reliable())
    wait_graph(rclpy, node, [js_pub], [sub, root], a.timeout)
    if not deadline_loop(a.timeout, lambda: writer.get_publication_matched_status().current_count > 0
                         or time.sleep(0.02)):
        raise SystemExit("cyclone never matched motion_node")
    names = a.joints.split(",")
    goal = lambda gid: Goal(goal_id=gid, text="a person walks forward", duration_s=1.0, seed=7,
                            num_candidates=1, guidance=0.0)
    secs = lambda d: d.sec + d.nanosec * 1e-9

    def wait_for(n, publish_state):
        def step():
            if publish_state:  # a robot's joint_state_broadcaster publishes all the time
                js = JointState(name=names, position=[a.value] * len(names))
                js.header.stamp = node.get_clock().now().to_msg()
                js_pub.publish(js)
            rclpy.spin_once(node, timeout_sec=0.02)
            return len(trajs) >= n and len(roots) >= n
        if not deadline_loop(a.timeout, step):
            raise SystemExit(f"timed out waiting for trajectory {n}; got {len(trajs)}, {len(roots)}")

    # The reference: before any JointState, no blend.
    writer.write(goal("ref"))
    wait_for(1, False)
    # Then with the robot's state; resent until the node has read a state (the first reply may
    # still be unblended when the goal overtook the first JointState).
    blended = None
    for attempt in range(5):
        writer.write(goal(f"blend-{attempt}"))
        wait_for(len(trajs) + 1, True)
        t = trajs[-1]
        if all(abs(v - a.value) < 1e-9 for v in t.points[0].positions):
            blended = (t, roots[-1], time.monotonic())
            break
    if blended is None:
        raise SystemExit("no blended trajectory after 5 goals")
    traj, rt, received = blended
    ref, ref_root = trajs[0], roots[0]
    times = [secs(p.time_from_start) for p in traj.points]

    def replay(t):
        """The controller's command t seconds after receipt (stamp 0: start on receipt)."""
        if t <= times[0]:
            return list(traj.points[0].positions)
        for i in range(1, len(times)):
            if t <= times[i]:
                w = (t - times[i - 1]) / (times[i] - times[i - 1])
                a0, a1 = traj.points[i - 1].positions, traj.points[i].positions
                return [x + (y - x) * w for x, y in zip(a0, a1)]
        return list(traj.points[-1].positions)
    tr = lambda p: [p.transforms[0].translation.x, p.transforms[0].translation.y, p.transforms[0].translation.z]
    out({
        "attempts": attempt + 1,
        "joint_names": list(traj.joint_names),
        "stamp_s": secs(traj.header.stamp),
        "times": times,
        "ref_times": [secs(p.time_from_start) for p in ref.points],
        "replay_0": replay(0.0),
        "replay_blend": replay(a.blend_s),
        "replay_mid": replay(a.blend_s / 2),
        "replay_after": replay(a.blend_s + 0.5),
        "ref_first": list(ref.points[0].positions),
        "ref_after": list(ref.points[10].positions),
        "velocities_0": list(traj.points[0].velocities),
        "root_times": [secs(p.time_from_start) for p in rt.points],
        "root_translations": [tr(p) for p in rt.points],
        "ref_root_translations": [tr(p) for p in ref_root.points],
    })
    node.destroy_node()
    rclpy.shutdown()


def cmd_params(a):
    """`ros2 param list/get/set` through rclpy's rcl_interfaces service clients."""
    from rcl_interfaces.msg import Parameter, ParameterValue
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
    rclpy, node = rclpy_node("ros_peer_params")
    clients = [node.create_client(t, f"{a.node}/{n}") for t, n in
               ((ListParameters, "list_parameters"), (GetParameters, "get_parameters"),
                (SetParameters, "set_parameters"))]
    for c in clients:
        if not c.wait_for_service(timeout_sec=a.timeout):
            raise SystemExit(f"no service {c.srv_name}")

    def call(c, req):
        f = c.call_async(req)
        rclpy.spin_until_future_complete(node, f, timeout_sec=a.timeout)
        if not f.done():
            raise SystemExit(f"no reply from {c.srv_name}")
        return f.result()
    lc, gc, sc = clients
    names = sorted(call(lc, ListParameters.Request()).result.names)
    got = call(gc, GetParameters.Request(names=["queue_size", "topics.goal", "use_sim_time", "guidance"])).values
    values = [[int(v.type), v.integer_value, v.string_value, v.bool_value, v.double_value] for v in got]
    res = call(sc, SetParameters.Request(parameters=[
        Parameter(name="queue_size", value=ParameterValue(type=2, integer_value=9))])).results
    after = call(gc, GetParameters.Request(names=["queue_size"])).values[0].integer_value
    out({"names": names, "values": values, "set": [[r.successful, r.reason] for r in res],
         "queue_size_after": after})
    node.destroy_node()
    rclpy.shutdown()


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    sp = ap.add_subparsers(dest="cmd", required=True)
    p = sp.add_parser("trajectory")
    p.add_argument("--text", default="a person walks forward")
    p.add_argument("--goal-topic", default="/motion_goal")
    p.add_argument("--trajectory-topic", default="/motion_trajectory")
    p.add_argument("--root-topic", default="/motion_root_trajectory")
    p.add_argument("--description-topic", default="/robot_description")
    p.add_argument("--clock-sec", type=int, default=None, help="publish /clock at this time")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("flood")
    p.add_argument("--n", type=int, default=40)
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("goal_ex")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("blend")
    p.add_argument("--joints", required=True, help="comma-separated joint names of the state")
    p.add_argument("--value", type=float, default=0.1)
    p.add_argument("--blend-s", type=float, required=True)
    p.add_argument("--state-topic", default="/joint_states")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("playback")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("params")
    p.add_argument("--node", default="/motion_node")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("action")
    p.add_argument("--action", default="/generate_motion")
    p.add_argument("--cancel-after-step", type=int, default=3)
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("burst")
    p.add_argument("--action", default="/generate_motion")
    p.add_argument("--timeout", type=float, default=60)
    p = sp.add_parser("cyclone_mapping")
    p.add_argument("--action", default="/generate_motion")
    p.add_argument("--node", default="/motion_node")
    p.add_argument("--cancel-after-step", type=int, default=3)
    p.add_argument("--timeout", type=float, default=60)
    a = ap.parse_args()
    {"trajectory": cmd_trajectory, "flood": cmd_flood, "goal_ex": cmd_goal_ex, "playback": cmd_playback,
     "blend": cmd_blend, "action": cmd_action, "burst": cmd_burst, "params": cmd_params,
     "cyclone_mapping": cmd_cyclone_mapping}[a.cmd](a)


if __name__ == "__main__":
    main()
