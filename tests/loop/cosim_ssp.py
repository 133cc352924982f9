"""The loop as an SSP tool runs it: libcosim (libcosimpy) loads GpDmpArmLoop.ssp,
whose connections and default parameters couple GpDmp.fmu and MujocoArm.fmu at 100 Hz.
The scenario of two_fmus.py acts through libcosim's override manipulator (the
teacher's references override the connection GpDmp.q_ref -> arm.q_ref while it
teaches, then the connection takes over again) and reads through a last-value
observer."""

import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver

from two_fmus import ARM, Q_REF, ROOT, Scenario

SSP = ROOT / "target" / "fmu" / "GpDmpArmLoop.ssp"
ARM_START = [v.start for v in read_model_description(str(ARM)).modelVariables if v.name in Q_REF]


def unpack(tmp):
    """The .ssp unpacked; libcosim reads SystemStructure.ssd and the FMUs beside it."""
    folder = Path(tmp) / "ssp"
    with zipfile.ZipFile(SSP) as z:
        z.extractall(folder)
    return folder / "SystemStructure.ssd"


class CosimLoop(Scenario):
    def __init__(self, tmp):
        log_output_level(CosimLogLevel.ERROR)
        self.execution = CosimExecution.from_ssp_file(str(unpack(tmp)))
        self.index = {s.name.decode(): s.index for s in self.execution.slave_infos()}
        self.vr = {
            name: {v.name.decode(): v.reference for v in self.execution.slave_variables(index)}
            for name, index in self.index.items()
        }
        self.observer = CosimObserver.create_last_value()
        self.manipulator = CosimManipulator.create_override()
        self.execution.add_observer(self.observer)
        self.execution.add_manipulator(self.manipulator)
        self.teacher_active = False
        self.steps = 0
        # The observer has values only after a step: hold the arm at its start
        # references (the modelDescription's start values, the scene's start posture)
        # for one step.
        self.step(np.array(ARM_START))

    def refs(self, slave, names):
        return [self.vr[slave][n] for n in names]

    def step(self, teacher_q_ref=None):
        arm = self.index["arm"]
        if teacher_q_ref is not None:
            self.manipulator.slave_real_values(arm, self.refs("arm", Q_REF), [float(q) for q in teacher_q_ref])
            self.teacher_active = True
        elif self.teacher_active:
            self.manipulator.reset_variables(arm, CosimVariableType.REAL, self.refs("arm", Q_REF))
            self.teacher_active = False
        self.steps += 1
        assert self.execution.step(), "libcosim refused a step"
        self.record_contact()

    def arm_real(self, names):
        return np.array(self.observer.last_real_values(self.index["arm"], self.refs("arm", names)))

    def arm_boolean(self, name):
        return self.observer.last_boolean_values(self.index["arm"], self.refs("arm", [name]))[0]

    def gpdmp_boolean(self, name):
        return self.observer.last_boolean_values(self.index["gpdmp"], self.refs("gpdmp", [name]))[0]

    def gpdmp_integer(self, name):
        return self.observer.last_integer_values(self.index["gpdmp"], self.refs("gpdmp", [name]))[0]

    def set_gpdmp_real(self, names, values):
        self.manipulator.slave_real_values(self.index["gpdmp"], self.refs("gpdmp", names), [float(v) for v in values])

    def set_gpdmp_boolean(self, name, value):
        self.manipulator.slave_boolean_values(self.index["gpdmp"], self.refs("gpdmp", [name]), [bool(value)])
