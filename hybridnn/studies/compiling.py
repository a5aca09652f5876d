"""The compiled kernels ahead of time: ``hybridnn compile``, and the first run's notice.

numba compiles each kernel on its first call (about 20 s for all of them) and caches it on
disk. [`compile_kernels`][] runs the short cases that reach every kernel the library's runs
use (the paper's arm in both modes, a redundant pose task), so a lab machine can pay that
before a day at the arm; a marker beside the cache says it was done for this numba and this
version of the library, and the command-line runs print a line while they compile without it.
"""

from __future__ import annotations

import time
from importlib.metadata import version
from pathlib import Path

from hybridnn._jit import COMPILED

#: What the first run on a fresh install prints while the kernels compile.
NOTICE = (
    "compiling the kernels on first use (about 20 s, once per install; "
    "`hybridnn compile` does it ahead)"
)


def _marker() -> Path | None:
    """The marker file beside the kernels' cache, or None without the compiler."""
    if not COMPILED:
        return None
    import numba

    from hybridnn.control.kernels import hybrid_reference

    cache = Path(hybrid_reference.stats.cache_path)  # type: ignore[attr-defined]
    return cache / f".hybridnn-{version('hybridnn')}-numba-{numba.__version__}"


def kernels_cached() -> bool:
    """Whether the kernels were compiled for this install (True without the compiler)."""
    marker = _marker()
    return marker is None or marker.is_file()


def mark_cached() -> None:
    """Record that the kernels are compiled (nothing where the cache is not writable)."""
    marker = _marker()
    if marker is None:
        return
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text("the kernels of this hybridnn and numba are compiled and cached\n")
    except OSError:  # a read-only install: the notice shows again, nothing else changes
        pass


def compile_kernels() -> float:
    """Run the short cases that compile every kernel; return the wall time [s].

    The paper's known and nominal-plus-network cases for 10 ms, continuous and sampled, the
    three-link arm on its corner (two planes, a redundant arm) and the panda's circle (a
    pose task), sampled, with the library's defaults.
    """
    from hybridnn.scenarios.build import run_scenario
    from hybridnn.scenarios.paper import run_case

    t0 = time.perf_counter()
    for case in ("known", "nominal-nn"):
        for mode in ("continuous", "sampled"):
            run_case(case, duration=0.01, mode=mode)
    examples = Path(__file__).resolve().parents[2] / "examples"
    for name in ("three_link_corner", "panda_table_circle"):  # two planes; a pose task
        path = examples / f"{name}.toml"
        if path.is_file():  # a source checkout; an installed wheel has the paper's cases
            run_scenario(path, duration=0.01)
    mark_cached()
    return time.perf_counter() - t0
