"""MujocoArm.fmu through fmpy's low-level slave: FMU state saved, serialised and
restored continues bit-identically; the state of another FMU and a wrong GUID are
refused."""

from ctypes import byref

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from two_fmus import ARM, GPDMP, H, Q_MEAS, Q_REF


def slave(path, tmp, guid=None):
    md = read_model_description(str(path))
    s = FMU2Slave(
        guid=guid or md.guid,
        unzipDirectory=extract(str(path), str(tmp)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="arm",
    )
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr


class Log:
    """The FMU's log lines, through fmpy's proxy for the variadic logger."""

    def __init__(self):
        self.lines = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self.log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))

    def log(self, env, name, status, category, message):
        self.lines.append((status, message.decode()))


def run(s, vr, t0, n):
    for k in range(n):
        t = t0 + k * H
        s.setReal([vr[q] for q in Q_REF], list(0.3 * np.sin(t + np.arange(7)) + np.array([0, 0.6, 0, 1.3, 0, 1.24, 0])))
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    return np.array(s.getReal([vr[q] for q in Q_MEAS]))


def test_a_serialised_state_restores_and_steps_on_identically(tmp_path):
    s, vr = slave(ARM, tmp_path / "arm")
    log = Log()
    s.instantiate(callbacks=log.callbacks, loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    run(s, vr, 0.0, 40)
    state = s.getFMUstate()
    serialized = s.serializeFMUstate(state)
    first = run(s, vr, 0.4, 60)
    restored = s.deSerializeFMUstate(serialized)
    s.setFMUstate(restored)
    assert np.array_equal(run(s, vr, 0.4, 60), first)
    s.setFMUstate(state)
    assert np.array_equal(run(s, vr, 0.4, 60), first)
    other, _ = slave(GPDMP, tmp_path / "gpdmp")
    other.instantiate(callbacks=log.callbacks)
    with pytest.raises(Exception):
        s.deSerializeFMUstate(other.serializeFMUstate(other.getFMUstate()))
    for st in (state, restored):
        s.freeFMUstate(st)
    other.freeInstance()
    s.terminate()
    s.freeInstance()


def test_a_wrong_guid_is_refused_at_instantiation(tmp_path):
    s, _ = slave(ARM, tmp_path / "arm", guid="{00000000-0000-0000-0000-000000000000}")
    log = Log()
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    assert any("does not match this FMU's GUID" in m for _, m in log.lines), log.lines
