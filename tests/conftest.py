import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="run long studies marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or os.environ.get("PECFIN_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="long study: run with --runslow or PECFIN_SLOW=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
