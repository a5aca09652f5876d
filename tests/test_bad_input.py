"""Many malformed scenario files and URDFs: each gets a clean, typed error."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridnn import HybridNNError, RobotLoadError, RobotModel, ScenarioError
from hybridnn.cli.main import main
from hybridnn.scenarios.build import SCHEMA, build_scenario, parse_scenario

VALID = {
    "duration": 0.05,
    "robot": {"urdf": "two_link_planar", "frame": "tool", "task": "planar"},
    "surface": {"point": [0.61, 0.0], "normal": [1.0, 0.0], "stiffness": 1e4},
    "force": {"desired": 20.0},
}

values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-2, 2), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
sections = st.sampled_from([s for s in SCHEMA if s])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    section=sections,
    key=st.one_of(
        st.sampled_from(sorted({k for v in SCHEMA.values() for k in v})), st.text(max_size=6)
    ),
    value=values,
)
def test_any_bad_value_is_a_scenario_error(section: str, key: str, value) -> None:
    """Setting any key of any section to any value either loads or raises a HybridNNError."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in VALID.items()}
    data.setdefault(section, {})
    if value is None:
        data[section].pop(key, None)
    else:
        data[section][key] = value
    try:
        scenario = parse_scenario(data, "fuzz.toml")
    except ScenarioError as exc:
        assert "fuzz.toml" in str(exc)
        return
    try:
        build_scenario(scenario)
    except HybridNNError:
        pass


BROKEN_URDFS = [
    "",
    "not xml at all",
    "<robot>",
    "<robot name='r'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
    "<child link='b'/></joint></robot>",
    "<robot name='r'><link name='a'><inertial><mass value='x'/></inertial></link></robot>",  # nv=0
    "<robot name='r'></robot>",
    "<robot name='r'><link name='a'/><link name='a'/></robot>",
    "<?xml version='1.0'?><robot name='r'><link name='a'></robot>",
    "<robot name='r'><joint name='j' type='weird'/></robot>",
]


@pytest.mark.parametrize("text", BROKEN_URDFS)
def test_broken_urdf_texts(text: str) -> None:
    """Each broken URDF text is a RobotLoadError, never a crash or another exception."""
    with pytest.raises(RobotLoadError):
        RobotModel.from_urdf_string(text, "a")


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("duration = 'long'", "duration = 'long': expected a number"),
        (
            "duration=1\n[robot]\nname = 'ur5'\nframe = 'tool9'\n[surface]\npoint=[0,0,0]\n"
            "normal=[0,0,1]\nstiffness=1e4\n[force]\ndesired=1",
            "no frame 'tool9'",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'missing.urdf'\nframe = 't'\n[surface]\npoint=[0,0]\n"
            "normal=[1,0]\nstiffness=1e4\n[force]\ndesired=1",
            "URDF file not found",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\nlocked_joints=['x']\n"
            "task='planar'\n[surface]\npoint=[0.61,0]\nnormal=[1,0]\nstiffness=1e4\n[force]\n"
            "desired=1",
            "no joint 'x'",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\ntask='planar'\n"
            "[surface]\npoint=[0.61,0]\nnormal=[nan,0]\nstiffness=1e4\n[force]\ndesired=1",
            "entries must be finite",
        ),
        (
            "duration = 1\n[robot]\nurdf = 'two_link_planar'\nframe = 'tool'\ntask='planar'\n"
            "[surface]\npoint=[5,0]\nnormal=[1,0]\nstiffness=1e4\n[force]\ndesired=1",
            "cannot put 'tool' at the start",
        ),
    ],
)
def test_cli_bad_scenarios_one_clean_line(tmp_path, capsys, toml: str, needle: str) -> None:
    """From the CLI, each bad scenario is one 'hybridnn: error:' line, exit 2, no traceback."""
    path = tmp_path / "s.toml"
    path.write_text(toml)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and err.startswith("hybridnn: error:")
    assert needle in err
