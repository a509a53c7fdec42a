"""Shared test fixtures and settings."""

import matplotlib
import pytest

matplotlib.use("Agg")

# Tests that take 20-60 s each (their docstrings say why), run first, longest first. Under
# pytest-xdist's work stealing the first worker starts on them while the others take the rest,
# and idle workers steal the short ones queued behind them; collected in file order instead, a
# long test that starts late runs alone at the end (the last ~170 s of a parallel run were one
# or two such tests on one core, issue 24).
_LONG_FIRST = (
    "test_notebooks.py::test_notebook_executes[03",
    "test_ocp.py::test_ctrl_c_during_solve_stops_now_and_exits_130",
    "test_pointing.py::test_ten_hertz_control_with_latency_holds_with_every_controller",
    "test_pointing.py::test_controllers_add_nothing_to_line_of_sight_knowledge",
    "test_ocp_fatrop.py::test_fatrop_on_the_thermal_slew_matches_ipopt",
    "test_notebooks.py::test_notebook_executes[06",
    "test_ocp_fatrop.py::test_fatrop_and_ipopt_agree_on_the_fixed_time_objectives",
    "test_failure_paths_two.py::test_a_campaign_on_many_workers_shuts_down_quietly",
    "test_campaign.py::test_killed_campaign_resumed_gives_the_same_table",
    "test_mpc.py::test_cli_bench_and_compare",
    "test_notebooks.py::test_notebook_executes",
    "test_ocp.py::test_thermal_slew_resimulation_holds_limits",
    "test_summary_keys.py::test_public_json_keys_are_unchanged",
)


def _long_rank(item: pytest.Item) -> int:
    for rank, prefix in enumerate(_LONG_FIRST):
        if prefix in item.nodeid:
            return rank
    return len(_LONG_FIRST)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The long tests first, longest first; every other test keeps its collected order."""
    items.sort(key=_long_rank)  # stable: ties keep the file order
