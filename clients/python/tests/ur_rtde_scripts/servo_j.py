"""ur_rtde's servoJ example: a 500 Hz loop with initPeriod/waitPeriod. Only the import changed."""
import json
import sys
import time

from urmotion.compat import rtde_control, rtde_receive  # was: import rtde_control, rtde_receive

rtde_c = rtde_control.RTDEControlInterface(sys.argv[1], 500.0)
rtde_r = rtde_receive.RTDEReceiveInterface(sys.argv[1])

# Parameters
velocity = 0.5
acceleration = 0.5
dt = 1.0 / 500  # 2ms
lookahead_time = 0.1
gain = 300
joint_q = [-0.3, -1.4, 1.5, -1.7, -1.57, 0.2]

# Move to initial joint position with a regular moveJ
rtde_c.moveJ(joint_q)

targets, actual, starts = [], [], []
# Execute 500Hz control loop for 2 seconds, each cycle is 2ms
for i in range(1000):
    t_start = rtde_c.initPeriod()
    starts.append(time.monotonic())
    rtde_c.servoJ(joint_q, velocity, acceleration, dt, lookahead_time, gain)
    targets.append(list(joint_q))
    actual.append(rtde_r.getActualQ())
    joint_q[0] += 0.001
    joint_q[1] += 0.001
    rtde_c.waitPeriod(t_start)

rtde_c.servoStop()
final = rtde_r.getActualQ()
rtde_c.stopScript()
print(json.dumps({"starts": starts, "targets": targets, "actual": actual, "final": final,
                  "last_target": targets[-1], "steady": rtde_c.isSteady()}))
