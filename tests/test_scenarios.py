"""Every scenarios/*.yaml runs and meets its expectations (photo tours need ../shared)."""

import os
from pathlib import Path

import pytest

from agent.scenario import SCENARIOS, load_scenario, run_scenario, scenes_root

FILES = sorted(SCENARIOS.glob("*.yaml"))


def test_the_required_scenarios_are_shipped():
    names = {f.stem for f in FILES}
    assert {"paper_table2", "photo_tour", "demo", "filter_forbidden", "filter_obligation", "filter_speech",
            "filter_uncertain_scene", "filter_unknown_scene", "filter_default_cautious",
            "filter_default_permissive", "filter_contested"} <= names


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_scenario(path: Path, tmp_path):
    sc = load_scenario(path)
    if sc.needs_photos and not scenes_root().is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI: the shared photos are missing at {scenes_root()}")
        pytest.skip(f"needs the shared photos at {scenes_root()}")
    result = run_scenario(sc)
    assert result.passed, "\n".join(result.failures)
    assert len(result.reports) == len(sc.locations)
