"""What a co-simulation engine relies on (each test failed on the FMU before issue 8):
outputs in Initialization Mode, exact ModelStructure dependencies checked by
perturbation, fmi2OK for every completed step, the end of a movement independent of
the step and of how the master sums time, all_confident with no candidates."""

import ctypes
import math

import numpy as np
import pytest

from gpdmp_fmu import Q_HOME, Q_REACH, settle, teach

OK = 0
DURATION = 3.0


def outputs(model_description):
    return [v for v in model_description.modelVariables if v.causality == "output"]


def read_all(slave, variables):
    """Every output, read one by one (as an engine propagating connections would)."""
    return {v.name: slave.get(v.name) for v in variables}


def in_initialization(make_slave, **start):
    slave = make_slave().instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(**start)
    return slave


def test_outputs_in_initialization_mode_are_the_exit_values(make_slave, model_description, arm):
    slave = in_initialization(make_slave, **{"candidates.n": 2, "candidate[2].x": 0.4})
    slave.set_q(Q_HOME)
    during = read_all(slave, outputs(model_description))
    np.testing.assert_array_equal(slave.q_ref(), Q_HOME)
    position, quaternion = arm.forward(Q_HOME)
    np.testing.assert_allclose([during[f"x_ref.{a}"] for a in "xyz"], position, atol=1e-9)
    q = np.array([during[f"x_ref.{c}"] for c in ("qw", "qx", "qy", "qz")])
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    assert abs(abs(q @ quaternion) - 1.0) < 1e-9, "the hand's orientation"
    assert during["uncertainty"] > 0.09 and not during["confident"]
    assert during["candidate_u[1]"] > 0.09 and during["candidate_u[2]"] > 0.09
    assert during["next_request"] in (1, 2) and not during["all_confident"]
    slave.fmu.exitInitializationMode()
    assert read_all(slave, outputs(model_description)) == during


def test_n_demos_in_initialization_mode_is_the_loaded_library(make_slave, tmp_path):
    library = tmp_path / "library.json"
    first = make_slave(name="first").instantiate().initialize(library_path=str(library))
    first.set_q(Q_HOME)
    first.step()
    teach(first, Q_HOME, Q_REACH)
    assert settle(first)
    second = in_initialization(make_slave, library_path=str(library))
    assert second.get("n_demos") == 1
    near = second.get("uncertainty")
    second.set(goal__y=second.get("goal.y") + 0.3)
    assert second.get("uncertainty") != near, "the goal's uncertainty under the loaded library"
    second.fmu.exitInitializationMode()
    assert second.get("n_demos") == 1


def test_outputs_declare_no_direct_dependency_and_none_follows_an_input(make_slave, model_description):
    for unknown in model_description.outputs:
        assert unknown.dependencies == [], unknown.variable.name
    slave = make_slave().instantiate().initialize()
    slave.set_q(Q_HOME)
    slave.step()
    teach(slave, Q_HOME, Q_REACH)
    variables = outputs(model_description)
    before = read_all(slave, variables)
    changed = {"Real": 0.123, "Boolean": True}
    for v in model_description.modelVariables:
        if v.causality == "input":
            slave.set(**{v.name: changed[v.type]})
            assert read_all(slave, variables) == before, f"an output followed {v.name} without a step"
    slave.step()
    assert read_all(slave, variables) != before, "the step does take the inputs"


def perturbed(v):
    """A different valid value of a known."""
    if v.name == "library_path":
        return None  # checked with a real library in its own test
    if v.type == "Real":
        start = float(v.start)
        if v.name.startswith("goal.q"):
            return start + 0.5
        if v.name == "u_trig":
            return 10.0
        return start * 1.3 + 0.05
    if v.type == "Integer":
        return {"policy": 3, "seed": 7, "candidates.n": 2, "gp.treatment": 1, "gp.amplitude_sharing": 1, "gp.noise_sharing": 1}.get(
            v.name, int(v.start) + 5
        )
    if v.type == "Boolean":
        return not (v.start == "true")
    return None


def test_initial_unknowns_depend_only_on_what_they_declare(make_slave, model_description):
    variables = outputs(model_description)
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in model_description.initialUnknowns}
    base = {"candidates.n": 3, "candidate[1].x": 0.6, "candidate[2].y": 0.3, "policy": 2}
    knowns = [
        v for v in model_description.modelVariables if v.causality == "input" or (v.initial == "exact")
    ]
    reference = in_initialization(make_slave, **base)
    reference.set_q(Q_HOME)
    before = read_all(reference, variables)
    reference.free()
    followed = set()
    for known in knowns:
        value = perturbed(known)
        if value is None:
            continue
        slave = in_initialization(make_slave, **base)
        slave.set_q(Q_HOME)
        slave.set(**{known.name: value})
        after = read_all(slave, variables)
        slave.free()
        for name in after:
            if after[name] != before[name]:
                assert known.name in declared[name], f"{name} changed with {known.name}, not declared"
                followed.add((name, known.name))
    for expected in [("q_ref[4]", "q_meas[4]"), ("x_ref.z", "q_meas[2]"), ("confident", "u_trig")]:
        assert expected in followed, expected


