"""ur_rtde's `rtde_receive` (1.6) over urmotion's gRPC: `RTDEReceiveInterface` follows the
robot's state stream at `frequency` (default the robot's cycle) in a thread, as ur_rtde's
receive thread does, and its getters read the latest sample."""
from __future__ import annotations

import threading
import time
from typing import List, Optional

import numpy as np

from ..client import UrmotionError
from ._connection import connect, newest, pose_vector, rotation_vector

# ur_rtde's robot and safety mode codes (UR's RTDE `robot_mode`, `safety_mode`).
ROBOT_MODE_IDLE = 5
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7
# How long the constructor waits for the first sample (s).
FIRST_SAMPLE_TIMEOUT = 5.0


class RTDEReceiveInterface:
    """ur_rtde's receive interface, over urmotion. `hostname` is urmotion's address."""

    def __init__(self, hostname: str, frequency: float = -1.0, variables: List[str] = (), verbose: bool = False,
                 use_upper_range_registers: bool = False, rt_priority: int = 0):
        self._hostname = hostname
        self._frequency = frequency
        self._lock = threading.Lock()
        self._latest = None
        self._tcp_speed = [0.0] * 6
        self._error: Optional[UrmotionError] = None
        self._start()

    def _start(self) -> None:
        self._client, robot = connect(self._hostname)
        self._key = (self._client.addr, self._client.robot)
        self._rate = self._frequency if self._frequency > 0 else robot["rate_hz"]
        self._first = threading.Event()
        self._thread = threading.Thread(target=self._follow, args=(self._client,), daemon=True)
        self._thread.start()
        if not self._first.wait(FIRST_SAMPLE_TIMEOUT):
            raise RuntimeError(f"no state from urmotion at {self._hostname} within {FIRST_SAMPLE_TIMEOUT} s")

    def _follow(self, client) -> None:
        previous = None
        try:
            for state in client.stream_state(rate=self._rate):
                speed = self._tcp_speed
                if previous is not None:
                    dt = (state.backend_time or state.time) - (previous.backend_time or previous.time)
                    if dt > 0:
                        linear = (state.pose.position - previous.pose.position) / dt
                        turn = state.pose.rotation @ previous.pose.rotation.T
                        angular = rotation_vector(turn) / dt
                        speed = [float(v) for v in np.concatenate([linear, angular])]
                with self._lock:
                    self._latest, self._tcp_speed = state, speed
                previous = state
                self._first.set()
        except UrmotionError as error:
            self._error = error
        except ValueError:  # the channel was closed under the stream
            pass

    def _state(self):
        with self._lock:
            state = self._latest
        state = newest(self._key, state)
        if state is None:
            raise RuntimeError("RTDEReceiveInterface: not connected")
        return state

    def getActualQ(self) -> List[float]:
        return self._state().joints.tolist()

    def getActualQd(self) -> List[float]:
        return self._state().joint_velocities.tolist()

    def getTargetQ(self) -> List[float]:
        """Where the service sends the joints (the loop's commanded joints)."""
        s = self._state()
        return (s.commanded_joints if s.commanded_joints is not None and len(s.commanded_joints) else s.joints).tolist()

    def getTargetQd(self) -> List[float]:
        return self._state().commanded_velocities.tolist()

    def getActualTCPPose(self) -> List[float]:
        s = self._state()
        return pose_vector(s.pose.position, s.pose.rotation)

    def getActualTCPSpeed(self) -> List[float]:
        """The TCP's twist [vx, vy, vz, wx, wy, wz] (base frame), from consecutive samples."""
        self._state()
        with self._lock:
            return list(self._tcp_speed)

    def getTimestamp(self) -> float:
        """The arm's clock (s): the controller's timestamp over RTDE, simulation time otherwise."""
        s = self._state()
        return s.backend_time if s.backend_time is not None else s.time

    def getRobotMode(self) -> int:
        """7 (running) while the service drives the arm; 5 (idle) in fault."""
        return ROBOT_MODE_IDLE if self._state().mode in ("fault", "recovering") else ROBOT_MODE_RUNNING

    def getSafetyMode(self) -> int:
        """1 (normal), 3 (protective stop) or 7 (emergency stop), from the service's fault."""
        fault = (self._state().fault or "").lower()
        if "emergency" in fault:
            return SAFETY_MODE_ROBOT_EMERGENCY_STOP
        if "protective" in fault:
            return SAFETY_MODE_PROTECTIVE_STOP
        return SAFETY_MODE_NORMAL

    def isProtectiveStopped(self) -> bool:
        return self.getSafetyMode() == SAFETY_MODE_PROTECTIVE_STOP

    def isEmergencyStopped(self) -> bool:
        return self.getSafetyMode() == SAFETY_MODE_ROBOT_EMERGENCY_STOP

    def getSpeedScaling(self) -> float:
        """The controller's speed fraction (slider × scaling over RTDE; 1 otherwise)."""
        return float(self._state().speed_fraction)

    def isConnected(self) -> bool:
        return self._client is not None and self._thread.is_alive()

    def disconnect(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def reconnect(self) -> bool:
        self.disconnect()
        self._start()
        return True

    def __getattr__(self, name: str):
        # Any other ur_rtde getter (IO, forces, registers...) is named, not silently absent.
        if name.startswith(("get", "is")) and not name.startswith("__"):
            def method(*args, **kwargs):
                raise NotImplementedError(f"RTDEReceiveInterface.{name}: urmotion does not stream this")

            return method
        raise AttributeError(name)


__all__ = ["RTDEReceiveInterface"]
