"""Shared fixtures of the validation suite."""
import pytest


@pytest.fixture(scope="session")
def experiment_dir(tmp_path_factory):
    """One output folder for the whole session, so prepared samples are made once and shared
    by the modules that start from them."""
    return tmp_path_factory.mktemp("experiment")
