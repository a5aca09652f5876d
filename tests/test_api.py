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


def test_readme_own_loop_example_runs(tmp_path, monkeypatch) -> None:
    """The README's own-loop example runs its loop and writes an ok run folder."""
    import re
    from pathlib import Path

    import numpy as np

    from hybridnn.scenarios.paper import start_configuration

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", readme, re.S)[1]
    scope: dict = {}
    monkeypatch.chdir(tmp_path)  # it writes out/my_loop
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["metrics"]["status"] == "ok" and scope["metrics"]["force_error_rms"] < 0.2
    assert (tmp_path / "out" / "my_loop" / "force.png").is_file()
    assert np.allclose(scope["q0"], start_configuration())
