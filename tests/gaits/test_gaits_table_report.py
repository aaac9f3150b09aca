"""Issue 16 items 7 and 8 on a small AW table: every row records how it was computed, a
resume with other settings is refused (exit 2, one line), contradictory options are bad
input, runs.csv holds the whole command's wall time, and the report is rebuilt from
table.csv alone (``--report-only``) as a LaTeX table that \\input's: booktabs, caption,
label, solved rows sorted, failures apart, units, fixed precision, chosen columns; every
figure as PDF and 300-dpi PNG. No pdflatex on this machine: the structure is checked."""

from __future__ import annotations

import csv
import json
import re
import shutil
from importlib import metadata

import numpy as np
import pytest
from PIL import Image

from problems.gaits import table
from problems.gaits.latex import latex_table
from problems.gaits.stored import read_table
from problems.gaits.walkers import walker_task

@pytest.fixture(scope="module")
def solved_table(aw_small_table):
    """The session's small AW table (tests/gaits/conftest.py)."""
    return aw_small_table


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_every_row_records_its_settings_and_the_command_time(solved_table):
    out, elapsed = solved_table
    for r in rows(out / "table.csv"):
        assert r["method"] == "hermite-simpson" and r["intervals"] == "20" and r["max_iter"] == "300"
        assert float(r["resim_tol"]) == 1e-4 and float(r["target_rtol"]) == 1e-3 and float(r["ipopt_tol"]) > 0
        assert r["knee_sequence_setting"] == "none"
        assert r["package_version"] == metadata.version("physmotion")
    run, = rows(out / "runs.csv")
    # the whole command (imports aside): more than the sum of the points, less than the call
    assert sum(float(r["seconds"]) for r in rows(out / "table.csv")) <= float(run["wall_time_s"]) <= elapsed
    assert run["computed"] == "4" and "--nodes 20" in run["command"]
    assert run["workers"] == "1" and float(run["load_start"]) >= 0 and float(run["load_end"]) >= 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total_command_wall_time_s"] == pytest.approx(float(run["wall_time_s"]))
    times = summary["point_seconds"]
    assert times["all"]["count"] == 4 == times["solved"]["count"] + times["failed"]["count"]
    assert times["all"]["q10"] <= times["all"]["q50"] <= times["all"]["q100"]
    assert times["all"]["sum"] == pytest.approx(summary["sum_point_seconds"])
    assert summary["settings"]["intervals"] == ["20"]


@pytest.mark.slow
@pytest.mark.parametrize("change,setting", [(["--nodes", "30"], "intervals"),
                                            (["--method", "trapezoidal"], "method"),
                                            (["--max-iter", "50"], "max_iter")])
def test_resume_with_other_settings_is_refused(solved_table, aw_small_table_args, capsys, change, setting):
    out, _ = solved_table
    before = (out / "table.csv").read_bytes()
    args = aw_small_table_args + ["--out", str(out)]
    if change[0] in args:
        i = args.index(change[0])
        args[i + 1] = change[1]
    else:
        args += change
    with pytest.raises(SystemExit) as exit_info:
        table.main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"point computed with {setting}=" in err and "this run asks for" in err
    assert (out / "table.csv").read_bytes() == before


