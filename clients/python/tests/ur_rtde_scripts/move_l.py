"""A ur_rtde moveL script: 10 cm up from the actual TCP pose and back. Only the import changed."""
import json
import sys

from urmotion.compat import rtde_control, rtde_receive  # was: import rtde_control, rtde_receive

rtde_c = rtde_control.RTDEControlInterface(sys.argv[1])
rtde_r = rtde_receive.RTDEReceiveInterface(sys.argv[1])

rtde_c.moveJ([-0.3, -1.4, 1.5, -1.7, -1.57, 0.2])
start = rtde_r.getActualTCPPose()
up = list(start)
up[2] += 0.10
# On the arm's clock (the controller's timestamp): a loaded machine stretches wall time, not it.
t0 = rtde_r.getTimestamp()
ok_up = rtde_c.moveL(up, 0.25, 1.2)
took = rtde_r.getTimestamp() - t0
reached_up = rtde_r.getActualTCPPose()
ok_back = rtde_c.moveL(start, 0.25, 1.2)
reached_back = rtde_r.getActualTCPPose()
rtde_c.stopScript()
print(json.dumps({"start": start, "up": up, "ok_up": ok_up, "took": took, "reached_up": reached_up,
                  "ok_back": ok_back, "reached_back": reached_back}))
