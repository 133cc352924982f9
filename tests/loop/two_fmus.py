"""A small fixed-step master for GpDmp.fmu and MujocoArm.fmu through fmpy, and the
scenario the loop tests, the Rust host and the benchmark share: a demonstration
taught through the arm's physics, then a goal 3 cm from its end executed.

Each communication step (100 Hz) first passes the outputs of both FMUs at the
current time to the other's inputs (GpDmp.q_ref -> arm.q_ref, arm.q_meas ->
GpDmp.q_meas, as the SSP connects them), then steps both: the arm's outputs do not
feed through from its inputs, so there is no algebraic loop to iterate.
"""

from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parents[2]
GPDMP = ROOT / "target" / "fmu" / "GpDmp.fmu"
ARM = ROOT / "target" / "fmu" / "MujocoArm.fmu"
H = 0.01
# The demonstration: from the arm's start posture (its MJCF home) to this reach.
Q_REACH = np.array([0.5, 0.85, 0.2, 1.0, 0.1, 1.1, 0.2])
TEACH_SECONDS = 1.5
GOAL_OFFSET = np.array([0.0, 0.03, 0.0])


def smooth(s):
    """Minimum-jerk time scaling 0 -> 1."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


class Fmu:
    """One FMU instance with by-name access to its variables."""

    def __init__(self, path, name, tmp):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(path), str(tmp)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.time = 0.0

    def refs(self, names):
        return [self.vr[n] for n in names]

    def get(self, names):
        return np.array(self.slave.getReal(self.refs(names)))

    def set(self, names, values):
        self.slave.setReal(self.refs(names), [float(v) for v in values])

    def boolean(self, name):
        return bool(self.slave.getBoolean([self.vr[name]])[0])

    def set_boolean(self, name, value):
        self.slave.setBoolean([self.vr[name]], [bool(value)])

    def step(self):
        self.slave.doStep(currentCommunicationPoint=self.time, communicationStepSize=H)
        self.time += H

    def free(self):
        self.slave.terminate()
        self.slave.freeInstance()


Q_REF = [f"q_ref[{i}]" for i in range(1, 8)]
Q_MEAS = [f"q_meas[{i}]" for i in range(1, 8)]
HAND = ["hand.x", "hand.y", "hand.z"]
HAND_QUAT = ["hand.qw", "hand.qx", "hand.qy", "hand.qz"]


class Scenario:
    """The scenario's moves on any master; a master supplies `step(teacher_q_ref)`,
    `arm_real(names)`, `arm_boolean(name)`, `gpdmp_boolean(name)`,
    `gpdmp_integer(name)`, `set_gpdmp_real(names, values)` and
    `set_gpdmp_boolean(name, value)`. With `teacher_q_ref`, the arm's references come
    from the teacher instead of GpDmp."""

    contact = False
    largest_force = 0.0

    def record_contact(self):
        self.contact |= self.arm_boolean("contact")
        self.largest_force = max(self.largest_force, self.arm_real(["contact_force"])[0])

    def teach(self, q_from, q_to, seconds):
        """The teacher drives the arm's servos along a joint path while teach is high."""
        self.set_gpdmp_boolean("teach", True)
        n = int(round(seconds / H))
        for k in range(n + 1):
            self.step(q_from + (q_to - q_from) * smooth(k / n))
        self.set_gpdmp_boolean("teach", False)
        self.step(q_to)

    def move_teacher(self, q_from, q_to, seconds):
        n = int(round(seconds / H))
        for k in range(n + 1):
            self.step(q_from + (q_to - q_from) * smooth(k / n))

    def execute(self, goal, goal_quat, settle=0.5, timeout=10.0):
        """Sets the goal, raises execute for one step, lets GpDmp drive the arm until
        the movement ends, then holds GpDmp's last reference for `settle` seconds."""
        self.set_gpdmp_real(["goal.x", "goal.y", "goal.z"], goal)
        self.set_gpdmp_real(["goal.qw", "goal.qx", "goal.qy", "goal.qz"], goal_quat)
        self.set_gpdmp_boolean("execute", True)
        self.step()
        self.set_gpdmp_boolean("execute", False)
        started = self.gpdmp_boolean("executing")
        t = 0.0
        while self.gpdmp_boolean("executing") and t < timeout:
            self.step()
            t += H
        for _ in range(int(round(settle / H))):
            self.step()
        return started

    def run(self):
        """Teach one demonstration through the arm, return to the start, execute a goal
        3 cm from the demonstration's end. Returns (goal, final hand position)."""
        start = self.arm_real(Q_MEAS)
        self.move_teacher(start, start, 0.2)
        self.teach(start, Q_REACH, TEACH_SECONDS)
        end = self.arm_real(HAND)
        end_quat = self.arm_real(HAND_QUAT)
        self.move_teacher(Q_REACH, start, 1.5)
        self.move_teacher(start, start, 0.3)
        goal = end + GOAL_OFFSET
        self.executed = self.execute(goal, end_quat)
        return goal, self.arm_real(HAND)


class Loop(Scenario):
    """GpDmp and the arm coupled at 100 Hz by this module's own fmpy master."""

    def __init__(self, tmp):
        self.gpdmp = Fmu(GPDMP, "gpdmp", Path(tmp) / "gpdmp")
        self.arm = Fmu(ARM, "arm", Path(tmp) / "arm")

    def step(self, teacher_q_ref=None):
        """One communication step: exchange the outputs at t, then step both to t + H."""
        q_meas = self.arm.get(Q_MEAS)
        q_ref = self.gpdmp.get(Q_REF) if teacher_q_ref is None else teacher_q_ref
        self.gpdmp.set(Q_MEAS, q_meas)
        self.arm.set(Q_REF, q_ref)
        self.gpdmp.step()
        self.arm.step()
        self.record_contact()

    def arm_real(self, names):
        return self.arm.get(names)

    def arm_boolean(self, name):
        return self.arm.boolean(name)

    def gpdmp_boolean(self, name):
        return self.gpdmp.boolean(name)

    def gpdmp_integer(self, name):
        return self.gpdmp.slave.getInteger([self.gpdmp.vr[name]])[0]

    def set_gpdmp_real(self, names, values):
        self.gpdmp.set(names, values)

    def set_gpdmp_boolean(self, name, value):
        self.gpdmp.set_boolean(name, value)

    def free(self):
        self.gpdmp.free()
        self.arm.free()


def scenario(tmp):
    """The scenario in the fmpy master: (goal, final hand position, loop)."""
    loop = Loop(tmp)
    goal, hand = loop.run()
    return goal, hand, loop


if __name__ == "__main__":
    # The scenario's outcome as JSON, for the Rust host's comparison test.
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        goal, hand, loop = scenario(tmp)
        print(json.dumps({"goal": list(goal), "hand": list(hand), "contact": bool(loop.contact)}))
        loop.free()
