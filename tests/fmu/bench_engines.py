"""Benchmark: 10 000 co-simulation steps of 0.01 s of GpDmp.fmu executing movements,
in libcosim and in fmpy (the shipped target/fmu/GpDmp.fmu).

    .venv/bin/python tests/fmu/bench_engines.py [--steps 10000] [--repeat 3]

One demonstration is taught first (not timed); then, with every goal confident
(`u_trig` = 10 m), the learner moves back and forth between the demonstration's end
and start poses, a new movement every `duration` = 3 s, with `q_ref` fed back into
`q_meas` as a perfect servo: in libcosim by a connection of the instance's own
outputs to its inputs, in fmpy by the Python master loop. Prints the wall time per
step; the best of `--repeat` runs."""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402

from engines import H, FmpyEngine, LibcosimEngine, teach  # noqa: E402
from gpdmp_fmu import FMU, Q_HOME, Q_REACH, Arm, Slave  # noqa: E402

MOVEMENT_STEPS = 300


def goals(arm):
    """The goal inputs of the two poses the benchmark moves between."""
    names = ["goal.x", "goal.y", "goal.z", "goal.qw", "goal.qx", "goal.qy", "goal.qz"]
    return [dict(zip(names, map(float, np.concatenate(arm.forward(q))))) for q in (Q_REACH, Q_HOME)]


def prepare(engine, arm):
    engine.add("learner", q_meas=Q_HOME)
    engine.start()
    engine.step()
    teach(engine, "learner", Q_HOME, Q_REACH)
    engine.set("learner", u_trig=10.0)
    engine.set_q("learner", Q_HOME)
    engine.step()


def bench_libcosim(model_description, arm, steps):
    engine = LibcosimEngine(str(FMU), model_description)
    prepare(engine, arm)
    # From here on libcosim itself feeds q_ref back: the q_meas override is lifted.
    refs = [engine.variables[f"q_meas[{i}]"].valueReference for i in range(1, 8)]
    from libcosimpy.CosimEnums import CosimVariableType

    engine.manipulator.reset_variables(engine.index["learner"], CosimVariableType.REAL, refs)
    for i in range(1, 8):
        engine.connect("learner", f"q_ref[{i}]", "learner", f"q_meas[{i}]")
    targets = goals(arm)
    done = movements = 0
    started = time.perf_counter()
    while done < steps:
        engine.set("learner", execute=True, **targets[movements % 2])
        engine.step()
        engine.set("learner", execute=False)
        assert engine.get("learner", "executing")
        n = min(MOVEMENT_STEPS, steps - done) - 1
        if n > 0:
            assert engine.step(n)
        done += n + 1
        movements += 1
    elapsed = time.perf_counter() - started
    assert engine.get("learner", "event_count") == 0
    return elapsed


def bench_fmpy(model_description, unzipped, arm, steps):
    vr = {v.name: v.valueReference for v in model_description.modelVariables}
    slaves = []

    def make_slave(name="gpdmp"):
        slave = Slave(model_description, unzipped, vr, name=name)
        slaves.append(slave)
        return slave

    engine = FmpyEngine(make_slave)
    prepare(engine, arm)
    slave = slaves[0]
    q_meas = [vr[f"q_meas[{i}]"] for i in range(1, 8)]
    q_ref = [vr[f"q_ref[{i}]"] for i in range(1, 8)]
    execute = [vr["execute"]]
    targets = goals(arm)
    started = time.perf_counter()
    for k in range(steps):
        movement, phase = divmod(k, MOVEMENT_STEPS)
        if phase == 0:
            slave.set(**targets[movement % 2])
        slave.fmu.setBoolean(execute, [phase == 0])
        slave.fmu.doStep(currentCommunicationPoint=slave.time, communicationStepSize=H)
        slave.time += H
        slave.fmu.setReal(q_meas, slave.fmu.getReal(q_ref))
        if phase == 0:
            assert slave.get("executing")
    elapsed = time.perf_counter() - started
    assert slave.get("event_count") == 0
    slave.free()
    return elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    model_description = read_model_description(str(FMU))
    with tempfile.TemporaryDirectory() as tmp:
        unzipped = extract(str(FMU), tmp)
        arm = Arm(Path(unzipped) / "resources" / "lwr.urdf")
        for name, run in [
            ("libcosim", lambda: bench_libcosim(model_description, arm, args.steps)),
            ("fmpy", lambda: bench_fmpy(model_description, unzipped, arm, args.steps)),
        ]:
            best = min(run() for _ in range(args.repeat))
            print(
                f"{name:8s} {args.steps} steps of {H} s: {best:.3f} s, "
                f"{best / args.steps * 1e6:.1f} us/step, {args.steps * H / best:.0f}x real time"
            )


if __name__ == "__main__":
    main()
