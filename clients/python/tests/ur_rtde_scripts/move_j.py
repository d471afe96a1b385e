"""A ur_rtde script: moveJ to a start, then moveJ_IK to a TCP pose. Only the import changed."""
import json
import sys

from urmotion.compat.rtde_control import RTDEControlInterface as RTDEControl  # was: from rtde_control import ...
from urmotion.compat.rtde_receive import RTDEReceiveInterface as RTDEReceive  # was: from rtde_receive import ...

rtde_c = RTDEControl(sys.argv[1])
rtde_r = RTDEReceive(sys.argv[1])

start = [-0.3, -1.4, 1.5, -1.7, -1.57, 0.2]
ok_j = rtde_c.moveJ(start, 1.05, 1.4)
reached_j = rtde_r.getActualQ()

pose = rtde_c.getForwardKinematics([-0.5, -1.2, 1.3, -1.6, -1.57, 0.0])
ok_ik = rtde_c.moveJ_IK(pose, 0.5, 1.0)
reached_pose = rtde_r.getActualTCPPose()

rtde_c.stopScript()
print(json.dumps({"ok_j": ok_j, "start": start, "reached_j": reached_j, "ok_ik": ok_ik, "pose": pose,
                  "reached_pose": reached_pose, "steady": rtde_c.isSteady()}))
