"""Shared fixtures: synthetic tables in the docs/design.md format.

v_m = A (1/y^2 - 1/(H - y)^2) with A_s = 0.02, A_f = 0.05 and
Delta^{ab} = c_ab (1 - (delta/2.5)^2)^2 (see hmc.synthetic.synthetic_tables).
"""

import pytest

from hmc import synthetic, tables


@pytest.fixture(scope="session")
def syn_dir(tmp_path_factory):
    return synthetic.synthetic_tables(tmp_path_factory.mktemp("syn"))


@pytest.fixture(scope="session")
def syn_tables(syn_dir):
    return tables.load_tables(syn_dir, 0.197)
