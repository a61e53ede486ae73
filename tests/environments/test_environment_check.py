"""Tests of the environment checker (study.environments.check): the registered environments keep
their contract with the shipped protocols' configurations, and broken records are refused with
every problem named."""

from __future__ import annotations

import dataclasses
import random

import pytest

from study.contract_check import ContractError
from study.environments.check import check_environment
from study.environments.registry import environment_specs
from study.protocol import load_protocol
from tests.helpers import REPO


@pytest.mark.parametrize("protocol", ["virtual_wall", "logged_wall", "switching"])
def test_the_shipped_environments_keep_their_contract(protocol):
    loaded = load_protocol(REPO / "protocols" / f"{protocol}.yaml")
    for condition in loaded.conditions:
        params = loaded.trial_params(condition)
        assert check_environment(loaded.environment, config=params.environment) == [
            "declarations", "imports", "approach", "determinism"]


class _Sticky:
    """A broken environment: it pulls the handle in from outside, at random, and reports a
    measure and a field it does not declare."""

    def __init__(self, config, period_s):
        self.proxy_m = 0.0

    def reset(self, handle_position_m):
        pass

    def force(self, x_m, v_m_s):
        return random.random()

    def sample_values(self):
        return {"stray_m": 0.0}

    def measures(self):
        return {"undeclared": 1.0}


def test_broken_environments_are_refused_with_every_problem():
    spec = environment_specs()["switched_environment"]
    config = spec.config.model_validate({"type": spec.name})
    broken = dataclasses.replace(spec, implementation="tests.environments.test_environment_check:_Sticky")
    with pytest.raises(ContractError) as caught:
        check_environment(broken, config=config)
    message = str(caught.value)
    assert "pulls the handle inwards from outside" in message
    assert "sample_values() keys differ" in message
    assert "measures() keys ['undeclared'] differ" in message
    assert "the same approach from a reset gave other" in message
    missing = dataclasses.replace(spec, implementation="no_such_module:Environment")
    with pytest.raises(ContractError, match="cannot import 'no_such_module'"):
        check_environment(missing, config=config)
    with pytest.raises(ContractError, match="is an EnvironmentSpec, found str"):
        check_environment("virtual_wall")
