"""Thread settings for the test process, before numpy loads OpenBLAS (poresph sets the
same defaults on import, but pytest may import numpy first); the fixtures the test
modules share (the case texts are in tiny_cases.py)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import pytest  # noqa: E402

import tiny_cases  # noqa: E402


@pytest.fixture(scope="module")
def one_numba_thread():
    """In-process runs on one thread, like the subprocesses (2 shared cores: threads
    hurt); modules that run cases use it with pytestmark."""
    import numba
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture
def solitary_case_file(tmp_path):
    """tiny_cases.SOLITARY as tmp_path/tiny.toml."""
    path = tmp_path / "tiny.toml"
    path.write_text(tiny_cases.SOLITARY)
    return path


@pytest.fixture(scope="module")
def restart_case_file(tmp_path_factory):
    """tiny_cases.RESTART as a file shared by a module's tests."""
    path = tmp_path_factory.mktemp("case") / "tiny.toml"
    path.write_text(tiny_cases.RESTART)
    return path


@pytest.fixture
def droplet_case_file(tmp_path):
    """tiny_cases.DROPLET as tmp_path/droplet.toml."""
    path = tmp_path / "droplet.toml"
    path.write_text(tiny_cases.DROPLET)
    return path
