"""Optional test dependencies (the test extra has them): a skip with its reason, a failure under CI=true."""

from __future__ import annotations

import importlib
import os

import pytest


def missing(message: str, module_level: bool = False):
    """Skip, saying what is missing and how to get it; under ``CI=true`` (which installs every
    tool and extra) a failure instead: CI skips nothing."""
    if os.environ.get("CI") == "true":
        pytest.fail(message + " and CI=true requires it", pytrace=False)
    pytest.skip(message, allow_module_level=module_level)


def need(module: str):
    """The module, or skip saying how to install it (:func:`missing`)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        missing(f"{module} is in the test extra: pip install -e '.[test]'")
