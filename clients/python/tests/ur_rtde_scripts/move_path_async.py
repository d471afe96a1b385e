"""ur_rtde's movePath example: an asynchronous blended path, watched through
getAsyncOperationProgress. Only the import changed (the poses suit a UR10)."""
import json
import sys
import time

from urmotion.compat.rtde_control import Path, PathEntry  # was: from rtde_control import Path, PathEntry
from urmotion.compat.rtde_control import RTDEControlInterface as RTDEControl  # was: from rtde_control import ...
from urmotion.compat.rtde_receive import RTDEReceiveInterface as RTDEReceive  # was: from rtde_receive import ...

rtde_c = RTDEControl(sys.argv[1])
rtde_r = RTDEReceive(sys.argv[1])

path = Path()
vel = 0.5
acc = 4.0
blend = 0.05
path.addEntry(PathEntry(PathEntry.MoveJ, PathEntry.PositionTcpPose, [-0.6, -0.3, 0.4, 0, 3.14, 0, vel, acc, 0.0]))
path.addEntry(PathEntry(PathEntry.MoveL, PathEntry.PositionTcpPose, [-0.6, -0.3, 0.6, 0, 3.14, 0, vel, acc, blend]))
path.addEntry(PathEntry(PathEntry.MoveL, PathEntry.PositionTcpPose, [-0.6, -0.5, 0.6, 0, 3.14, 0, vel, acc, blend]))
path.addEntry(PathEntry(PathEntry.MoveL, PathEntry.PositionTcpPose, [-0.6, -0.5, 0.4, 0, 3.14, 0, vel, acc, blend]))
path.addEntry(PathEntry(PathEntry.MoveL, PathEntry.PositionTcpPose, [-0.6, -0.3, 0.4, 0, 3.14, 0, vel, acc, 0.0]))

# Send a linear path with blending in between - (currently uses separate script)
rtde_c.movePath(path, True)

# Wait for start of asynchronous operation
while rtde_c.getAsyncOperationProgress() < 0:
    time.sleep(0.010)
print("Async path started.. ", file=sys.stderr)

# Wait for end of asynchronous operation
waypoint = -1
progress, positions = [], []
while rtde_c.getAsyncOperationProgress() >= 0:
    time.sleep(0.010)
    new_waypoint = rtde_c.getAsyncOperationProgress()
    positions.append(rtde_r.getActualTCPPose()[:3])
    if new_waypoint != waypoint:
        waypoint = new_waypoint
        progress.append(waypoint)
        print("Moving to path waypoint ", waypoint, file=sys.stderr)

print("Async path finished...\n\n", file=sys.stderr)
final = rtde_r.getActualTCPPose()
rtde_c.stopScript()
print(json.dumps({"progress": progress, "positions": positions, "final": final,
                  "waypoints": [e.parameters[:6] for e in path.waypoints()], "blend": blend}))
