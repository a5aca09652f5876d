"""The public API: every name in __all__ exists and the list is sorted."""

import hybridnn


def test_all_names_exist_and_sorted() -> None:
    """Each name in hybridnn.__all__ is importable; __all__ is sorted; a version is set."""
    for name in hybridnn.__all__:
        assert getattr(hybridnn, name) is not None
    assert list(hybridnn.__all__) == sorted(hybridnn.__all__)
    assert hybridnn.__version__.count(".") == 2
