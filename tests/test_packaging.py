"""pyproject.toml's metadata as setuptools reads it: no deprecation warning (the
``license`` an SPDX expression, its file shipped), so ``pip wheel .`` builds quietly."""

import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_license_is_an_spdx_expression_with_its_file(monkeypatch):
    pyprojecttoml = pytest.importorskip("setuptools.config.pyprojecttoml")
    from setuptools.dist import Distribution

    monkeypatch.chdir(ROOT)                      # license-files are relative to the project
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # setuptools' deprecations fail the test
        dist = pyprojecttoml.apply_configuration(Distribution(), "pyproject.toml")
    assert dist.metadata.license_expression == "MIT"
    assert dist.metadata.license_files == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
