"""FMU state (get/set, serialisation) and fmi2Reset reproduce the same outputs."""

import numpy as np

from gpdmp_fmu import Q_HOME, Q_REACH, teach

OUTPUTS = ["uncertainty", "phase", "ik_residual"] + [f"q_ref[{i}]" for i in range(1, 8)]


def teach_and_aim_nearby(slave, arm):
    """Teaches the reach from Q_HOME to Q_REACH, then sets a goal 1.7 cm from its end."""
    teach(slave, Q_HOME, Q_REACH)
    slave.set_q(Q_HOME)
    goal, quat = arm.forward(Q_REACH)
    goal = goal + np.array([0.01, 0.01, -0.01])
    slave.set(goal__x=goal[0], goal__y=goal[1], goal__z=goal[2])
    slave.set(goal__qw=quat[0], goal__qx=quat[1], goal__qy=quat[2], goal__qz=quat[3])
    slave.step()


def taught(make_slave, arm, **start):
    slave = make_slave().instantiate().initialize(duration=1.0, **start)
    slave.set_q(Q_HOME)
    slave.step()
    teach_and_aim_nearby(slave, arm)
    return slave


def run(slave, steps=60, execute_at=5):
    """Steps with execute rising at `execute_at`; the outputs of every step."""
    trace = []
    for k in range(steps):
        slave.set(execute=k >= execute_at)
        slave.step()
        trace.append([slave.get(name) for name in OUTPUTS] + [slave.get("n_demos"), slave.get("executing")])
    return np.array(trace, dtype=float)


def test_get_and_set_fmu_state_replays_the_same_outputs(make_slave, arm):
    slave = taught(make_slave, arm)
    assert slave.get("n_demos") == 1
    state = slave.fmu.getFMUstate()
    t0 = slave.time
    first = run(slave)
    assert first[:, -1].any(), "the movement must run in the replayed window"
    slave.fmu.setFMUstate(state)
    slave.time = t0
    second = run(slave)
    slave.fmu.freeFMUstate(state)
    np.testing.assert_array_equal(first, second)


def test_serialized_state_restores_library_and_movement(make_slave, arm):
    slave = taught(make_slave, arm)
    run(slave, steps=20)  # mid-movement
    assert slave.get("executing")
    state = slave.fmu.getFMUstate()
    data = slave.fmu.serializeFMUstate(state)
    slave.fmu.freeFMUstate(state)
    t0 = slave.time
    first = run(slave, execute_at=0)

    other = make_slave(name="other").instantiate().initialize()
    assert other.get("n_demos") == 0
    restored = other.fmu.deSerializeFMUstate(data)
    other.fmu.setFMUstate(restored)
    other.fmu.freeFMUstate(restored)
    other.time = t0
    assert other.get("n_demos") == 1
    second = run(other, execute_at=0)
    np.testing.assert_allclose(first, second, rtol=0, atol=1e-9)


def test_corrupt_serialized_state_is_refused(make_slave, arm):
    slave = taught(make_slave, arm)
    state = slave.fmu.getFMUstate()
    data = bytearray(slave.fmu.serializeFMUstate(state))
    data[len(data) // 2 :] = b"x" * (len(data) - len(data) // 2)
    try:
        slave.fmu.deSerializeFMUstate(bytes(data))
        raise AssertionError("a corrupt state must be refused")
    except Exception as e:
        assert getattr(e, "status", None) == 3
    assert any("fmi2DeSerializeFMUstate" in m for m in slave.errors())
    slave.step()  # still usable
    assert slave.get("n_demos") == 1


def test_reset_gives_the_same_outputs_again(make_slave, arm):
    slave = taught(make_slave, arm)
    first = run(slave)
    slave.fmu.reset()
    slave.time = 0.0
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.fmu.exitInitializationMode()
    assert slave.get("n_demos") == 0, "reset forgets the demonstrations held in memory"
    assert slave.get("duration") == 3.0, "reset restores start values"
    slave.set(duration=1.0)
    slave.set_q(Q_HOME)
    slave.step()
    teach_and_aim_nearby(slave, arm)
    second = run(slave)
    np.testing.assert_array_equal(first, second)
