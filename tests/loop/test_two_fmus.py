"""The closed loop outside the host: GpDmp.fmu and MujocoArm.fmu stepped at 100 Hz by
the small fmpy master in two_fmus.py."""

import numpy as np
from fmpy.validation import validate_fmu

from two_fmus import ARM, scenario


def test_the_arm_fmu_validates_clean():
    assert validate_fmu(str(ARM)) == []


def test_a_goal_3cm_from_a_taught_demonstration_is_reached_within_1mm_without_contact(tmp_path):
    goal, hand, loop = scenario(tmp_path)
    try:
        n_demos = loop.gpdmp_integer("n_demos")
        assert n_demos == 1, "the demonstration taught through the arm's physics was added"
        assert loop.executed, "GpDmp was confident and executed the goal"
        error = np.linalg.norm(hand - goal)
        assert error < 1e-3, f"hand {hand} ends {error * 1e3:.3f} mm from the goal {goal}"
        assert not loop.contact, f"contact, largest force {loop.largest_force} N"
    finally:
        loop.free()
