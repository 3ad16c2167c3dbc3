#!/usr/bin/env python3
"""The original work's shaking trial, run as the original ran it, in PyBullet.

A reference for `ngdf::grasps::shake`: the same objects (an ngdf asset folder: its convex parts,
its mass properties) and the same candidates (an ngdf grasp table) go through the protocol of the
original code (its `collect_grasps`), so the two simulators' labels can be compared grasp by
grasp. What the original did, and this script does too:

- PyBullet at 1 kHz, gravity off, the whole Franka Panda (pybullet_data's URDF, fixed base, self
  collision on) held by its joints' position motors with the original's soft gains (position
  gain 0.01, velocity gain 1.0, force limit 250 on every joint): a commanded motion lags its
  target by about 0.1 s. The fingers are geared to each other (ratio -1, erp 0.1, force 50).
- The object: 0.5 kg, lateral friction 0.9, restitution 0.1, no spinning or rolling friction;
  the finger pads' friction is the URDF's 1.0. The object is placed so that the candidate grasp
  coincides with the hand link's frame at the start joints.
- Stages, stopping at the first failure, each scored by the original's reward (both fingers
  open more than 1 mm):
  1. close: the fingers commanded shut for 130 steps;
  2. linear: the hand's target moves 0.15 m along world -z (the approach axis, the hand facing
     down) by inverse kinematics in 150 steps, then 0.15 m back in 150, each leg starting from
     where the hand really is;
  3. roll: joint 7's target turns +180 deg in 150 steps, then -180 deg from where it is;
  4. the linear shake again, two simulation steps per target (half speed).

Two deliberate differences, both the original's intent rather than its accident: the object is
placed against the hand link's frame (the original read the link's centre of mass), and joint 7
keeps the Panda's limit of +-2.8973 rad (pybullet_data's URDF has +-2.9671).

Usage (after scripts/setup-pybullet.sh):
    ~/.cache/ngdf/pybullet-venv/bin/python tools/pybullet_reference/shake.py \
        --object runs/objects/mug_0 --grasps runs/grasps/mug_0 --out runs/reference/mug_0.csv

Writes one row per grasp: id, success (0/1), failed_stage (close, linear, roll, slow_linear or
empty), the two finger openings at the end (m), and the hand's reached linear and roll amplitudes
of the first shakes (m, rad).
"""

import argparse
import csv
import json
import math
import multiprocessing
import os
import sys
import tempfile
import time

import numpy as np
import pyarrow.parquet as pq
import pybullet as p
import pybullet_data

TIMESTEP_S = 1.0 / 1000.0
CLOSE_STEPS = 130
SHAKE_STEPS = 150
LINEAR_M = 0.15
ROLL_RAD = math.pi
POSITION_GAIN = 0.01
VELOCITY_GAIN = 1.0
MAX_FORCE = 250.0
MIN_FINGER_M = 0.001
JOINT7_LIMIT_RAD = 2.8973
# The original's start joints ("gripper faces down"), arm then fingers.
INIT_ARM = [
    -0.331397102886776,
    -0.4084196878153061,
    0.27958348738965677,
    -2.100158152658163,
    0.10297468164759681,
    1.7272912586478788,
    0.6990357829811057,
]
INIT_FINGER = 0.0399


def quat_wxyz_to_xyzw(q):
    return [q[1], q[2], q[3], q[0]]


def object_urdf(asset_dir, out_dir):
    """A URDF of the asset's convex parts, each its own collision mesh (PyBullet keeps each as
    a convex hull), with the manifest's mass, centroid and inertia."""
    manifest = json.load(open(os.path.join(asset_dir, "manifest.json")))
    parts = manifest["decomposition"][1]["parts"]
    c = manifest["centroid_m"]
    inertia = manifest["inertia_kg_m2"]
    mass = manifest["physics"]["mass_kg"]
    collisions = "\n".join(
        f'    <collision><geometry><mesh filename="{os.path.abspath(os.path.join(asset_dir, f"part_{i:03d}.obj"))}"/>'
        "</geometry></collision>"
        for i in range(parts)
    )
    text = f"""<?xml version="1.0"?>
<robot name="{manifest['name']}">
  <link name="base">
    <inertial>
      <origin xyz="{c[0]} {c[1]} {c[2]}" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{inertia[0][0]}" ixy="{inertia[0][1]}" ixz="{inertia[0][2]}"
               iyy="{inertia[1][1]}" iyz="{inertia[1][2]}" izz="{inertia[2][2]}"/>
    </inertial>
{collisions}
  </link>
</robot>
"""
    path = os.path.join(out_dir, "object.urdf")
    open(path, "w").write(text)
    return path, np.array(c)


