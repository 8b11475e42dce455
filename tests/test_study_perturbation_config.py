"""The study's perturbation block: the rule named, old runs keep the rule they ran with."""

import shutil
from pathlib import Path

import pytest

from pih_drake.study.__main__ import main
from pih_drake.study.config import ConfigError, load_study
from pih_drake.study.rundir import RunDir
from pih_drake.study.simulators import SimSpec

ROOT = Path(__file__).resolve().parents[1]
PAPER_RUN = ROOT / "docs" / "runs" / "paper"


def test_default_perturbation_is_todays_per_axis_bound():
    p = load_study().simulator.perturbation
    assert (p.rule, p.resolved_rule, p.limit_mm) == (None, "per_axis_mm", 0.49)
    assert "radial offsets up to 0.693 mm" in p.describe()


def test_paper_rule_bounds_each_axis_at_one_sigma_and_reaches_the_simulator():
    cfg = load_study(overrides={"simulator.perturbation.rule": "per_axis_sigma"})
    p = cfg.simulator.perturbation
    assert p.limit_mm == pytest.approx(0.35)
    assert "radial offsets up to 0.495 mm" in p.describe()
    assert SimSpec.from_config(cfg.simulator).max_mm == pytest.approx(0.35)
    wide = load_study(
        overrides={
            "simulator.perturbation.rule": "per_axis_sigma",
            "simulator.perturbation.bound_sigma": 2,
        }
    )
    assert wide.simulator.perturbation.limit_mm == pytest.approx(0.70)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"simulator.perturbation.rule": "radial"}, "simulator.perturbation.rule"),
        (
            {"simulator.perturbation.bound_sigma": 1},
            "bound_sigma applies to rule per_axis_sigma only",
        ),
        (
            {"simulator.perturbation.rule": "per_axis_sigma", "simulator.perturbation.max_mm": 0.3},
            "max_mm applies to rule per_axis_mm only",
        ),
        (
            {
                "simulator.perturbation.rule": "per_axis_sigma",
                "simulator.perturbation.bound_sigma": 0,
            },
            "bound_sigma",
        ),
    ],
)
def test_bad_perturbation_block_is_a_one_line_error(overrides, needle):
    with pytest.raises(ConfigError, match=needle) as e:
        load_study(overrides=overrides)
    assert "\n" not in str(e.value)


def test_committed_run_keeps_its_rule_and_still_opens(tmp_path):
    # a run made before the rule existed: its stored config names only sigma_mm and max_mm
    run = tmp_path / "paper"
    run.mkdir()
    for name in ("config.yaml", "run.json"):
        shutil.copy(PAPER_RUN / name, run / name)
    assert "rule" not in (run / "config.yaml").read_text()
    _, cfg = RunDir.open(run)  # the identity check passes: the new fields are null
    assert cfg.simulator.perturbation.resolved_rule == "per_axis_mm"
    assert cfg.simulator.perturbation.limit_mm == 0.49


def test_changing_the_rule_of_an_old_run_is_refused(tmp_path, capsys):
    run = tmp_path / "paper"
    shutil.copytree(PAPER_RUN, run, ignore=shutil.ignore_patterns("replays", "*.png", "*.html"))
    text = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(
        text.replace("    max_mm: 0.49\n", "    max_mm: 0.49\n    rule: per_axis_sigma\n")
    )
    assert "rule: per_axis_sigma" in (run / "config.yaml").read_text()
    with pytest.raises(ConfigError, match="simulator.perturbation.rule"):
        RunDir.open(run)
    assert main(["report", str(run)]) == 2
