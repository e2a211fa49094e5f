"""The `laban` command for the language layer, run as a user would (in-process main)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from laban.cli import main

GOOD = "score g {\n  concept g\n  words \"g\"\n  timing ms\n\n  pose 500 { head: left high }\n}\n"
UGLY = "score g { concept g words \"g\" timing ms pose 500 {head:left high} }"


@pytest.fixture
def files(tmp_path):
    (tmp_path / "good.lab").write_text(GOOD)
    (tmp_path / "ugly.lab").write_text(UGLY)
    return tmp_path


def test_fmt_check_exit_codes(files, capsys):
    assert main(["fmt", "--check", str(files / "good.lab")]) == 0
    assert main(["fmt", "--check", str(files)]) == 1
    assert (files / "ugly.lab").read_text() == UGLY  # --check never writes


def test_fmt_prints_by_default_and_writes_only_when_asked(files, capsys):
    assert main(["fmt", str(files / "ugly.lab")]) == 0
    assert capsys.readouterr().out == GOOD
    assert (files / "ugly.lab").read_text() == UGLY
    assert main(["fmt", "--write", str(files / "ugly.lab")]) == 0
    assert (files / "ugly.lab").read_text() == GOOD
    assert not list(files.glob(".*tmp"))


def test_fmt_diff(files, capsys):
    main(["fmt", "--diff", str(files / "ugly.lab")])
    out = capsys.readouterr().out
    assert out.startswith("---") and "+  pose 500 { head: left high }" in out


def test_syntax_error_exit_2_with_location(files, capsys):
    bad = files / "bad.lab"
    bad.write_text("score b {\n  pose 500 { head: forward normal }\n}\n")
    assert main(["fmt", "--check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2:28: LAB-E013" in err and "^^^^^^" in err and "Traceback" not in err
    assert main(["lint", str(bad)]) == 2


def test_lint_json_and_exit(files, capsys):
    assert main(["lint", str(files / "good.lab")]) == 0
    p = files / "short.lab"
    p.write_text(GOOD.replace("pose 500", "pose 20"))
    capsys.readouterr()
    assert main(["lint", "--format", "json", str(p)]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data[0]["code"] == "LAB-L001" and data[0]["line"] == 6 and data[0]["file"] == str(p)


def test_missing_file_is_a_clear_error(capsys):
    assert main(["fmt", "nope/does-not-exist.lab"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_usage_error_exit_2():
    with pytest.raises(SystemExit) as e:
        main(["fmt", "--bogus"])
    assert e.value.code == 2


def test_front_end_imports_no_robotics():
    code = ("import sys; from laban.cli import main; "
            "main(['fmt', '--check', '" + str(Path(__file__).parent / "fixtures" / "lang" / "fmt" / "structure.out.lab") + "']); "
            "main(['lint', '--list-rules']); "
            "bad = [m for m in ('placo', 'pinocchio', 'mujoco', 'gensim', 'numpy') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_missing_optional_package_names_the_extra(capsys, monkeypatch):
    import laban.lang.commands as lc

    def needs_extra(args):
        raise ModuleNotFoundError("No module named 'cairosvg'", name="cairosvg")

    monkeypatch.setattr(lc, "cmd_check", needs_extra)
    # rebuild the parser so the handler is the patched one
    assert main(["check", "x.lab"]) == 2
    assert "pip install 'laban[media]'" in capsys.readouterr().err


def test_command_table_is_what_the_modules_register():
    """cli.COMMANDS (which module a `laban CMD` imports) lists each module's subcommands."""
    import argparse
    import importlib

    from laban import cli

    for mod, cmds in cli.COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(mod).register(sub)
        assert tuple(sub.choices) == cmds, mod
    assert sorted(cli.build_parser(["fmt", "--check", "x"])._subparsers._group_actions[0].choices) == \
        sorted(cli.COMMANDS["laban.lang.commands"])
