"""The documentation's first-ten-minutes path runs as written, in order:
every command of ``docs/getting-started.md``'s ``sh`` blocks, from a
folder laid out like the repository's root, at smaller frame counts."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.render, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "getting-started.md"
#: Frame counts of the page -> what the test renders.
SMALLER = {"20": "3", "24": "2"}
#: Commands that are meant to fail, and how.
FAILS = {"slsim design examples/broken.yaml": (2, "projectors[0].power_w: input should be greater than 0")}


def page_commands() -> list[str]:
    blocks = re.findall(r"```sh\n(.*?)```", PAGE.read_text(), flags=re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip().startswith("slsim ")]


def test_the_page_has_the_path():
    commands = page_commands()
    assert [c.split()[1] for c in commands] == ["design", "budget", "render", "detect", "dataset", "score", "score",
                                                "score", "design", "fig13"]
    outs = [c.split("-o ")[1].split()[0] for c in commands if " -o " in c]
    assert len(outs) == len(set(outs)), "two commands write the same folder"


def test_the_first_ten_minutes_run_as_written(tmp_path):
    for name in ("scenes", "examples", "spectra"):
        os.symlink(ROOT / name, tmp_path / name)
    entry = f"{shlex.quote(sys.executable)} -c 'from slsim.cli import main; main()'"
    for command in page_commands():
        small = re.sub(r"--frames (\d+)", lambda m: f"--frames {SMALLER.get(m.group(1), m.group(1))}", command)
        proc = subprocess.run(entry + small[len("slsim"):], shell=True, cwd=tmp_path, capture_output=True,
                              text=True, timeout=900)
        code, phrase = FAILS.get(command, (0, None))
        assert proc.returncode == code, (command, proc.stdout[-2000:], proc.stderr[-2000:])
        if phrase:
            assert phrase in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert (tmp_path / "out" / "night_set" / "dataset.json").is_file()
    assert (tmp_path / "out" / "fig13_small" / "scores.json").is_file()