def raw_do_step(slave, h):
    """fmi2DoStep's own return value (fmpy raises only above fmi2Warning)."""
    do_step = slave.fmu.dll.fmi2DoStep
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    do_step.restype = ctypes.c_int
    status = do_step(slave.fmu.component, slave.time, h, 1)
    slave.time += h
    return status


def test_a_refused_goal_or_rejected_demonstration_still_answers_ok(make_slave, arm):
    slave = make_slave().instantiate().initialize(u_trig=10.0)
    slave.set_q(Q_HOME)
    slave.step()
    teach(slave, Q_HOME, Q_REACH)
    slave.set(goal__x=3.0, goal__y=0.0, goal__z=0.5)
    slave.step()
    held = slave.q_ref()
    slave.set(execute=True)
    assert raw_do_step(slave, 0.01) == OK, "out of reach"
    assert slave.get("event") == 1 and slave.get("event_count") == 1
    assert any(s == 1 and "out of reach" in m for s, _, m in slave.log), slave.log
    np.testing.assert_array_equal(slave.q_ref(), held)
    slave.set(execute=False, goal__qw=0.0, goal__qx=0.0, goal__qy=0.0, goal__qz=0.0)
    raw_do_step(slave, 0.01)
    slave.set(execute=True)
    assert raw_do_step(slave, 0.01) == OK, "zero quaternion"
    assert slave.get("event") == 2 and slave.get("event_count") == 2
    slave.set(execute=False, teach=True)
    for _ in range(10):
        assert raw_do_step(slave, 0.01) == OK
    slave.set(teach=False)
    assert raw_do_step(slave, 0.01) == OK, "a demonstration that does not move"
    assert slave.get("event_count") == 3 and slave.get("n_demos") == 1
    slave.set(execute=True)
    assert raw_do_step(slave, 0.01) == OK, "execute while teaching is ignored, not failed"


def run_movement(slave, h, accumulated):
    """Executes the aimed goal from Q_HOME with communication points k·h or summed."""
    t0 = slave.time
    k = 0
    slave.set(execute=True)
    while True:
        time = slave.time if accumulated else t0 + k * h
        slave.fmu.doStep(currentCommunicationPoint=time, communicationStepSize=h)
        slave.time = time + h
        k += 1
        if not slave.get("executing"):
            return k
        slave.set_q(slave.q_ref())
        assert k < 100_000


@pytest.mark.parametrize("h", [0.001, 0.002, 0.005, 0.01, 0.02, 0.05])
def test_a_movement_ends_at_duration_on_the_goal(make_slave, arm, h):
    """The demonstration is a linear joint move that stops while the hand still moves."""
    for accumulated in (False, True):
        slave = make_slave().instantiate().initialize()
        slave.set_q(Q_HOME)
        slave.step()
        slave.set(teach=True)
        for k in range(101):
            slave.set_q(Q_HOME + (Q_REACH - Q_HOME) * k / 100)
            slave.step()
        slave.set(teach=False)
        slave.step()
        position, quaternion = arm.forward(Q_REACH)
        slave.set(goal__x=position[0], goal__y=position[1], goal__z=position[2])
        slave.set(goal__qw=quaternion[0], goal__qx=quaternion[1], goal__qy=quaternion[2], goal__qz=quaternion[3])
        slave.set_q(Q_HOME)
        slave.step()
        assert slave.get("confident")
        steps = run_movement(slave, h, accumulated)
        assert steps == round(DURATION / h), f"h = {h}, accumulated = {accumulated}"
        x_ref = np.array([slave.get(f"x_ref.{a}") for a in "xyz"])
        error = np.linalg.norm(x_ref - position)
        assert error < 5e-5, f"h = {h}, accumulated = {accumulated}: {error * 1e3:.3f} mm from the goal"
        slave.free()


def test_all_confident_is_false_without_candidates(make_slave):
    slave = make_slave().instantiate().initialize(u_trig=100.0)
    slave.step()
    assert slave.get("confident") and not slave.get("all_confident")
    slave.set(candidates__n=1)
    slave.step()
    assert slave.get("all_confident")
