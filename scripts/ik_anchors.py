#!/usr/bin/env python3
"""The anchors BENCHMARKS.md compares urmotion's closed-form IK with, on the same UR10 and
the same kind of poses: Robotics Toolbox's numerical IK (its C++ `ik_LM` and its Python
`ikine_LM`) and Pinocchio's numerical IK (the CLIK loop of its documentation, on its C++
kinematics). Each is one solution per call, from a fixed start; urmotion returns all eight.

    python3 -m venv /tmp/ik && /tmp/ik/bin/pip install pin roboticstoolbox-python
    /tmp/ik/bin/python scripts/ik_anchors.py [--poses 200]
"""
import argparse
import statistics
import time

import numpy as np

UR10 = dict(d=[0.1273, 0, 0, 0.163941, 0.1157, 0.0922], a=[0, -0.612, -0.5723, 0, 0, 0],
            alpha=[np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0])


def dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def fk(q):
    t = np.eye(4)
    for i in range(6):
        t = t @ dh(q[i], UR10["d"][i], UR10["a"][i], UR10["alpha"][i])
    return t


def median_us(samples):
    return statistics.median(samples) * 1e6


def robotics_toolbox(poses, q0):
    import roboticstoolbox as rtb
    from spatialmath import SE3

    robot = rtb.models.DH.UR10()
    ets = robot.ets()
    fast, slow, solved = [], [], 0
    for t in poses:
        start = time.perf_counter()
        solution = ets.ik_LM(t, q0=q0, ilimit=100, slimit=1, tol=1e-10)
        fast.append(time.perf_counter() - start)
        solved += bool(solution.success)
    for t in poses[:50]:
        start = time.perf_counter()
        robot.ikine_LM(SE3(t, check=False), q0=q0, tol=1e-10)
        slow.append(time.perf_counter() - start)
    return fast, slow, solved


def pinocchio_clik(poses, q0):
    import pinocchio as pin

    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i in range(6):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i + 1}")
        link = dh(0.0, UR10["d"][i], UR10["a"][i], UR10["alpha"][i])
        placement = pin.SE3(link[:3, :3], link[:3, 3])
    tip = model.addFrame(pin.Frame("tool0", parent, 0, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    times, solved = [], 0
    for t in poses:
        target = pin.SE3(t[:3, :3], t[:3, 3])
        q = np.array(q0, dtype=float)
        start = time.perf_counter()
        for _ in range(200):
            pin.framesForwardKinematics(model, data, q)
            error = pin.log(data.oMf[tip].actInv(target)).vector
            if np.linalg.norm(error) < 1e-10:
                solved += 1
                break
            jacobian = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL)
            step = -jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-12 * np.eye(6), -error)
            q = pin.integrate(model, q, step)
        times.append(time.perf_counter() - start)
    return times, solved


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--poses", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    q0 = np.array([0.4, -1.3, 1.7, -1.9, -1.6, 0.2])
    # Poses near the start, as a move's target would be: a start-to-solution distance of ~0.3 rad.
    poses = [fk(q0 + rng.uniform(-0.3, 0.3, 6)) for _ in range(args.poses)]
    fast, slow, rtb_solved = robotics_toolbox(poses, q0)
    pin_times, pin_solved = pinocchio_clik(poses, q0)
    print(f"poses: {len(poses)}, one solution per call, tolerance 1e-10")
    print(f"Robotics Toolbox ik_LM (C++):         median {median_us(fast):8.1f} us  ({rtb_solved}/{len(poses)} solved)")
    print(f"Robotics Toolbox ikine_LM (Python):   median {median_us(slow):8.1f} us  (50 poses)")
    print(f"Pinocchio CLIK (Python loop, C++ FK): median {median_us(pin_times):8.1f} us  ({pin_solved}/{len(poses)} solved)")


if __name__ == "__main__":
    main()
