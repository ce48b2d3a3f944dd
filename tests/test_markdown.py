"""Every Markdown table the project ships or prints renders: each row has its header's cells (a bare
``|`` inside a cell, as in ``|residual|``, would split it)."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import ROOT

SEP = re.compile(r"^\|(\s*:?-+:?\s*\|)+\s*$")
CELL = re.compile(r"(?<!\\)\|")


def bad_rows(text: str) -> list[str]:
    lines, out, i = text.split("\n"), [], 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and SEP.match(lines[i + 1]):
            n = len(CELL.split(lines[i].strip()))
            j = i + 2
            while j < len(lines) and lines[j].startswith("|"):
                if len(CELL.split(lines[j].strip())) != n:
                    out.append(f"line {j + 1}: {lines[j][:120]}")
                j += 1
            i = j
        else:
            i += 1
    return out


def test_bad_rows_finds_a_bare_bar():
    assert bad_rows("| a | b |\n|---|---|\n| |x| | 2 |\n") and not bad_rows("| a | b |\n|---|---|\n| \\|x\\| | 2 |\n")


def test_every_shipped_markdown_table_renders():
    files = [p for p in ROOT.rglob("*.md") if not any(part in (".venv", "target", "runs", ".git") for part in p.relative_to(ROOT).parts)]
    assert len(files) > 10
    problems = {str(p.relative_to(ROOT)): bad_rows(p.read_text(encoding="utf-8")) for p in files}
    assert not {k: v for k, v in problems.items() if v}


def test_printed_tables_render():
    r = subprocess.run([sys.executable, "-m", "isobridge.cli", "compare", "--suite", "artificial", "--pga", "0.3"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "| system |" in r.stdout and "abs residual (mm)" in r.stdout and not bad_rows(r.stdout)
