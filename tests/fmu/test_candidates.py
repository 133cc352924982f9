"""Candidate contexts: their uncertainties, the policy's next request, all_confident."""

from ctypes import byref
from pathlib import Path

import numpy as np

from gpdmp_fmu import Q_HOME, Q_REACH, copy_fmu_dir, teach


def taught_with_candidates(make_slave, arm, policy):
    near, _ = arm.forward(Q_REACH)
    candidates = [near + [0.01, 0.0, 0.0], near + [0.0, 0.5, 0.0], near + [0.0, -0.25, 0.1]]
    slave = make_slave().instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    vr = slave.vr
    slave.fmu.setInteger([vr["candidates.n"], vr["policy"]], [3, policy])
    for k, c in enumerate(candidates, start=1):
        slave.fmu.setReal([vr[f"candidate[{k}].{a}"] for a in "xyz"], list(map(float, c)))
    slave.fmu.exitInitializationMode()
    return slave


def candidate_u(slave):
    return np.array(slave.fmu.getReal([slave.vr[f"candidate_u[{k}]"] for k in (1, 2, 3)]))


def test_most_uncertain_candidate_is_requested_and_confidence_follows_the_data(make_slave, arm):
    slave = taught_with_candidates(make_slave, arm, policy=1)
    slave.set_q(Q_HOME)
    slave.step()
    before = candidate_u(slave)
    assert (before > 0.09).all()
    assert slave.get("next_request") in (1, 2, 3), "no demonstration yet: a random first request"
    assert not slave.get("all_confident")
    teach(slave, Q_HOME, Q_REACH)
    after = candidate_u(slave)
    assert after[0] < 0.09 < after[1], after
    assert after[0] < before[0]
    assert slave.get("next_request") == 1 + int(np.argmax(after)) == 2
    assert not slave.get("all_confident")
    assert slave.fmu.getReal([slave.vr["candidate_u[4]"]]) == [0.0], "unused candidates report 0"


def test_all_confident_when_every_candidate_is_below_u_trig(make_slave, arm):
    slave = taught_with_candidates(make_slave, arm, policy=3)
    slave.set(u_trig=5.0)
    slave.step()
    assert slave.get("all_confident")
    assert slave.get("next_request") == 0


def test_resource_location_with_spaces_and_percent_signs(make_slave, unzipped, tmp_path):
    odd = copy_fmu_dir(unzipped, tmp_path / "my fmu 100%")
    slave = make_slave(unzip_dir=str(odd)).instantiate().initialize()
    slave.step()
    assert slave.get("n_demos") == 0 and not slave.errors()


def test_model_exchange_instantiation_is_refused(make_slave):
    slave = make_slave()
    uri = (Path(slave.fmu.unzipDirectory) / "resources").as_uri().encode()
    component = slave.fmu.fmi2Instantiate(b"me", 0, slave.fmu.guid.encode(), uri, byref(slave.callbacks), 0, 1)
    assert component is None
    assert any("Co-Simulation only" in m for m in slave.errors()), slave.log