@pytest.mark.parametrize("args,message", [
    (["--report-only", "--nodes", "30"], "--report-only solves nothing; drop --nodes"),
    (["--knee-sequence", "free"], "applies to a walker with knees"),
    (["--columns", "speed_kmh,bogus"], "unknown column"),
    (["--max-iter", "0"], "--max-iter must be >= 1"),
])
def test_contradictory_table_options_exit_2(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        table.main(["--model", "anthropomorphic", "--out", str(tmp_path / "t"), *args])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not (tmp_path / "t").exists()


def check_latex(tex: str) -> None:
    """What \\input needs: balanced environments and braces, equal cells per row, booktabs."""
    for env in ("longtable",):
        assert tex.count(rf"\begin{{{env}}}") == tex.count(rf"\end{{{env}}}") >= 1
    assert tex.count("{") - tex.count(r"\{") == tex.count("}") - tex.count(r"\}")
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex and r"\hline" not in tex
    for spec, body in re.findall(r"\\begin\{longtable\}\{((?:[^{}]|\{[^{}]*\})*)\}(.*?)\\end\{longtable\}",
                                 tex, re.S):
        n = len(re.sub(r"p\{[^}]*\}", "p", spec))
        for line in body.splitlines():
            if line.endswith(r"\\") and not line.startswith(r"\caption"):
                cells = re.sub(r"\\&", "", line).count("&") + 1
                assert cells == n, (line, n)


@pytest.mark.slow
def test_report_only_rebuilds_the_report_from_table_csv(solved_table, tmp_path, capsys):
    out = tmp_path / solved_table[0].name        # a copy: the session's table stays as computed for other files
    shutil.copytree(solved_table[0], out)
    for name in ("table.tex", "fig3_3_controls.png", "fig3_3_controls.pdf", "summary.json"):
        (out / name).unlink()
    assert table.main(["--model", "anthropomorphic", "--report-only", "--out", str(out),
                       "--columns", "speed_kmh,step_length_m,control_kappa,resim_error"]) == 0
    tex = (out / "table.tex").read_text()
    check_latex(tex)
    assert r"\caption{Anthropomorphic Walker optimal gaits: 4 of 4 computed points solved" in tex
    assert rf"\label{{tab:gaits-{out.name}}}" in tex and r"$\kappa$" in tex and "(km/h)" in tex
    body = [line for line in tex.splitlines() if re.match(r"^\d", line)]
    assert [line.split(" & ")[:2] for line in body] == [["4.0", "0.60"], ["4.0", "0.70"], ["5.0", "0.60"], ["5.0", "0.70"]]
    assert all(re.fullmatch(r"\$-?\d\.\d\\times10\^\{-?\d+\}\$ \\\\", line.split(" & ")[3]) for line in body)
    for name in ("fig3_3_controls", "fig3_4_impulse_fit"):
        assert (out / f"{name}.pdf").exists()
        with Image.open(out / f"{name}.png") as image:
            assert round(image.info["dpi"][0]) == 300


def test_latex_sorts_solved_rows_and_lists_failures_apart():
    walker = walker_task("kneed")
    n = 4
    t = {"speed_kmh": np.array([5.0, 3.0, 4.0, 3.0]), "step_length_m": np.array([0.7, 0.7, 0.5, 0.5]),
         "slope_deg": np.array([0.0, 0.0, 4.3, 0.0]),
         "status": np.array(["solved", "solved", "solved", "failed"]),
         "reason": np.array(["", "", "", "re-simulation error 0.5 > 1e-4; 50% off_target"]),
         "knee_sequence": np.array(["free", "strike-release", "free", "free"]),
         "cost": np.array([0.02, 0.03, 0.04, np.nan]), "max_floquet": np.array([213.5, 1.15, 2.5e5, np.nan])}
    for c in ("kK1", "kK2", "kH", "kTo", "phi0To", "iota"):
        t[f"control_{c}"] = np.array([6.4e-08, 0.0686, -0.5, np.nan])
    tex = latex_table(t, walker)
    check_latex(tex)
    solved_block, failed_block = tex.split(r"\end{longtable}")[:2]
    body = [line for line in solved_block.splitlines() if re.match(r"^\d", line)]
    assert [line.split(" & ")[:3] for line in body] == [["3.0", "0.70", "+0.00"], ["5.0", "0.70", "+0.00"],
                                                         ["4.0", "0.50", "+4.30"]]   # slopes -2.15 and 2.15 need 2 decimals
    assert r"\midrule" in solved_block.split(body[1])[1].split(body[2])[0]     # a rule between slopes
    assert " 0.000 " in body[1] and " 0.069 " in body[0] and "$-$0.500" in body[2]   # fixed decimals
    assert r"$2.5\times10^{5}$" in body[2] and " 214 " in body[1]
    assert "3 of 4 computed points solved" in tex and r"Table~\ref{tab:gaits-kneed-failed}" in tex
    assert r"\label{tab:gaits-kneed-failed}" in failed_block
    assert r"0.5 \textgreater{} 1e-4; 50\% off\_target" in failed_block
    assert r"$\gamma$ ($^\circ$)" in tex and r"$\kappa_{K1}$" in tex and r"$\phi^0_{To}$" in tex
    assert "free" not in failed_block.split(r"\endlastfoot")[1].split("re-simulation")[0]   # no controls there


def test_read_table_of_a_committed_table_has_the_columns_the_report_uses():
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "results" / "gaits" / "anthropomorphic" / "table.csv"
    if not path.exists():
        pytest.skip("no committed AW table")
    t = read_table(path)
    check_latex(latex_table(t, walker_task("anthropomorphic")))


@pytest.mark.slow
def test_report_only_of_another_walkers_table_is_bad_input(solved_table, capsys):
    out, _ = solved_table
    with pytest.raises(SystemExit) as exit_info:
        table.main(["--model", "kneed", "--report-only", "--out", str(out)])
    assert exit_info.value.code == 2
    assert "not a kneed gait table" in capsys.readouterr().err


def test_summary_lists_each_unreached_point_with_its_neighbours():
    """Issue 16 item 2: a grid point without a row is listed with why (no solved neighbour:
    the continuation cannot start it; else the run ended first)."""
    from problems.gaits.report import unreached_points

    rows = {"status": np.array(["solved", "failed"]), "speed_kmh": np.array([2.0, 2.5]),
            "step_length_m": np.array([0.5, 0.5]), "slope_deg": np.array([0.0, 0.0])}
    found = unreached_points(walker_task("anthropomorphic"), rows)     # 11 x 15 x 1 grid
    assert found["count"] == 165 - 2
    by_point = {(p["speed_kmh"], p["step_length_m"]): p for p in found["points"]}
    assert by_point[(2.0, 0.55)]["solved_neighbours"] == 1 and "ended before" in by_point[(2.0, 0.55)]["why"]
    far = by_point[(3.0, 0.5)]
    assert (far["solved_neighbours"], far["failed_neighbours"], far["unreached_neighbours"]) == (0, 1, 2)
    assert far["why"].startswith("no solved grid neighbour")
    assert found["without_solved_neighbour"] == 163 - 1                 # only (2.0, 0.55) touches the solved point
