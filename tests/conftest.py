import os
import signal

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import pamjoint as pj  # noqa: E402

# Settings spread over P_N 1-3e5 Pa, dP 0.2-1e5 Pa, dt 0.05-0.2 s, inside the working area
SPREAD = [
    (1.0e5, 0.2e5, 0.05),
    (1.3e5, 0.8e5, 0.07),
    (1.5e5, 0.4e5, 0.10),
    (1.7e5, 0.6e5, 0.20),
    (2.0e5, 0.3e5, 0.08),
    (2.2e5, 1.0e5, 0.06),
    (2.5e5, 0.5e5, 0.15),
    (2.7e5, 0.7e5, 0.18),
    (3.0e5, 0.25e5, 0.11),
    (3.0e5, 0.5e5, 0.20),
    (1.1e5, 0.55e5, 0.16),
]

PAPER_PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)


def some_slow(values, keep, ids=None):
    """``values`` as pytest parameters: those at the indices ``keep`` in the default suite,
    the others with the long tests (marked slow); ``ids(value)`` names each."""
    return [
        pytest.param(
            v, id=None if ids is None else ids(v), marks=() if i in keep else pytest.mark.slow
        )
        for i, v in enumerate(values)
    ]


def four_number_dmsp10(*valves: str) -> pj.Joint:
    """The paper's pendulum with the 100 mm DMSP-10 made from four data-sheet numbers under
    Tondu-Lopez (the retired preset ``festo-dmsp-10``): a real muscle under a braid law,
    behind the named valve presets."""
    fields = pj.presets.muscle_from_datasheet(0.010, 0.100, 630.0, 6e5, 0.25, 8e5)
    if valves:
        fields.update(pj.presets.preset_fields(*valves))
    return pj.Joint.paper().replace(**fields)


# the public contract of `pamjoint cycle --json` and LimitCycle.to_dict
CYCLE_JSON_KEYS = (
    "amplitude_deg",
    "amplitude_rad",
    "period_s",
    "multipliers",
    "multiplier",
    "power_mW",
    "dmap_dwidth",
    "deadbeat_gain",
    "in_working_area",
    "status",
)


_REPORT: list[str] = []


@pytest.fixture
def report():
    """report(line): a line for the 'pamjoint numbers' block printed after the tests."""
    return _REPORT.append


def pytest_configure(config):
    # A suite started in the background by a non-interactive shell inherits Ctrl-C
    # ignored (and its children would too): the tests of Ctrl-C need it as a terminal
    # gives it, to this process and to the commands it starts.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    _start_compiling(config)


_COMPILING: list = []  # the process compiling the kernel sets while the tests run

# the files whose tests call no kernel (test_warm_up.py checks it): the suite run whole
# starts with them, while the kernel sets compile beside it
KERNEL_FREE = (
    "test_compile_ahead.py",
    "test_examples.py",
    "test_interrupts.py",
    "test_joint.py",
    "test_kneed_reference.py",
    "test_layers.py",
    "test_muscle.py",
    "test_plants.py",
    "test_readme.py",
    "test_timings.py",
    "test_units.py",
    "test_warm_up.py",
)


def _run_whole(config) -> bool:
    return config.args_source is pytest.Config.ArgsSource.TESTPATHS


# then the files whose work waits for compiled kernels (a joint's atlas, a walker's largest
# push, the docs' continuations, every kernel compiled once, the kneed walker's gaits, the
# explorer's gait map): on an empty cache they waited 4-20 s each early in the run; late
# in it, the warm-up has compiled them
RUN_LATE = ("test_atlas.py", "test_disturbances.py", "test_docs.py", "test_engine.py",
            "test_explore.py", "test_kneed_walker.py")  # fmt: skip
# and last: the docstrings' examples (one is pamjoint.compile_kernels, which waits for the
# cache's lock while the warm-up compiles any plant)
RUN_LAST = ("test_doctests.py",)


def _place(item) -> int:
    name = item.path.name
    return 0 if name in KERNEL_FREE else 2 if name in RUN_LATE else 3 if name in RUN_LAST else 1


def pytest_collection_modifyitems(config, items):
    if _run_whole(config):
        items.sort(key=_place)  # stable: each group in its usual order


def _start_compiling(config):
    """The suite run whole (no files named) starts ``pamjoint compile`` beside itself, as
    it starts: on a machine with two cores the kernel sets compile on the second while
    the tests are collected and run on the first, and a test that needs one waits for
    (or loads) what it compiled; on a warm cache it only loads them. The tests are the
    same either way (the cache's lock makes each compilation one, whoever asks first)."""
    if not _run_whole(config) or os.environ.get("PAMJOINT_TEST_WARM_UP", "1") == "0":
        return
    import subprocess
    import sys

    plants = ("joint", "pneumatic", "simplest", "kneed")  # in the order the files need them
    _COMPILING.append(
        subprocess.Popen(
            [sys.executable, "-m", "pamjoint", "compile", *plants],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # its child with it: stopped together at the end
        )
    )


def pytest_sessionfinish(session):
    for proc in _COMPILING:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        proc.wait()


def pytest_terminal_summary(terminalreporter):
    if _REPORT:
        terminalreporter.section("pamjoint numbers (computed vs. paper / reference)")
        for line in _REPORT:
            terminalreporter.write_line(line)


@pytest.fixture(scope="session")
def joint():
    return pj.Joint.paper()


@pytest.fixture(scope="session")
def paper_cycle(joint):
    return pj.find_limit_cycle(PAPER_PULSE, joint=joint)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
