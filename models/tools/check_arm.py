"""Checks the generated arm in MuJoCo 3.17: both files load, the URDF's `tool` frame and
the MJCF's `hand` site agree, the servos are stable and track a smooth reach.

Run from the repository root:  .venv/bin/python models/tools/check_arm.py
Exits non-zero if a check fails.
"""

import sys
from pathlib import Path

import mujoco
import numpy as np

ARM = Path(__file__).resolve().parent.parent / "arm"


def min_jerk(t):
    return t**3 * (10 - 15 * t + 6 * t**2)


def main():
    mjcf = mujoco.MjModel.from_xml_path(str(ARM / "lwr.xml"))
    urdf = mujoco.MjModel.from_xml_path(str(ARM / "lwr.urdf"))
    assert (mjcf.nq, mjcf.nu) == (7, 7), (mjcf.nq, mjcf.nu)
    assert urdf.nq == 7 and urdf.body("tool").id > 0
    print(f"loaded: MJCF nq={mjcf.nq} nu={mjcf.nu}, URDF nq={urdf.nq} nbody={urdf.nbody}")

    data, urdf_data = mujoco.MjData(mjcf), mujoco.MjData(urdf)
    hand, tool = mjcf.site("hand").id, urdf.body("tool").id
    mujoco.mj_resetDataKeyframe(mjcf, data, mjcf.key("home").id)
    mujoco.mj_forward(mjcf, data)
    print(f"home: hand at {np.round(data.site_xpos[hand], 5)}, "
          f"tool z {np.round(data.site_xmat[hand].reshape(3, 3)[:, 2], 5)}")

    rng = np.random.default_rng(0)
    low, high = mjcf.jnt_range[:, 0], mjcf.jnt_range[:, 1]
    worst = 0.0
    for _ in range(1000):
        q = rng.uniform(low, high)
        data.qpos[:], urdf_data.qpos[:] = q, q
        mujoco.mj_kinematics(mjcf, data)
        mujoco.mj_kinematics(urdf, urdf_data)
        worst = max(worst,
                    np.abs(data.site_xpos[hand] - urdf_data.xpos[tool]).max(),
                    np.abs(data.site_xmat[hand] - urdf_data.xmat[tool]).max())
    print(f"URDF tool vs MJCF hand over 1000 random postures: max difference {worst:.1e}")
    assert worst < 1e-9

    # Servos hold any posture: a small step from random postures settles within 1 s.
    settle = 0.0
    for _ in range(100):
        mujoco.mj_resetData(mjcf, data)
        data.qpos[:] = rng.uniform(low, high)
        data.ctrl[:] = np.clip(data.qpos + rng.uniform(-0.02, 0.02, 7), low, high)
        for _ in range(500):
            mujoco.mj_step(mjcf, data)
        settle = max(settle, np.abs(data.qpos - data.ctrl).max())
    print(f"step response: largest joint error after 1 s {settle:.1e} rad")
    assert settle < 1e-6

    # A 4 s minimum-jerk joint-space reach from home, every joint moving up to 0.8 rad.
    home = mjcf.key("home").qpos.copy()
    reference = mujoco.MjData(mjcf)
    steps = int(4.0 / mjcf.opt.timestep)
    lags, finals = [], []
    for _ in range(20):
        goal = np.clip(home + rng.uniform(-0.8, 0.8, 7), 0.8 * low, 0.8 * high)
        mujoco.mj_resetDataKeyframe(mjcf, data, mjcf.key("home").id)
        lag = 0.0
        for k in range(steps + 250):
            data.ctrl[:] = home + min_jerk(min(k / steps, 1.0)) * (goal - home)
            mujoco.mj_step(mjcf, data)
            reference.qpos[:] = data.ctrl
            mujoco.mj_kinematics(mjcf, reference)
            lag = max(lag, np.linalg.norm(data.site_xpos[hand] - reference.site_xpos[hand]))
        lags.append(lag)
        finals.append(np.linalg.norm(data.site_xpos[hand] - reference.site_xpos[hand]))
    print(f"4 s reaches: hand tracking error worst {max(lags) * 1e3:.2f} mm, "
          f"median of worsts {np.median(lags) * 1e3:.2f} mm, "
          f"after 0.5 s settling {max(finals):.1e} m")
    assert max(lags) < 0.01 and max(finals) < 1e-6
    return 0


if __name__ == "__main__":
    sys.exit(main())