def read_grasps(table_dir):
    t = pq.read_table(os.path.join(table_dir, "grasps.parquet")).to_pydict()
    rows = []
    for i in range(len(t["id"])):
        pos = [t["px"][i], t["py"][i], t["pz"][i]]
        quat = [t["qw"][i], t["qx"][i], t["qy"][i], t["qz"][i]]
        rows.append((t["id"][i], np.array(pos), np.array(quat)))
    return rows


def pose_matrix(pos, quat_xyzw):
    m = np.eye(4)
    m[:3, :3] = np.array(p.getMatrixFromQuaternion(quat_xyzw)).reshape(3, 3)
    m[:3, 3] = pos
    return m


def matrix_to_pos_quat_xyzw(m):
    r = m[:3, :3]
    # Shepperd's method.
    tr = np.trace(r)
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    return list(m[:3, 3]), [x, y, z, w]


class Rig:
    """The Panda and one object in a PyBullet world, as the original set them up."""

    def __init__(self, urdf, centroid):
        p.connect(p.DIRECT)
        p.resetSimulation()
        p.setTimeStep(TIMESTEP_S)
        p.setGravity(0, 0, 0)
        p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.robot = p.loadURDF(
            "franka_panda/panda.urdf", [0, 0, 0], [0, 0, 0, 1], useFixedBase=True, flags=p.URDF_USE_SELF_COLLISION
        )
        names = {p.getJointInfo(self.robot, j)[1].decode(): j for j in range(p.getNumJoints(self.robot))}
        self.arm = [names[f"panda_joint{k}"] for k in range(1, 8)]
        self.fingers = [names["panda_finger_joint1"], names["panda_finger_joint2"]]
        self.hand = names["panda_hand_joint"]  # its child link is panda_hand
        self.movable = [j for j in range(p.getNumJoints(self.robot)) if p.getJointInfo(self.robot, j)[2] != p.JOINT_FIXED]
        p.changeDynamics(self.robot, self.arm[6], jointLowerLimit=-JOINT7_LIMIT_RAD, jointUpperLimit=JOINT7_LIMIT_RAD)
        for j in range(p.getNumJoints(self.robot)):
            p.changeDynamics(self.robot, j, linearDamping=0, angularDamping=0)
        gear = p.createConstraint(
            self.robot,
            self.fingers[0],
            self.robot,
            self.fingers[1],
            jointType=p.JOINT_GEAR,
            jointAxis=[1, 0, 0],
            parentFramePosition=[0, 0, 0],
            childFramePosition=[0, 0, 0],
        )
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50)
        self.object = p.loadURDF(urdf, [0, 0, -2], [0, 0, 0, 1])
        p.changeDynamics(
            self.object, -1, restitution=0.1, mass=0.5, spinningFriction=0, rollingFriction=0, lateralFriction=0.9
        )
        self.centroid = centroid

    def command(self, arm, finger):
        targets = list(arm) + [finger, finger]
        joints = self.arm + self.fingers
        p.setJointMotorControlArray(
            self.robot,
            joints,
            p.POSITION_CONTROL,
            targetPositions=targets,
            forces=[MAX_FORCE] * len(joints),
            positionGains=[POSITION_GAIN] * len(joints),
            velocityGains=[VELOCITY_GAIN] * len(joints),
        )

    def arm_q(self):
        return [s[0] for s in p.getJointStates(self.robot, self.arm)]

    def finger_q(self):
        return [s[0] for s in p.getJointStates(self.robot, self.fingers)]

    def hand_pose(self):
        s = p.getLinkState(self.robot, self.hand, computeForwardKinematics=True)
        return s[4], s[5]  # the link frame (not its centre of mass)

    def reset(self, hand_in_object):
        for j, q in zip(self.arm, INIT_ARM):
            p.resetJointState(self.robot, j, q, 0.0)
        for j in self.fingers:
            p.resetJointState(self.robot, j, INIT_FINGER, 0.0)
        self.command(INIT_ARM, INIT_FINGER)
        pos, orn = self.hand_pose()
        world_hand = pose_matrix(pos, orn)
        world_object = world_hand @ np.linalg.inv(hand_in_object)
        com = world_object[:3, :3] @ self.centroid + world_object[:3, 3]
        _, q = matrix_to_pos_quat_xyzw(world_object)
        p.resetBasePositionAndOrientation(self.object, list(com), q)
        p.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0])

    def holds(self):
        return min(self.finger_q()) > MIN_FINGER_M

    def ik(self, pos, orn):
        q = p.calculateInverseKinematics(self.robot, self.hand, pos, orn, maxNumIterations=20)
        # calculateInverseKinematics answers for every movable joint, in joint order.
        by_joint = dict(zip(self.movable, q))
        return [by_joint[j] for j in self.arm]

    def linear_shake(self, delta_z, steps_per_target):
        pos, _ = self.hand_pose()
        for t in range(SHAKE_STEPS):
            arm = self.ik((pos[0], pos[1], pos[2] + t * delta_z), [1, 0, 0, 0])
            self.command(arm, 0.0)
            for _ in range(steps_per_target):
                p.stepSimulation()

    def rot_shake(self, delta):
        arm = self.arm_q()
        for _ in range(SHAKE_STEPS):
            arm[6] += delta / SHAKE_STEPS
            self.command(arm, 0.0)
            p.stepSimulation()

    def trial(self, hand_in_object):
        """Runs the original's trial; returns (success, failed stage, reach)."""
        self.reset(hand_in_object)
        start_pos, _ = self.hand_pose()
        self.command(INIT_ARM, 0.0)
        for _ in range(CLOSE_STEPS):
            p.stepSimulation()
        reach = {"linear_m": 0.0, "roll_rad": 0.0}
        if not self.holds():
            return False, "close", reach
        self.linear_shake(-LINEAR_M / SHAKE_STEPS, 1)
        reach["linear_m"] = abs(self.hand_pose()[0][2] - start_pos[2])
        self.linear_shake(LINEAR_M / SHAKE_STEPS, 1)
        if not self.holds():
            return False, "linear", reach
        q7 = self.arm_q()[6]
        self.rot_shake(ROLL_RAD)
        reach["roll_rad"] = abs(self.arm_q()[6] - q7)
        self.rot_shake(-ROLL_RAD)
        if not self.holds():
            return False, "roll", reach
        self.linear_shake(-LINEAR_M / SHAKE_STEPS, 2)
        self.linear_shake(LINEAR_M / SHAKE_STEPS, 2)
        if not self.holds():
            return False, "slow_linear", reach
        return True, "", reach


