"""GpDmp.fmu driven by two co-simulation engines through one small interface, so the
same scenarios run in both: fmpy's FMU2Slave (we are the master) and DNV's libcosim
(libcosimpy; libcosim is the master, inputs go in through its override manipulator and
outputs come out through its last-value observer)."""

import numpy as np
from libcosimpy import CosimConstants
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from gpdmp_fmu import Slave, smooth

H = 0.01


class FmpyEngine:
    """One or more instances in fmpy, this class being the master."""

    name = "fmpy"

    def __init__(self, make_slave):
        self.make_slave = make_slave
        self.slaves = {}
        self.connections = []

    def add(self, instance, **start):
        self.slaves[instance] = (self.make_slave(name=instance).instantiate(), start)

    def connect(self, source, output, target, input_):
        self.connections.append((source, output, target, input_))

    def _propagate(self):
        for source, output, target, input_ in self.connections:
            value = self.slaves[source][0].get(output)
            self.slaves[target][0].fmu.setReal([self.slaves[target][0].vr[input_]], [value])

    def start(self):
        """Initialization Mode of every instance; connections are propagated from the
        outputs read there, as an engine does."""
        for slave, start in self.slaves.values():
            slave.fmu.setupExperiment(startTime=0.0)
            slave.fmu.enterInitializationMode()
            start = dict(start)
            if "q_meas" in start:
                slave.set_q(start.pop("q_meas"))
            slave.set(**start)
        self._propagate()
        for slave, _ in self.slaves.values():
            slave.fmu.exitInitializationMode()

    def set(self, instance, **values):
        self.slaves[instance][0].set(**values)

    def set_q(self, instance, q):
        self.slaves[instance][0].set_q(q)

    def get(self, instance, name):
        return self.slaves[instance][0].get(name)

    def q_ref(self, instance):
        return self.slaves[instance][0].q_ref()

    def step(self, n=1):
        for _ in range(n):
            for slave, _ in self.slaves.values():
                slave.step(H)
            self._propagate()
        return True


class LibcosimEngine:
    """One or more instances in a libcosim execution with a fixed step of H."""

    name = "libcosim"

    def __init__(self, fmu_path, model_description):
        log_output_level(CosimLogLevel.WARNING)
        self.fmu_path = fmu_path
        self.execution = CosimExecution.from_step_size(int(round(H * 1e9)))
        self.manipulator = CosimManipulator.create_override()
        self.observer = CosimObserver.create_last_value()
        self.execution.add_manipulator(self.manipulator)
        self.execution.add_observer(self.observer)
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.index = {}

    def _initial(self, slave, name, value):
        v = self.variables[name]
        set_initial = {
            "Real": self.execution.real_initial_value,
            "Integer": self.execution.integer_initial_value,
            "Boolean": self.execution.boolean_initial_value,
            "String": self.execution.string_initial_value,
        }[v.type]
        assert set_initial(slave, v.valueReference, value)

    def add(self, instance, **start):
        slave = self.execution.add_local_slave(CosimLocalSlave(fmu_path=self.fmu_path, instance_name=instance))
        self.index[instance] = slave
        for name, value in start.items():
            name = name.replace("__", ".")
            if name == "q_meas":
                for i, q in enumerate(value, start=1):
                    self._initial(slave, f"q_meas[{i}]", float(q))
            else:
                self._initial(slave, name, value)

    def connect(self, source, output, target, input_):
        status = self.execution.connect_real_variables(
            self.index[source],
            self.variables[output].valueReference,
            self.index[target],
            self.variables[input_].valueReference,
        )
        assert status == CosimConstants.success

    def start(self):
        """libcosim initialises every instance in its first step."""

    def set(self, instance, **values):
        slave = self.index[instance]
        for name, value in values.items():
            v = self.variables[name.replace("__", ".")]
            override = {
                "Real": self.manipulator.slave_real_values,
                "Integer": self.manipulator.slave_integer_values,
                "Boolean": self.manipulator.slave_boolean_values,
            }[v.type]
            assert override(slave, [v.valueReference], [value])

    def set_q(self, instance, q):
        refs = [self.variables[f"q_meas[{i}]"].valueReference for i in range(1, 8)]
        assert self.manipulator.slave_real_values(self.index[instance], refs, list(map(float, q)))

    def get(self, instance, name):
        v = self.variables[name]
        read = {
            "Real": self.observer.last_real_values,
            "Integer": self.observer.last_integer_values,
            "Boolean": self.observer.last_boolean_values,
        }[v.type]
        return read(self.index[instance], [v.valueReference])[0]

    def q_ref(self, instance):
        refs = [self.variables[f"q_ref[{i}]"].valueReference for i in range(1, 8)]
        return np.array(self.observer.last_real_values(self.index[instance], refs))

    def step(self, n=1):
        return self.execution.step(n)


def teach(engine, instance, q_from, q_to, duration=1.5):
    """Plays a joint-space demonstration into q_meas while teach is high."""
    engine.set(instance, teach=True)
    n = int(round(duration / H))
    for k in range(n + 1):
        engine.set_q(instance, q_from + (q_to - q_from) * smooth(k / n))
        assert engine.step()
    engine.set(instance, teach=False)
    assert engine.step()


def aim(engine, instance, arm, q):
    """Sets the goal to the hand pose at joint positions q."""
    position, quaternion = arm.forward(q)
    engine.set(
        instance,
        goal__x=position[0],
        goal__y=position[1],
        goal__z=position[2],
        goal__qw=quaternion[0],
        goal__qx=quaternion[1],
        goal__qy=quaternion[2],
        goal__qz=quaternion[3],
    )
    return position


def execute(engine, instance, limit=1000):
    """Raises execute and feeds q_ref back into q_meas (a perfect servo) until the
    movement ends; returns the number of steps it took."""
    engine.set(instance, execute=True)
    assert engine.step()
    engine.set(instance, execute=False)
    steps = 1
    while engine.get(instance, "executing"):
        engine.set_q(instance, engine.q_ref(instance))
        assert engine.step()
        steps += 1
        assert steps < limit, "the movement never ends"
    return steps
