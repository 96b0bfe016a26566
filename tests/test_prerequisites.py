"""The prerequisite helpers of tests/conftest.py: absent in CI is a failure, elsewhere a
skip with the reason (so CI never silently skips what a test needs)."""

import json

import pytest

from tests import conftest


def test_require_module_returns_the_module():
    assert conftest.require_module("json") is json


@pytest.mark.parametrize("in_ci, outcome", [(True, pytest.fail.Exception),
                                            (False, pytest.skip.Exception)])
def test_a_missing_module_fails_in_ci_and_skips_elsewhere(monkeypatch, in_ci, outcome):
    monkeypatch.setattr(conftest, "IN_CI", in_ci)
    with pytest.raises(outcome, match="no_such_module_hdjade is not installed"):
        conftest.require_module("no_such_module_hdjade")