def run_chunk(urdf, centroid, grasps):
    rig = Rig(urdf, centroid)
    rows = []
    for gid, pos, quat in grasps:
        m = pose_matrix(pos, quat_wxyz_to_xyzw(quat))
        ok, stage, reach = rig.trial(m)
        f = rig.finger_q()
        rows.append([gid, int(ok), stage, f"{f[0]:.6f}", f"{f[1]:.6f}", f"{reach['linear_m']:.4f}", f"{reach['roll_rad']:.4f}"])
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--object", required=True, help="ngdf object asset folder")
    ap.add_argument("--grasps", required=True, help="ngdf grasp table folder (grasps.parquet)")
    ap.add_argument("--out", required=True, help="CSV to write")
    ap.add_argument("--limit", type=int, default=0, help="only the first N grasps (0: all)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: every core)")
    args = ap.parse_args()
    grasps = read_grasps(args.grasps)
    if args.limit:
        grasps = grasps[: args.limit]
    with tempfile.TemporaryDirectory() as tmp:
        urdf, centroid = object_urdf(args.object, tmp)
        start = time.time()
        # Each worker its own PyBullet world; a trial resets everything it touches, so the
        # labels do not depend on the split.
        chunks = [grasps[k :: args.workers] for k in range(args.workers)]
        with multiprocessing.Pool(args.workers) as pool:
            parts = pool.starmap(run_chunk, [(urdf, centroid, c) for c in chunks])
        rows = sorted((r for part in parts for r in part), key=lambda r: r[0])
        secs = time.time() - start
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp_out = args.out + ".tmp"
    with open(tmp_out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "success", "failed_stage", "finger1_m", "finger2_m", "reached_linear_m", "reached_roll_rad"])
        w.writerows(rows)
    os.replace(tmp_out, args.out)
    n = len(rows)
    pos = sum(r[1] for r in rows)
    print(
        f"{n} trials in {secs:.1f} s on {args.workers} processes ({n / max(secs, 1e-9) / args.workers:.1f} trials/s/core); "
        f"{pos} held ({100.0 * pos / max(n, 1):.0f}%)",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
