"""The ``wmr-design`` entry point: sub-command registry and its error handling."""

import subprocess
import sys

import pytest

from wmr_design import cli


def test_every_registered_module_adds_a_command():
    parser = cli.build_parser()
    commands = parser._subparsers._group_actions[0].choices  # argparse keeps them here
    for expected in ("config", "zn", "report", "simulate", "step", "detect", "plan", "render",
                     "virtual-robot", "deploy"):
        assert expected in commands, f"sub-command {expected!r} is not registered"


def test_closed_pipe_is_not_an_error():
    # `wmr-design config --dump | head -1`: the reader is gone before we write.
    proc = subprocess.Popen([sys.executable, "-m", "wmr_design.cli", "config", "--dump"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()          # no reader left: the first write raises BrokenPipeError
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0
    assert "Broken pipe" not in err and "Traceback" not in err, err


def test_bad_value_is_one_line_with_exit_status_2(tmp_path, capsys):
    bad = tmp_path / "robot.toml"
    bad.write_text("[llc.pi_left]\nkp = -1\n")
    assert cli.main(["config", "--config", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "llc.pi_left.kp" in err and str(bad) in err


@pytest.mark.parametrize("argv", [["--version"]])
def test_version(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 0
    assert "wmr-design" in capsys.readouterr().out
