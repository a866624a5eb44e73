"""Optional test dependencies (the test extra has them): a skip with its reason, a failure under CI=true."""

from __future__ import annotations

import importlib
import os

import pytest


def need(module: str):
    """The module, or skip saying how to install it (fail under ``CI=true``: CI skips nothing)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        message = f"{module} is in the test extra: pip install -e '.[test]'"
        if os.environ.get("CI") == "true":
            pytest.fail(message + " and CI=true requires it")
        pytest.skip(message)
