"""Shared fixtures of the Python tests: the repository root and the `coop` CLI binary."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture
def repo():
    return REPO


@pytest.fixture
def coop_bin():
    """The `coop` CLI: $COOP_BIN (set by crates/coop-cli/tests/python.rs), else a built one."""
    env = os.environ.get("COOP_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "coop"
        if p.exists():
            return str(p)
    found = shutil.which("coop")
    if found:
        return found
    pytest.fail("no coop binary: set COOP_BIN, or `cargo build -p coop-cli` first")


def example(name):
    """An example scenario file of examples/dual_two_link (or another example directory)."""
    return REPO / "examples" / name


def write_sweep(path, scenario, set, grid):
    """Writes a sweep file at `path` and returns it: `scenario`, then a `[set]` and a `[grid]`
    table; `set` and `grid` map dotted keys to their values as TOML text."""

    def table(name, entries):
        return [f"[{name}]"] + [f'"{k}" = {v}' for k, v in entries.items()]

    lines = [f'scenario = "{scenario}"', *table("set", set), *table("grid", grid)]
    path.write_text("\n".join(lines) + "\n")
    return path
