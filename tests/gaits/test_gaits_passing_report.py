"""bench.gaits_passing's report says a run refined only when its code did (auditor LOW, audit-s12)."""

from bench.gaits_passing import markdown

ROW = dict(point=[3.0, 0.6, 4.3], variant="table", status="Solve_Succeeded", iterations=12, solve_s=3.0,
           cost=0.07, verdict="failed", transcription_error=3.99e-4)


def test_a_run_without_refinement_is_reported_as_such():
    text = markdown([ROW], [dict(command="python -m bench.gaits_passing --slope 4.3", loadavg=[5.2, 0, 0])])
    assert "No solve was refined" in text and "is refined once" not in text
    assert "(load 5.2; no refinement)" in text


def test_a_refining_run_keeps_the_refinement_note():
    text = markdown([ROW], [dict(command="python -m bench.gaits_passing", loadavg=[5.2, 0, 0], refine=True)])
    assert "is refined once to 1.5x the intervals (its '(refined)' line); the totals" in text
    assert "no refinement" not in text
