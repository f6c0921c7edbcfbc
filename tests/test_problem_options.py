"""A problem's own command-line options are the options of that problem alone: the F-16's
weather is in ``run`` / ``compare`` / ``tune --problem f16 --help`` and taken there, and neither
listed nor taken for another problem."""

from __future__ import annotations

import pytest

from ppc_flight.cli import build_parser, main
from ppc_flight.commands.problem_options import experiment_of, named_problem

WEATHER = ("--turbulence", "--turbulence-severity", "--turbulence-wind-fps", "--wind-kts",
           "--wind-from-deg", "--estimate-wind")


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "compare", "tune"])
def test_the_weather_is_in_the_f16s_help_alone(capsys, command):
    f16 = _help(capsys, command, "--problem", "f16")
    assert "F-16 weather" in f16 and all(option in f16 for option in WEATHER)
    for problem in ("pendulum", "carhill"):
        text = _help(capsys, command, f"--problem={problem}")
        assert not any(option in text for option in WEATHER), (command, problem)
        assert f"ppc-flight {command} --problem NAME --help" in text   # where they are listed


def test_the_weather_is_refused_for_another_problem_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--problem", "pendulum", "--wind-kts", "20", "--out", str(tmp_path / "o")])
    (line,) = capsys.readouterr().err.splitlines()
    assert e.value.code == 2 and "unrecognized arguments: --wind-kts 20" in line
    assert not (tmp_path / "o").exists()


def test_the_f16s_weather_options_set_its_config():
    args = build_parser().parse_args(["compare", "--problem", "f16", "--wind-kts", "20",
                                      "--estimate-wind", "--set", "disturbance.wind_from_deg=90"])
    _, _, experiment = experiment_of(args)
    assert experiment.config.disturbance.wind_kts == 20.0
    assert experiment.config.disturbance.wind_from_deg == 90.0
    assert experiment.config.wind_estimate.estimate is True


def test_the_problem_is_read_as_argparse_reads_it():
    assert named_problem(["--seeds", "2"], "carhill") == "carhill"
    assert named_problem(["--problem", "f16", "--problem=pendulum"], None) == "pendulum"
    assert named_problem(["--problem"], None) is None
