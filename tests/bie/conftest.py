import pytest

from bie.scenes.driver import Output, run
from bie.scenes.shear import ShearConfig


@pytest.fixture(scope="session")
def shapes(tmp_path_factory):
    """Steady unbounded shapes at nsub 2 for Ca 0.2 and 0.5 (short runs, cached per session)."""
    folder = tmp_path_factory.mktemp("shapes")
    out = {}
    for ca in (0.2, 0.5):
        path = folder / f"Ca{ca}.vtu"
        summary = run(ShearConfig(ca=ca, nsub=2, strain=6.0), Output(shape=path))
        out[ca] = (path, summary)
    return out
