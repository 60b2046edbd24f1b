"""Shared fixtures: the repository, the crossdem executable (the command line the module is
checked against) and the reference packings."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def target_dir():
    return pathlib.Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")


@pytest.fixture(scope="session")
def crossdem_bin():
    """The command line: $CROSSDEM_BIN, else the release build in the target folder."""
    path = pathlib.Path(os.environ.get("CROSSDEM_BIN") or target_dir() / "release" / "crossdem")
    if not path.exists():
        pytest.fail(f"{path}: no crossdem executable (cargo build --release, or set CROSSDEM_BIN)")
    return path


@pytest.fixture(scope="session")
def run_cli(crossdem_bin):
    def run(*args, check=True):
        p = subprocess.run(
            [str(crossdem_bin), *map(str, args)], capture_output=True, text=True, stdin=subprocess.DEVNULL
        )
        if check and p.returncode != 0:
            raise AssertionError(f"crossdem {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def random500():
    return ROOT / "reference_inputs" / "packings" / "random500.csv"


@pytest.fixture(scope="session")
def fcc():
    return ROOT / "reference_inputs" / "packings" / "fcc.csv"
