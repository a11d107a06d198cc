"""The report tests read the one `rovlab reproduce --quick` report of the session
(`quick_report_folder`, tests/conftest.py)."""

import json

import pytest


@pytest.fixture(scope="session")
def quick_report(quick_report_folder):
    """The quick report's folder and its results.json content."""
    return quick_report_folder, json.loads((quick_report_folder / "results.json").read_text())
