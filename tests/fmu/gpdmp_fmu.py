"""Helpers for the GpDmp.fmu tests: the FMU's location, an independent forward
kinematics (MuJoCo's, from the URDF shipped in the FMU), a low-level fmpy slave
whose log lines are captured, a scripted demonstration."""

import os
import shutil
import time
from ctypes import byref
from pathlib import Path

import mujoco
import numpy as np
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy
from fmpy import calloc, free

ROOT = Path(__file__).resolve().parents[2]
# The shipped FMU; GPDMP_FMU points the tests at another build (e.g. an older one).
FMU = Path(os.environ.get("GPDMP_FMU", ROOT / "target" / "fmu" / "GpDmp.fmu"))

# A joint-space reach of the 7-DoF arm, well inside the joint limits.
Q_HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0])
Q_REACH = np.array([0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3])


class Arm:
    """Forward kinematics of the shipped URDF by MuJoCo: independent of the FMU's own."""

    def __init__(self, urdf: Path):
        self.model = mujoco.MjModel.from_xml_path(str(urdf))
        self.data = mujoco.MjData(self.model)
        self.qpos = [self.model.joint(f"joint_{i}").qposadr[0] for i in range(1, 8)]
        self.tool = self.model.body("tool").id

    def forward(self, q):
        """Hand position (m) and orientation quaternion (w, x, y, z) at joint positions q."""
        self.data.qpos[self.qpos] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xpos[self.tool].copy(), self.data.xquat[self.tool].copy()


class Slave:
    """An fmpy FMU2Slave with captured log lines and by-name access."""

    def __init__(self, model_description, unzipped, vr, guid=None, name="gpdmp"):
        self.vr = vr
        self.types = {v.name: v.type for v in model_description.modelVariables}
        self.log = []
        self.fmu = FMU2Slave(
            guid=guid or model_description.guid,
            unzipDirectory=unzipped,
            modelIdentifier=model_description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.time = 0.0
        self.live = False

    def _log(self, env, name, status, category, message):
        self.log.append((status, category.decode(), message.decode()))

    def instantiate(self):
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.live = True
        return self

    def initialize(self, **start):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**start)
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values):
        for name, value in values.items():
            name = name.replace("__", ".")
            vr = [self.vr[name]]
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            elif kind == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [value])

    def set_q(self, q):
        self.fmu.setReal([self.vr[f"q_meas[{i}]"] for i in range(1, 8)], list(map(float, q)))

    def get(self, name):
        kind = self.types[name]
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}.get(
            kind, self.fmu.getString
        )
        return getter([self.vr[name]])[0]

    def q_ref(self):
        return np.array(self.fmu.getReal([self.vr[f"q_ref[{i}]"] for i in range(1, 8)]))

    def step(self, h=0.01):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def errors(self):
        return [m for s, _, m in self.log if s >= 2]

    def free(self):
        self.fmu.freeInstance()
        self.live = False


def smooth(s):
    """Minimum-jerk time scaling 0 -> 1."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def teach(slave, q_from, q_to, duration=1.5, h=0.01):
    """Plays a joint-space demonstration into q_meas while teach is high."""
    slave.set(teach=True)
    n = int(round(duration / h))
    for k in range(n + 1):
        slave.set_q(q_from + (q_to - q_from) * smooth(k / n))
        slave.step(h)
    slave.set(teach=False)
    slave.step(h)


LIBRARY_SAVE_FAILED = 9


def settle(slave, timeout=30.0, h=0.01):
    """Steps the idle slave until the save a demonstration handed to the FMU's saver
    thread has reported (the outcome shows at a later step): `library_saved` turns
    true, or event 9 (save failed) is raised. Returns `library_saved`."""
    count = slave.get("event_count")
    deadline = time.monotonic() + timeout
    while not slave.get("library_saved"):
        if slave.get("event_count") != count and slave.get("event") == LIBRARY_SAVE_FAILED:
            return False
        assert time.monotonic() < deadline, "the library save did not report"
        time.sleep(0.002)
        slave.step(h)
    return True


def copy_fmu_dir(unzipped, target: Path):
    shutil.copytree(unzipped, target)
    return target
