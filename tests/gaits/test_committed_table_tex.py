"""Issue 16 item 8 on the committed tables' table.tex: it \\input's cleanly. No TeX engine is
installed here (no pdflatex, latex, lualatex, xelatex or tectonic), so this is a parse in
Python of what \\input needs from a file of LaTeX: every control sequence one the preamble
line names (booktabs, longtable) or the LaTeX kernel defines, braces that never close before
they open and balance, math shifts paired within each line, TeX's special characters
(# _ ^ % &) escaped or where they belong (^ and _ in math or a \\label, & between cells, ~ a tie), each
environment closed in order, and as many cells in every row as the column spec has columns."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

GAITS = Path(__file__).resolve().parents[2] / "results" / "gaits"
TABLES = [GAITS / "kneed" / "table.tex", GAITS / "anthropomorphic" / "table.tex",
          GAITS / "runs" / "kneed_f088345" / "table.tex"]

KNOWN = {
    # LaTeX kernel (text, math, structure)
    "begin", "end", "caption", "label", "ref", "small", "scriptsize", "footnotesize", "begingroup", "endgroup",
    "shortstack", "textgreater", "textless", "linewidth", "le", "ge", "max", "circ", "kappa", "phi", "iota",
    "gamma", "ell", "lambda", "Delta", "mu", "sigma", "theta", "alpha", "beta", "delta", "omega", "tau", "times",
    "cdot", "pm", "textbf", "emph", "mathrm", "texttt", "input", "usepackage", "noindent",
    # booktabs
    "toprule", "midrule", "bottomrule", "cmidrule", "addlinespace",
    # longtable
    "endfirsthead", "endhead", "endfoot", "endlastfoot",
}
CONTROL_SYMBOLS = set("\\,&%_#${} ;!")


def strip_comment(line: str) -> str:
    """The line without its TeX comment (an unescaped % and what follows)."""
    return re.split(r"(?<!\\)%", line, maxsplit=1)[0]


def check_inputs_cleanly(tex: str) -> None:
    """Raise AssertionError naming the first thing that would stop \\input of ``tex``."""
    lines = tex.splitlines()
    assert lines and lines[0].startswith("%") and "booktabs" in lines[0] and "longtable" in lines[0]
    body = [strip_comment(line) for line in lines]
    depth, envs = 0, []
    for number, line in enumerate(body, start=1):
        where = f"line {number}: {line[:80]}"
        for name in re.findall(r"\\([A-Za-z]+)", line):
            assert name in KNOWN, f"unknown control sequence \\{name} ({where})"
        for symbol in re.findall(r"\\([^A-Za-z])", line):
            assert symbol in CONTROL_SYMBOLS, f"control symbol \\{symbol} ({where})"
        plain = re.sub(r"\\.", "", line)                     # escaped characters and \\ removed
        for char in plain:
            depth += {"{": 1, "}": -1}.get(char, 0)
            assert depth >= 0, f"}} before its {{ ({where})"
        assert plain.count("$") % 2 == 0, f"unpaired $ ({where})"
        outside = re.sub(r"\$[^$]*\$|\\(?:label|ref)\{[^}]*\}", "", re.sub(r"\\(?![A-Za-z]).", "", line))
        for special in "#^_":
            assert special not in outside, f"unescaped {special} outside math ({where})"
        for kind, env in re.findall(r"\\(begin|end)\{([a-z]+)\}", line):
            if kind == "begin":
                envs.append(env)
            else:
                assert envs and envs.pop() == env, f"\\end{{{env}}} closes another environment ({where})"
    assert depth == 0, "unbalanced braces at the end"
    assert not envs, f"environments left open: {envs}"
    text = "\n".join(body)
    assert "\\begingroup" not in text or text.count("\\begingroup") == text.count("\\endgroup")
    tables = re.findall(r"\\begin\{longtable\}\{((?:[^{}]|\{[^{}]*\})*)\}(.*?)\\end\{longtable\}", text, re.S)
    assert tables, "no longtable"
    for spec, rows in tables:
        columns = len(re.findall(r"[lrc]|p\{[^}]*\}", spec))
        assert "\\caption{" in rows and "\\label{" in rows and "\\toprule" in rows and "\\bottomrule" in rows
        for line in rows.splitlines():
            if line.rstrip().endswith("\\\\") and not line.startswith("\\caption"):
                cells = re.sub(r"\\&", "", line).count("&") + 1
                assert cells == columns, f"{cells} cells, {columns} columns: {line[:80]}"


@pytest.mark.parametrize("path", TABLES, ids=lambda p: p.parent.name)
def test_committed_table_tex_inputs_cleanly(path):
    if not path.exists():
        pytest.skip(f"no {path}")
    check_inputs_cleanly(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("bad, what", [
    ("\\caption{x}}", "before its"), ("a_b \\\\", "unescaped _"), ("$x \\\\", "unpaired"),
    ("\\hline", "unknown control sequence"), ("\\begin{longtable}{rr}\\end{table}", "closes another"),
])
def test_the_check_catches_what_breaks_input(bad, what):
    tex = "% needs \\usepackage{booktabs,longtable}\n" + bad + "\n"
    with pytest.raises(AssertionError, match=what):
        check_inputs_cleanly(tex)
