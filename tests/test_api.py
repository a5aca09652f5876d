"""The public API: every name in __all__ exists and the list is sorted."""

import hybridnn


def test_all_names_exist_and_sorted() -> None:
    """Each name in hybridnn.__all__ is importable; __all__ is sorted; a version is set."""
    for name in hybridnn.__all__:
        assert getattr(hybridnn, name) is not None
    assert list(hybridnn.__all__) == sorted(hybridnn.__all__)
    assert hybridnn.__version__.count(".") == 2


def test_readme_example_runs(capsys) -> None:
    """The README's first Python example runs and prints the tool on the wall at (0.61, 0)."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    x = [float(n) for n in re.findall(r"-?\d+\.?\d*", out.strip().splitlines()[-1])]
    assert x == [0.61, 0.0]


def test_readme_own_loop_example_runs() -> None:
    """The README's own-loop example builds a controller whose update gives finite torques."""
    import re
    from pathlib import Path

    import numpy as np

    from hybridnn.scenarios.paper import start_configuration

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", readme, re.S)[1]
    scope = {"t": 0.0, "q": start_configuration(), "qdot": np.zeros(2), "force": 0.0}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["tau"].shape == (2,) and np.isfinite(scope["tau"]).all()
