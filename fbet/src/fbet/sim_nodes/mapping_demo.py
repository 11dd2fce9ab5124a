"""mapping_demo: follows a mapping run (sim_camera or tum_player into fbet_server), prints progress,
and at the end prints a summary and saves the map."""
import os
import threading
import time

import numpy as np
import rospy
from fbet.msg import MapUpdate
from fbet.srv import GetChanges, SaveMap
from std_msgs.msg import Bool

from fbet.core import grid
from fbet.nodes.map_client import Persistent
from fbet.sim import world as world_mod


def main():
    rospy.init_node("mapping_demo")
    output_dir = os.path.abspath(os.path.expanduser(rospy.get_param("~output_dir", "fbet_output")))
    world_name = rospy.get_param("~world", "")
    progress_every = int(rospy.get_param("~progress_every", 20))
    world = world_mod.load_world(world_name) if world_name else None
    done = threading.Event()
    updates = []
    wall_start = [None]

    def on_update(msg):
        if wall_start[0] is None:
            wall_start[0] = time.time()
        updates.append((msg.header.stamp.to_sec(), time.time(), msg.changed_cells, msg.points_inserted))
        if len(updates) % progress_every == 0:
            rospy.loginfo(
                "frame %4d  t = %6.2f s  changed cells %6d  points %6d",
                len(updates),
                updates[-1][0] - updates[0][0],
                msg.changed_cells,
                msg.points_inserted,
            )

    rospy.Subscriber("map_updates", MapUpdate, on_update, queue_size=100)
    rospy.Subscriber("sensor_done", Bool, lambda msg: msg.data and done.set(), queue_size=1)
    while not done.wait(0.2):
        if rospy.is_shutdown():
            return
    time.sleep(0.5)  # let the last update arrive

    rospy.wait_for_service("get_changes", 30.0)
    answer = Persistent("get_changes", GetChanges)(all_known=True)
    keys, states = grid.expand_leaves(
        *grid.leaves_of(answer.points, answer.sizes, answer.resolution),
        np.frombuffer(answer.states, dtype=np.uint8)
    )
    points = grid.centers_of(keys, answer.resolution)
    os.makedirs(output_dir, exist_ok=True)
    map_path = os.path.join(output_dir, "map.bt")
    saved = rospy.ServiceProxy("save_map", SaveMap)(path=map_path, overwrite=True)  # its own output folder
    wall = (updates[-1][1] - wall_start[0]) if updates else 0.0
    lines = [
        "fbet mapping run",
        "  frames inserted        %d" % len(updates),
        "  simulated time         %.2f s" % ((updates[-1][0] - updates[0][0]) if updates else 0.0),
        "  wall time              %.2f s (%.1f frames/s through the pipeline)"
        % (wall, len(updates) / max(wall, 1e-9)),
        "  resolution             %.3f m" % answer.resolution,
        "  known cells            %d (free %d, occupied %d)"
        % (len(states), np.sum(states == MapUpdate.FREE), np.sum(states == MapUpdate.OCCUPIED)),
    ]
    if world is not None:
        free_world = world.free_cell_centers(answer.resolution)
        lines.append(
            "  coverage of free space %.1f %% of %d cells"
            % (
                100.0 * grid.coverage(points[states != MapUpdate.UNKNOWN], free_world, answer.resolution),
                len(free_world),
            )
        )
    lines.append(
        "  map                    %s" % (map_path if saved.success else "not saved: " + saved.message)
    )
    summary = "\n".join(lines)
    with open(os.path.join(output_dir, "summary.txt"), "w") as f:
        f.write(summary + "\n")
    print(summary, flush=True)
    rospy.signal_shutdown("run complete")
