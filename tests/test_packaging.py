"""pyproject.toml's metadata as setuptools reads it: no deprecation warning (the
``license`` an SPDX expression, its file shipped), so ``pip wheel .`` builds quietly."""

import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_license_is_an_spdx_expression_with_its_file(monkeypatch):
    # the build's own setuptools (pyproject.toml's build-system) is >= 77, the first that
    # reads an SPDX `license`; the `test` extra asks for the same in the test environment
    pytest.importorskip("setuptools", minversion="77")
    from setuptools.config import pyprojecttoml
    from setuptools.dist import Distribution
    from setuptools.warnings import SetuptoolsDeprecationWarning

    monkeypatch.chdir(ROOT)                      # license-files are relative to the project
    with warnings.catch_warnings():
        warnings.simplefilter("error", SetuptoolsDeprecationWarning)
        dist = pyprojecttoml.apply_configuration(Distribution(), "pyproject.toml")
    assert dist.metadata.license_expression == "MIT"
    assert dist.metadata.license_files == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
