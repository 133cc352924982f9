"""A scripted co-simulation through fmpy.simulate_fmu: request, teach, generalise."""

import numpy as np
from fmpy import simulate_fmu

from conftest import Q_HOME, Q_REACH, smooth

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


def test_request_teach_then_generalise_to_a_nearby_goal(fmu_path, arm):
    reach_end, reach_quat = arm.forward(Q_REACH)
    goal = reach_end + np.array([0.02, -0.015, 0.01])
    outputs = ["request_demo", "n_demos", "confident", "executing", "phase", "uncertainty", "ik_residual"]
    outputs += [f"q_ref[{i}]" for i in range(1, 8)]
    result = simulate_fmu(
        fmu_path,
        fmi_type="CoSimulation",
        stop_time=STOP,
        step_size=H,
        output_interval=H,
        start_values={"duration": DURATION},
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
    # q_ref moves continuously: no joint jumps more than 0.05 rad per 10 ms step.
    q_ref = np.array([result[f"q_ref[{i}]"] for i in range(1, 8)]).T
    steps = np.abs(np.diff(q_ref[t > EXECUTE_AT], axis=0)).max()
    assert steps < 0.05, steps
