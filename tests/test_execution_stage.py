"""The execution stage in a run: its config's checks, its files in the trajectory contract, its summary, report
and figures."""

import json

import numpy as np
import pytest

from tripod_opt import cli
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import parse_config
from tripod_opt.outputs.results import TRAJECTORY_ARRAYS

RUN = """
[experiment]
name = "executed"
gaits = ["baseline"]

[gait]
phases = [{ swing_leg = 1, duration_s = 0.5 }, { swing_leg = 2, duration_s = 0.5 },
          { swing_leg = 3, duration_s = 0.5 }]

[output]
animation = false
figures = false

[execution]
mode = "position"

[robustness]
samples = 2
workers = 1
seed = 3
"""


def test_samples_need_an_execution_and_an_execution_urdf_must_exist(tmp_path, capsys):
    with pytest.raises(ConfigError) as error:
        parse_config({"robustness": {"samples": 10}})
    assert error.value.field == "robustness.samples"
    with pytest.raises(ConfigError) as error:
        parse_config({"execution": {"mode": "position", "dt_s": 0.01, "command_period_s": 0.005}})
    assert error.value.field == "execution.command_period_s"
    path = tmp_path / "bad.toml"
    path.write_text(RUN.replace('mode = "position"', 'mode = "position"\nurdf = "missing.urdf"'))
    assert cli.main(["run", str(path), "--results-dir", str(tmp_path / "results")]) == 2
    assert "execution.urdf" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """A run of RUN, and the stage's `ExecutionResult` it wrote its files from."""
    from tripod_opt import experiment

    root = tmp_path_factory.mktemp("execution")
    path = root / "executed.toml"
    path.write_text(RUN)
    results = []

    def keep(*args, **kwargs):
        results.append(stage(*args, **kwargs))
        return results[-1]

    stage = experiment.execute_gaits
    experiment.execute_gaits = keep
    try:
        assert cli.main(["run", str(path), "--results-dir", str(root / "results"), "--quiet"]) == 0
    finally:
        experiment.execute_gaits = stage
    return root / "results" / "executed", results[0]


@pytest.fixture(scope="module")
def run_folder(executed):
    return executed[0]


def test_a_run_writes_the_executed_motion_in_the_trajectory_contract(run_folder):
    for name in ("execution_baseline.npz", "execution_baseline_worst.npz"):
        arrays = np.load(run_folder / name)
        assert set(arrays.files) == set(TRAJECTORY_ARRAYS)
        k = arrays["t"].size
        assert arrays["q"].shape == (k, 9) and arrays["tau"].shape == (k, 6)
        assert arrays["contact_forces"].shape == (k, 3, 2) and arrays["footholds"].shape == (k, 3, 2)
        assert arrays["t"][-1] == pytest.approx(1.5)
        swinging = arrays["swing_leg"] > 0
        assert np.all(arrays["contact_forces"][swinging, arrays["swing_leg"][swinging] - 1] == 0)
        assert np.all(np.abs(arrays["tau"]) <= 0.18 + 1e-12)  # applied: on or inside the servo line
    samples = json.loads((run_folder / "execution_samples.json").read_text())
    assert [r["sample"] for r in samples["baseline"]] == [0, 1]


def test_a_run_summarises_and_reports_the_execution(run_folder):
    summary = json.loads((run_folder / "summary.json").read_text())
    entry = summary["execution"]
    gait = entry["gaits"]["baseline"]
    assert gait["samples"] == 2 and gait["successes"] == sum(r["success"] for r in json.loads(
        (run_folder / "execution_samples.json").read_text())["baseline"])
    assert entry["error_model"]["seed"] == 3 and entry["servo"]["kp_Nm_rad"] == [0.18 / 0.07] * 6
    assert gait["nominal"]["sample"] == -1 and len(gait["nominal"]["tracking_rms_rad"]) == 6
    assert summary["exit_status"] == 0
    report = (run_folder / "report.md").read_text()
    assert "## Execution" in report and "Monte Carlo: 2 samples (seed 3)" in report


def test_the_execution_figures(executed, tmp_path):
    from tripod_opt.outputs.execution_figure import execution_figure_jobs

    for job in execution_figure_jobs(tmp_path, executed[1]):
        job()
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["execution_histograms.png", "execution_tracking.png"]
