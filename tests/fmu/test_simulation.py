"""A scripted co-simulation through fmpy.simulate_fmu: request, teach, generalise."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from gpdmp_fmu import Q_HOME, Q_REACH, smooth, teach

H = 0.01
TEACH = (0.5, 2.5)
EXECUTE_AT = 3.5
DURATION = 2.0
STOP = 7.0


def scenario(goal, goal_quat):
    """Inputs: a request at 0.2 s, a demonstration played into q_meas while teach is
    high, the arm back home at 3 s, execute at 3.5 s."""
    t = np.round(np.arange(0.0, STOP + H / 2, H), 6)
    names = [f"q_meas[{i}]" for i in range(1, 8)]
    fields = [("time", np.float64)]
    fields += [(n, np.float64) for n in names]
    fields += [(f"goal.{a}", np.float64) for a in "xyz"]
    fields += [(f"goal.{c}", np.float64) for c in ("qw", "qx", "qy", "qz")]
    fields += [("teach", np.bool_), ("execute", np.bool_)]
    signals = np.zeros(len(t), dtype=fields)
    signals["time"] = t
    s = smooth((t - TEACH[0]) / (TEACH[1] - TEACH[0]))
    q = Q_HOME + np.outer(s, Q_REACH - Q_HOME)
    q[t >= 3.0] = Q_HOME
    for i, n in enumerate(names):
        signals[n] = q[:, i]
    for i, a in enumerate("xyz"):
        signals[f"goal.{a}"] = goal[i]
    for i, c in enumerate(("qw", "qx", "qy", "qz")):
        signals[f"goal.{c}"] = goal_quat[i]
    signals["teach"] = (t >= TEACH[0]) & (t < TEACH[1])
    signals["execute"] = ((t >= 0.2) & (t < 0.3)) | ((t >= EXECUTE_AT) & (t < EXECUTE_AT + 0.1))
    return signals


@pytest.mark.parametrize("optimize", [True, False], ids=["fitted-hyperparameters", "fixed-hyperparameters"])
def test_request_teach_then_generalise_to_a_nearby_goal(fmu_path, arm, optimize):
    reach_end, reach_quat = arm.forward(Q_REACH)
    goal = reach_end + np.array([0.02, -0.015, 0.01])
    outputs = ["request_demo", "n_demos", "confident", "executing", "phase", "uncertainty", "ik_residual"]
    outputs += [f"q_ref[{i}]" for i in range(1, 8)] + [f"x_ref.{a}" for a in "xyz"]
    result = simulate_fmu(
        fmu_path,
        fmi_type="CoSimulation",
        stop_time=STOP,
        step_size=H,
        output_interval=H,
        start_values={"duration": DURATION, "gp.optimize": optimize},
        input=scenario(goal, reach_quat),
        output=outputs,
    )
    t = result["time"]
    before = t < TEACH[0]
    assert result["request_demo"][before].any(), "execute without demonstrations must request one"
    assert not result["confident"][before].any()
    assert (result["n_demos"][before] == 0).all()
    after_teach = (t > TEACH[1] + 0.05) & (t < EXECUTE_AT)
    assert (result["n_demos"][after_teach] == 1).all()
    assert result["confident"][after_teach].all(), result["uncertainty"][after_teach]
    assert not result["request_demo"][after_teach].any()
    moving = (t > EXECUTE_AT + 0.05) & (t < EXECUTE_AT + DURATION - 0.05)
    assert result["executing"][moving].all()
    assert not result["executing"][-1] and result["phase"][-1] == 1.0
    q_final = np.array([result[f"q_ref[{i}]"][-1] for i in range(1, 8)])
    position, _ = arm.forward(q_final)
    assert np.linalg.norm(position - goal) < 1e-3, (position, goal)
    x_ref = np.array([result[f"x_ref.{a}"][-1] for a in "xyz"])
    assert np.linalg.norm(x_ref - goal) < 1e-3, "the DMP ends at the goal attractor"
    # q_ref moves continuously: no joint jumps more than 0.05 rad per 10 ms step.
    q_ref = np.array([result[f"q_ref[{i}]"] for i in range(1, 8)]).T
    steps = np.abs(np.diff(q_ref[t > EXECUTE_AT], axis=0)).max()
    assert steps < 0.05, steps


def test_fast_movement_respects_the_joint_speed_bound_and_settles_on_the_goal(make_slave, arm):
    """A 0.3 s reach asks for more than the arm's slowest joint speed (1.9 rad/s):
    q_ref lags, never jumps, and the movement ends only on the goal."""
    slave = make_slave().instantiate().initialize(duration=0.3)
    slave.set_q(Q_HOME)
    slave.step()
    teach(slave, Q_HOME, Q_REACH)
    # Taught back home too, so q_ref is held at home, where q_meas is.
    teach(slave, Q_REACH, Q_HOME)
    goal, quat = arm.forward(Q_REACH)
    slave.set(goal__x=goal[0], goal__y=goal[1], goal__z=goal[2])
    slave.set(goal__qw=quat[0], goal__qx=quat[1], goal__qy=quat[2], goal__qz=quat[3])
    slave.step()
    slave.set(execute=True)
    trace, steps = [slave.q_ref()], 0
    while True:
        slave.step()
        steps += 1
        trace.append(slave.q_ref())
        if not slave.get("executing") or steps > 200:
            break
    # From the pose held after teaching on, the rising edge included.
    jumps = np.abs(np.diff(np.array(trace), axis=0)).max()
    assert jumps <= 1.9 * 0.01 + 1e-9, jumps
    assert steps > 30, "the speed bound makes it take longer than 0.3 s"
    position, _ = arm.forward(trace[-1])
    assert np.linalg.norm(position - goal) < 1e-3


def test_marginalised_amplitudes_widen_one_demonstration_by_sqrt_pi_over_2(fmu_path, arm):
    """gp.treatment 2 (the default) marginalises the amplitudes: with one demonstration
    and a noise per output (gp.noise_sharing 1, where both treatments share the ratio) the
    reported u is the maximum-likelihood recipe's (gp.treatment 1) times sqrt(pi/2)."""
    reach_end, reach_quat = arm.forward(Q_REACH)
    goal = reach_end + np.array([0.02, -0.015, 0.01])
    runs = {
        treatment: simulate_fmu(
            fmu_path,
            fmi_type="CoSimulation",
            stop_time=STOP,
            step_size=H,
            output_interval=H,
            start_values={"duration": DURATION, "gp.treatment": treatment, "gp.noise_sharing": 1},
            input=scenario(goal, reach_quat),
            output=["uncertainty", "n_demos"],
        )
        for treatment in (1, 2)
    }
    taught = (runs[1]["time"] > TEACH[1] + 0.05) & (runs[1]["time"] < EXECUTE_AT)
    assert (runs[1]["n_demos"][taught] == 1).all() and (runs[2]["n_demos"][taught] == 1).all()
    ratio = runs[2]["uncertainty"][taught] / runs[1]["uncertainty"][taught]
    assert np.allclose(ratio, np.sqrt(np.pi / 2), rtol=1e-9), ratio
