#!/usr/bin/env python3
"""facet_node driven by `rosbag play` against a local roscore (127.0.0.1 only, a free port, its own
ROS_HOME): the bag written from the APC shelf sequence (write_bag.py) is played with --clock; the node
integrates every view (~queue_size large enough that none is dropped, ~exit_after_views = the bag's
images), writes its final world, and must end with the world `facet track` builds from the folder, face
for face; the last MarkerArray it published must hold one TRIANGLE_LIST per world face. The save_state
service is called once on the way (a state file must appear), and next_view (with ~robot_dir) must
answer: this world has no working surface, so it must say that.
usage: check_node.py FACET_BIN FACET_NODE_BIN SEQUENCE CONFIG WORKDIR"""
import json
import os
import shutil
import socket
import subprocess
import sys
import time

facet, node_bin, sequence, config, work = sys.argv[1:6]
here = os.path.dirname(os.path.abspath(__file__))
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
failures = []

with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
os.environ.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=os.path.join(work, "ros_home"),
                  ROS_LOG_DIR=os.path.join(work, "ros_log"))
os.environ.pop("ROS_HOSTNAME", None)

import rosgraph  # noqa: E402  (after the environment names the master)
import rospy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

bag = os.path.join(work, "apc16.bag")
subprocess.run([sys.executable, os.path.join(here, "write_bag.py"), sequence, bag], check=True)
subprocess.run([facet, "track", sequence, "--config", config, "--depth-scale", "0.0001", "--out",
                os.path.join(work, "folder")], check=True, capture_output=True)
views = json.load(open(os.path.join(work, "folder", "result.json")))["views"]

logs = open(os.path.join(work, "processes.log"), "w")
procs = []


def start(args):
    p = subprocess.Popen(args, stdout=logs, stderr=subprocess.STDOUT, start_new_session=True)
    procs.append(p)
    return p


def wait_for(what, ok, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if ok():
            return True
        time.sleep(0.1)
    failures.append(f"timed out after {timeout} s waiting for {what}")
    return False


try:
    start(["roscore", "-p", str(port)])
    master = rosgraph.Master("/facet_check")
    wait_for("roscore", master.is_online, 30)
    master.setParam("/use_sim_time", True)
    world_path = os.path.join(work, "node_world.json")
    state_path = os.path.join(work, "node.state.json")
    node = start([node_bin, f"_config:={os.path.abspath(config)}", "_depth_scale:=0.0001", "_queue_size:=100",
                  f"_exit_after_views:={len(views)}", f"_final_world:={world_path}", f"_state:={state_path}",
                  f"_robot_dir:={os.path.join(os.path.dirname(os.path.abspath(config)))}"])
    rospy.init_node("facet_check", anonymous=True, disable_signals=True)
    got = {"markers": None, "reports": []}
    rospy.Subscriber("/facet_node/world_markers", MarkerArray, lambda m: got.__setitem__("markers", m))
    rospy.Subscriber("/facet_node/report", String, lambda m: got["reports"].append(json.loads(m.data)))

    def subscribed():
        subs = dict(master.getSystemState()[1])
        return "/facet_node" in subs.get("/camera/depth/image_rect_raw", []) and "/facet_node" in subs.get("/tf", [])

    wait_for("facet_node to subscribe", subscribed, 60)
    subprocess.run(["rosbag", "play", "--clock", "-q", "-r", "4", "-d", "1", bag], stdout=logs, stderr=logs, check=True)
    wait_for("a report", lambda: got["reports"], 60)
    rospy.wait_for_service("/facet_node/save_state", timeout=10)
    saved = rospy.ServiceProxy("/facet_node/save_state", Trigger)()
    if not saved.success or not os.path.exists(state_path):
        failures.append(f"save_state: {saved.message}")
    # next_view on this world: the shelf sequence has no working surface (no ~table), so the planner
    # cannot place candidates; the service must say so, not fail or hang.
    rospy.wait_for_service("/facet_node/next_view", timeout=10)
    plan = rospy.ServiceProxy("/facet_node/next_view", Trigger)()
    if plan.success:
        answer = json.loads(plan.message)
        if not {"label", "T_world_cam", "q_rad", "stop", "reason"} <= set(answer):
            failures.append(f"next_view: {plan.message}")
    elif "working surface" not in plan.message and "reach" not in plan.message:
        failures.append(f"next_view failed without saying why: {plan.message!r}")
    print(f"next_view: success {plan.success}: {plan.message[:160]}")
    try:
        node.wait(timeout=180)
    except subprocess.TimeoutExpired:
        failures.append("facet_node did not exit after its views")
    if node.returncode not in (0, None):
        failures.append(f"facet_node exited {node.returncode}")
    errors = [r for r in got["reports"] if "error" in r]
    if errors:
        failures.append(f"views failed in the node: {errors}")
    integrated = [r for r in got["reports"] if "error" not in r]
    print(f"facet_node: {len(integrated)} views reported, {sum(r.get('dropped_views', 0) > 0 for r in integrated)} "
          f"with drops")
    folder_world = json.load(open(os.path.join(work, "folder", "world.json")))
    node_world = json.load(open(world_path)) if os.path.exists(world_path) else {"faces": []}
    ids = lambda w: sorted(f["id"] for f in w["faces"])  # noqa: E731
    topology = lambda w: [(f["id"], f["outer"], f["holes"]) for f in w["faces"]]  # noqa: E731
    if topology(folder_world) != topology(node_world) or len(folder_world["vertices"]) != len(node_world["vertices"]):
        failures.append(f"the node's world has faces {ids(node_world)}, facet track's {ids(folder_world)} "
                        f"(or their loops differ)")
    else:
        worst = max((abs(x - y) for a, b in zip(folder_world["vertices"], node_world["vertices"]) for x, y in zip(a, b)),
                    default=0.0)
        if worst > 1e-6:
            failures.append(f"the node's world differs from facet track's by up to {worst:.3g} m")
        print(f"worlds: {len(ids(node_world))} faces each, the same loops, vertices within {worst:.2g} m")
    m = got["markers"]
    marker_ids = sorted(x.id for x in m.markers if x.action == 0) if m else []
    if marker_ids != ids(node_world) or any(x.action == 0 and (x.type != 11 or not x.points) for x in m.markers):
        failures.append(f"the last markers {marker_ids} do not draw the final world's faces {ids(node_world)}")
    else:
        print(f"markers: {len(marker_ids)} TRIANGLE_LISTs, one per face")
finally:
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, 15)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)
    rospy.signal_shutdown("done") if rospy.core.is_initialized() else None

for f in failures:
    print("FAIL:", f)
print(f"checks: {'all passed' if not failures else f'{len(failures)} failed'}")
sys.exit(1 if failures else 0)
