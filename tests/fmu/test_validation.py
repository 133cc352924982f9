"""modelDescription.xml: fmpy's validation and the interface of docs/design.md §3."""

from fmpy.validation import validate_fmu


def test_validate_fmu_reports_no_problems(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_interface_names_types_and_causality(model_description):
    variables = {v.name: v for v in model_description.modelVariables}
    expected = {
        "u_trig": ("Real", "parameter", "tunable"),
        "n_samples": ("Integer", "parameter", "fixed"),
        "duration": ("Real", "parameter", "tunable"),
        "dmp.n_basis": ("Integer", "parameter", "fixed"),
        "gp.optimize": ("Boolean", "parameter", "fixed"),
        "gp.treatment": ("Integer", "parameter", "fixed"),
        "gp.amplitude_sharing": ("Integer", "parameter", "fixed"),
        "gp.noise_sharing": ("Integer", "parameter", "fixed"),
        "gp.length_scale[3]": ("Real", "parameter", "fixed"),
        "library_path": ("String", "parameter", "fixed"),
        "robot_description": ("String", "parameter", "fixed"),
        "policy": ("Integer", "parameter", "tunable"),
        "candidates.n": ("Integer", "parameter", "tunable"),
        "candidate[32].z": ("Real", "parameter", "tunable"),
        "goal.qz": ("Real", "input", "continuous"),
        "q_meas[7]": ("Real", "input", "continuous"),
        "execute": ("Boolean", "input", "discrete"),
        "teach": ("Boolean", "input", "discrete"),
        "q_ref[7]": ("Real", "output", "continuous"),
        "x_ref.qw": ("Real", "output", "continuous"),
        "uncertainty": ("Real", "output", "continuous"),
        "confident": ("Boolean", "output", "discrete"),
        "request_demo": ("Boolean", "output", "discrete"),
        "n_demos": ("Integer", "output", "discrete"),
        "candidate_u[32]": ("Real", "output", "continuous"),
        "next_request": ("Integer", "output", "discrete"),
        "all_confident": ("Boolean", "output", "discrete"),
        "ik_residual": ("Real", "output", "continuous"),
    }
    for name, (kind, causality, variability) in expected.items():
        v = variables[name]
        assert (v.type, v.causality, v.variability) == (kind, causality, variability), name
    assert float(variables["u_trig"].start) == 0.09
    assert variables["u_trig"].unit == "m"
    assert model_description.modelName == "GpDmpActiveLearner"
    assert model_description.variableNamingConvention == "structured"
    cs = model_description.coSimulation
    assert cs.modelIdentifier == "GpDmp"
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


def test_every_output_is_an_output_and_an_initial_unknown(model_description):
    outputs = [v for v in model_description.modelVariables if v.causality == "output"]
    assert [u.variable for u in model_description.outputs] == outputs
    assert [u.variable for u in model_description.initialUnknowns] == outputs
