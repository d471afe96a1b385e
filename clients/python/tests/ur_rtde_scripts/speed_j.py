"""ur_rtde's speedJ example: a joint-speed ramp at 500 Hz. Only the import changed."""
import json
import sys

from urmotion.compat.rtde_control import RTDEControlInterface  # was: from rtde_control import RTDEControlInterface
from urmotion.compat.rtde_receive import RTDEReceiveInterface  # was: from rtde_receive import RTDEReceiveInterface

rtde_c = RTDEControlInterface(sys.argv[1], 500.0)
rtde_r = RTDEReceiveInterface(sys.argv[1])

# Parameters
acceleration = 0.5
dt = 1.0 / 500  # 2ms
joint_q = [-0.3, -1.4, 1.5, -1.7, -1.57, 0.2]
joint_speed = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

# Move to initial joint position with a regular moveJ
rtde_c.moveJ(joint_q)

commanded, measured = [], []
# Execute 500Hz control loop for 2 seconds, each cycle is 2ms
for i in range(1000):
    t_start = rtde_c.initPeriod()
    rtde_c.speedJ(joint_speed, acceleration, dt)
    commanded.append(list(joint_speed))
    measured.append(rtde_r.getActualQd())
    joint_speed[0] += 0.0005
    joint_speed[1] += 0.0005
    rtde_c.waitPeriod(t_start)

at_end = rtde_r.getActualQd()
rtde_c.speedStop()
after = rtde_r.getActualQd()
steady = rtde_c.isSteady()
rtde_c.stopScript()
print(json.dumps({"commanded": commanded, "measured": measured, "at_end": at_end, "after": after,
                  "steady": steady}))
