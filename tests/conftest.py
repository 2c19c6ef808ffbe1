"""Shared test configuration: hypothesis profiles and the run's seed.

``ci`` (default) is thorough but bounded in time; ``thorough`` is for
benchmarks and releases: ``HYPOTHESIS_PROFILE=thorough pytest``.

Every run draws fresh examples: unless ``--hypothesis-seed=N`` (or the environment's
``HYPOTHESIS_SEED``) is given, a random seed is chosen and forced on every hypothesis
test, and the terminal summary prints it, so a failure found in CI reproduces with one
command: ``pytest --hypothesis-seed=N tests/test_that_failed.py``.
"""

import os
import secrets
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING

import pytest
from hypothesis import HealthCheck, core, settings

if TYPE_CHECKING:
    from trainer_helpers import TrainedRuns

# derandomize=False everywhere: under CI=true Hypothesis's own defaults derandomise
# (the same examples on every run), and the forced seed below would have no effect.
settings.register_profile(
    "ci",
    max_examples=200,
    deadline=None,
    derandomize=False,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.register_profile(
    "thorough",
    max_examples=5000,
    deadline=None,
    derandomize=False,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", max_examples=30, deadline=None, derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def run_seed(given: object, environ: str | None) -> int:
    """The seed of this run: --hypothesis-seed, else HYPOTHESIS_SEED, else a fresh one."""
    for value in (given, environ):
        if value is not None and str(value).strip() != "":
            return int(str(value))
    return secrets.randbelow(2**32)


@pytest.hookimpl(trylast=True)
def pytest_configure(config: pytest.Config) -> None:
    seed = run_seed(config.getoption("hypothesis_seed", None), os.environ.get("HYPOTHESIS_SEED"))
    core.global_force_seed = seed  # type: ignore[attr-defined]
    config.stash[SEED_KEY] = seed
    # pytest-xdist's workers start after this hook and inherit the environment: every
    # worker then forces the seed that this process prints
    os.environ["HYPOTHESIS_SEED"] = str(seed)


SEED_KEY = pytest.StashKey[int]()


@pytest.fixture(scope="module")
def trained_runs(tmp_path_factory: pytest.TempPathFactory) -> "TrainedRuns":
    """Runs trained once per test module and served by config to every test of the module
    that asks for the same one (tests/trainer_helpers.py, TrainedRuns)."""
    from trainer_helpers import TrainedRuns

    return TrainedRuns(tmp_path_factory.mktemp("runs"))


def pytest_report_header(config: pytest.Config) -> str:
    return f"hypothesis seed {config.stash[SEED_KEY]}"


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:  # noqa: ANN001
    seed = config.stash[SEED_KEY]
    terminalreporter.write_line(
        f"hypothesis seed {seed} (reproduce: pytest --hypothesis-seed={seed} ...)")


class _EngineOffLimits:
    """Stands in for the C engine library in a test marked no_c_engine: any use fails."""

    def __getattr__(self, name: str) -> object:
        raise AssertionError(
            f"a test marked no_c_engine used the C engine library (lib.{name}); the sanitizer "
            "run (.ci/run) leaves these tests out, so unmark it")


@pytest.fixture(autouse=True)
def _no_c_engine_guard(request: pytest.FixtureRequest) -> Iterator[None]:
    """Keeps the `no_c_engine` marker true: in a marked test the C engine library
    (engine_c._ffi.lib, where `engine_c.Engine` takes it, and every module global bound to
    it, the test module's `lib` among them) is replaced by a stand-in that fails on use."""
    if request.node.get_closest_marker("no_c_engine") is None:
        yield
        return
    from engine_c import _ffi

    real, guard = _ffi.lib, _EngineOffLimits()
    patch = pytest.MonkeyPatch()
    for module in list(sys.modules.values()):
        try:
            bound = [name for name, value in vars(module).items() if value is real]
        except TypeError:  # an entry without a namespace
            continue
        for name in bound:
            patch.setattr(module, name, guard)
    try:
        yield
    finally:
        patch.undo()
