"""The four scenarios of a first real use, in fmpy and in libcosim (DNV's Open
Simulation Platform engine): (a) no demonstrations, execute -> request_demo; (b) teach
through q_meas, execute a goal near the demonstration, the final q_ref reaches it;
(c) one instance's q_ref wired into another's q_meas, right from t = 0; (d) a refused
goal and a rejected demonstration do not stop the simulation, the event output says
what happened, and a valid command afterwards is carried out."""

import re

import numpy as np
import pytest

from engines import FmpyEngine, LibcosimEngine, aim, execute, teach
from gpdmp_fmu import Q_HOME, Q_REACH


@pytest.fixture(params=["fmpy", "libcosim"])
def engine(request, make_slave, fmu_path, model_description):
    if request.param == "fmpy":
        return FmpyEngine(make_slave)
    return LibcosimEngine(fmu_path, model_description)


@pytest.fixture(scope="session")
def event_codes(model_description):
    """The event codes as the modelDescription documents them: name -> code."""
    event = next(v for v in model_description.modelVariables if v.name == "event")
    codes = {name: int(code) for code, name in re.findall(r"(\d+) ([a-z_]+)", event.description)}
    assert "goal_out_of_reach" in codes and "demonstration_not_moving" in codes, event.description
    return codes


def test_a_without_demonstrations_execute_requests_one(engine):
    engine.add("learner", q_meas=Q_HOME)
    engine.start()
    assert engine.step()
    engine.set("learner", execute=True)
    assert engine.step()
    assert engine.get("learner", "request_demo")
    assert not engine.get("learner", "executing")
    assert engine.get("learner", "n_demos") == 0
    np.testing.assert_allclose(engine.q_ref("learner"), Q_HOME, atol=1e-12)


def test_b_a_taught_goal_is_reached(engine, arm):
    engine.add("learner", q_meas=Q_HOME)
    engine.start()
    assert engine.step()
    teach(engine, "learner", Q_HOME, Q_REACH)
    assert engine.get("learner", "n_demos") == 1
    goal = aim(engine, "learner", arm, Q_REACH)
    engine.set_q("learner", Q_HOME)
    assert engine.step()
    assert engine.get("learner", "confident")
    steps = execute(engine, "learner")
    assert steps == 300, "a 3 s movement at 0.01 s steps"
    reached, _ = arm.forward(engine.q_ref("learner"))
    assert np.linalg.norm(reached - goal) < 1e-3


def test_c_a_wired_instance_gets_the_posture_from_t_0(engine):
    engine.add("leader", q_meas=Q_HOME)
    engine.add("follower")
    for i in range(1, 8):
        engine.connect("leader", f"q_ref[{i}]", "follower", f"q_meas[{i}]")
    engine.start()
    assert engine.step()
    np.testing.assert_allclose(engine.q_ref("leader"), Q_HOME, atol=1e-12)
    follower = engine.q_ref("follower")
    assert np.abs(follower).max() > 0.5, "never the zero pose"
    np.testing.assert_allclose(follower, Q_HOME, atol=1e-12)
    assert engine.step(10)
    np.testing.assert_allclose(engine.q_ref("follower"), Q_HOME, atol=1e-12)


def test_d_refusals_are_events_and_the_simulation_goes_on(engine, arm, event_codes):
    engine.add("learner", q_meas=Q_HOME)
    engine.start()
    assert engine.step()
    teach(engine, "learner", Q_HOME, Q_REACH)
    engine.set_q("learner", Q_HOME)
    assert engine.step(20)
    assert engine.get("learner", "event_count") == 0

    engine.set("learner", goal__x=3.0, goal__y=0.0, goal__z=0.5, u_trig=10.0)
    assert engine.step()
    engine.set("learner", execute=True)
    assert engine.step(), "a refused goal completes the step"
    engine.set("learner", execute=False)
    assert engine.get("learner", "event") == event_codes["goal_out_of_reach"]
    assert engine.get("learner", "event_count") == 1
    assert not engine.get("learner", "executing")

    engine.set("learner", teach=True)
    assert engine.step(20), "the hand does not move"
    engine.set("learner", teach=False)
    assert engine.step()
    assert engine.get("learner", "event") == event_codes["demonstration_not_moving"]
    assert engine.get("learner", "event_count") == 2
    assert engine.get("learner", "n_demos") == 1

    engine.set("learner", u_trig=0.09)
    goal = aim(engine, "learner", arm, Q_REACH)
    assert engine.step()
    assert execute(engine, "learner") == 300
    reached, _ = arm.forward(engine.q_ref("learner"))
    assert np.linalg.norm(reached - goal) < 1e-3
    assert engine.get("learner", "event_count") == 2, "the valid command raised nothing"
    assert engine.step(50), "and on to the end"
