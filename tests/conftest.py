"""Shared fixtures."""

import pytest

from mjflex.params import Params


@pytest.fixture
def params() -> Params:
    """The paper preset (Table 1, m_p = 400 kg, β_e = 1.5e9)."""
    return Params()
