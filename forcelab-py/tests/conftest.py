"""Shared fixtures: the repository, and the `forcelab` binary the CLI comparisons run (built by
`cargo test --workspace`; FORCELAB_BIN names another)."""

import os
import pathlib
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "forcelab-py" / "examples"))


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def forcelab_bin() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("FORCELAB_BIN", REPO / "target" / "debug" / "forcelab"))
    if not path.exists():
        pytest.fail(f"{path}: no forcelab binary (run `cargo test --workspace --no-run` first, or set FORCELAB_BIN)")
    return path
