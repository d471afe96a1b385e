"""A ur_rtde servoL loop: the TCP along a 5 cm circle at 500 Hz. Only the import changed."""
import json
import math
import sys

from urmotion.compat import rtde_control, rtde_receive  # was: import rtde_control, rtde_receive

rtde_c = rtde_control.RTDEControlInterface(sys.argv[1], 500.0)
rtde_r = rtde_receive.RTDEReceiveInterface(sys.argv[1])

rtde_c.moveJ([-0.3, -1.4, 1.5, -1.7, -1.57, 0.2])
start = rtde_r.getActualTCPPose()
radius = 0.05
center = [start[0] - radius, start[1], start[2]]
dt = 1.0 / 500
samples = []
for i in range(1000):  # one turn in 2 s
    t_start = rtde_c.initPeriod()
    angle = 2 * math.pi * i / 1000
    pose = [center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle), center[2]] + start[3:]
    rtde_c.servoL(pose, 0.5, 0.5, dt, 0.1, 300)
    samples.append(rtde_r.getActualTCPPose())
    rtde_c.waitPeriod(t_start)
rtde_c.servoStop()
rtde_c.stopScript()
print(json.dumps({"center": center, "radius": radius, "start": start, "samples": samples}))
