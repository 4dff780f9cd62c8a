"""A hostile FMU: a model description that declares absurd sizes or names is refused with a clear
FMUError before the FMU block allocates or loads anything; ``quadflow fmu info`` never prints control
characters from it. The FMUs are the tests' own (tests/fmu/c) with an edited modelDescription.xml."""
from __future__ import annotations

import re

import pytest

from fmu_models import model_description, rezip
from quadflow.blocks.core.errors import FMUError
from quadflow.fmu.block import FMU
from quadflow.fmu.info import MAX_EVENT_INDICATORS, MAX_VARIABLE_VALUES


def edited(fmus, tmp_path, key, model, version, kinds, old, new, validate=True):
    xml = model_description(model, version, kinds)
    assert old in xml
    path = rezip(fmus[key], tmp_path / f"{key}_edited.fmu", replace={"modelDescription.xml":
                                                                     xml.replace(old, new, 1).encode()})
    return path


def test_a_billion_event_indicators_are_refused(fmus, tmp_path, extracted):
    path = edited(fmus, tmp_path, "ball2", "ball", "2.0", ("me",), 'numberOfEventIndicators="1"',
                  'numberOfEventIndicators="1000000000"')
    with pytest.raises(FMUError, match=f"declares 1000000000 event indicators; at most {MAX_EVENT_INDICATORS}"):
        FMU(name="b", file=str(path))
    assert extracted == []


def test_an_array_of_10_to_the_11_values_is_refused(fmus, tmp_path, extracted):
    path = edited(fmus, tmp_path, "ss3", "statespace", "3.0", ("cs", "me"),
                  'start="0 0"><Dimension start="2"/></Float64>',
                  'start="0 0"><Dimension start="100000000000"/></Float64>')
    with pytest.raises(FMUError, match=re.escape(f"variable 'u' has shape (100000000000,): more than "
                                                 f"{MAX_VARIABLE_VALUES} values")):
        FMU(name="s", file=str(path))
    assert extracted == []


@pytest.mark.parametrize("ident", ["../../../tmp/evil", "a b", "lag;x"])
def test_a_model_identifier_that_is_not_a_c_identifier_is_refused(fmus, tmp_path, ident, extracted):
    path = edited(fmus, tmp_path, "lag2", "lag", "2.0", ("cs", "me"), '<CoSimulation modelIdentifier="lag"',
                  f'<CoSimulation modelIdentifier="{ident}"')
    with pytest.raises(FMUError, match="modelIdentifier .* is not a C identifier"):
        FMU(name="p", file=str(path), kind="cs")
    assert extracted == []


@pytest.mark.parametrize("step", ["NaN", "INF"])
def test_a_step_size_that_is_not_a_number_is_refused(fmus, tmp_path, step):
    path = edited(fmus, tmp_path, "lag2", "lag", "2.0", ("cs", "me"), 'stepSize="0.001"', f'stepSize="{step}"')
    with pytest.raises(FMUError, match="DefaultExperiment stepSize .* is not a finite number"):
        FMU(name="p", file=str(path), kind="cs")


def test_fmu_info_prints_no_control_characters(fmus, tmp_path, capsys):
    from quadflow.runner.cli import main
    path = edited(fmus, tmp_path, "lag3", "lag", "3.0", ("cs", "me"), 'description="first-order lag',
                  'description="&#x9b;31m&#x85;first-order lag')
    assert main(["fmu", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "first-order lag" in out and not re.search("[\x00-\x08\x0b-\x1f\x7f-\x9f]", out)
