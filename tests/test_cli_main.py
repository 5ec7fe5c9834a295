"""The CLI's last line of defence: a closed pipe and a refused write are one line, never a
traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from showroom.app import cli


def test_a_closed_pipe_prints_no_traceback(tmp_path):
    from showroom.io.images import write_image

    img = tmp_path / "a.png"
    write_image(img, np.random.default_rng(0).uniform(0.1, 0.9, (32, 32, 3)), bit_depth="uint8",
                encoding="srgb")
    # `showroom analyse --json | head -c 1`: the reader leaves after one byte
    p = subprocess.run(f"'{sys.executable}' -m showroom analyse '{img}' --json | head -c 1",
                       shell=True, capture_output=True, text=True, timeout=300)
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr
    assert p.stdout == "{"


def test_a_refused_write_is_one_line(monkeypatch, capsys):
    def refuse(args):
        raise OSError(28, "No space left on device", "out/x.png")

    parser = cli.build_parser()
    args = parser.parse_args(["analyse", "x.png"])
    monkeypatch.setattr(cli, "build_parser", lambda *commands: parser)
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    args.run = refuse
    assert cli.main(["analyse", "x.png"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["showroom analyse: error: No space left on device: out/x.png"]


def test_help_imports_no_command_and_no_numpy():
    """``showroom --help`` lists every command from the table alone: it imports none of the
    command modules (nor numpy), so it answers at once."""
    code = ("import sys\nfrom showroom.app import cli\ntry:\n    cli.main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            "print('loaded:', ','.join(sorted(m for m in sys.modules"
            " if m.startswith('showroom.app.cmd_') or m == 'numpy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip().splitlines()[-1] == "loaded:"
    for name, (_, summary) in cli.COMMANDS.items():
        assert name in out.stdout and summary.split()[0] in out.stdout


def test_every_command_registers_under_its_table_name():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(cli.COMMANDS)
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert helps == {name: summary for name, (_, summary) in cli.COMMANDS.items()}
