"""bench.gaits_reach's summary of a speed chain: farthest converged, exact gaits, first
failure, up and down in speed (stand-in steps, no solve); a seed row without a plain
stored optimum is a recorded one-line reason, not a crash."""

import pytest

from bench.gaits_reach import CHAINS, SeedUnusable, markdown, part_key, run_chain, seed_optimum, summary

LOW = dict(height_m=-1e-10, ahead_m=1e-7, node_fraction=0.5)


def _step(speed, success, judge=None, refined=None, seed=False):
    row = dict(speed_kmh=speed, success=success, ipopt_status="Solve_Succeeded" if success else "Maximum_Iterations_Exceeded",
               iterations=10, wall_s=1.0, cost=0.2, controls_at_bounds={"dTo": dict(value=0.0, bound="lower", multiplier=0.5)},
               constraints={"swing-foot clearance": dict(rows=3, active=2, max_multiplier=500.0, max_violation=0.0),
                            "equations of motion": dict(rows=9, active=0, max_multiplier=None, max_violation=0.2)})
    if success:
        row["energy"] = dict(climb=0.4, collision=-0.2, impulse=0.2, torso=0.5, stance_knee=-0.1, swing_knee=-0.1)
        row["judge"] = dict(status=judge, reason="", transcription_error=1e-7 if judge == "solved" else 7.3,
                            resim_step_m=0.5, max_floquet=2.0, lowest_swing_foot=LOW)
    if refined:
        row["refined"] = dict(status=refined, intervals=122, transcription_error=1e-6, cost=0.21, max_floquet=9.0)
    return dict(row, seed=True) if seed else row


def test_summary_and_report_of_an_uphill_chain():
    part = dict(key="0.9", slope_deg=4.3, step_length_m=0.9, seed_kmh=4.0, knee_sequence="strike-release", finished=True,
                loadavg=[7.0, 0, 0], steps=[_step(4.0, True, "solved", seed=True), _step(4.5, True, "failed"),
                                           _step(5.0, True, "failed", refined="solved"), _step(5.5, False),
                                           _step(5.25, True, "failed")])
    s = summary(part)
    assert s["highest_converged_kmh"] == 5.25 and s["highest_exact_kmh"] == 5.0 and s["exact_kmh"] == [5.0]
    assert s["first_not_converged_kmh"] == 5.5 and s["bounds_at_highest"]["dTo"]["multiplier"] == 0.5
    text = markdown({"parts": {"0.9": part}})
    assert "| +4.3 | 0.9 | strike-release | 4 | 5.25 | 5 | 5.5 | dTo=0 lower (0.5) | yes | 0.01 |" in text
    assert "violated: equations of motion 0.2" in text and "refined on 122 intervals: solved" in text


def test_a_downhill_chain_reports_its_slowest_speeds():
    part = dict(key="-4.3_0.5", slope_deg=-4.3, step_length_m=0.5, seed_kmh=4.0, knee_sequence="strike-release",
                finished=True, loadavg=[7.0, 0, 0], steps=[_step(4.0, True, "solved", seed=True),
                                                          _step(3.5, True, "solved"), _step(3.0, False),
                                                          _step(3.25, True, "failed")])
    s = summary(part)
    assert s["highest_converged_kmh"] == 3.25 and s["highest_exact_kmh"] == 3.5 and s["first_not_converged_kmh"] == 3.0


def test_part_keys():
    assert part_key("1.0") == "1" and part_key("-4.30_0.50") == "-4.3_0.5" and CHAINS["-4.3_0.5"][4] == 3.0
    with pytest.raises(ValueError):
        part_key("0.55")


def test_a_touched_seed_row_is_a_one_line_error_not_a_crash():
    """The committed KW table's -4.3 deg 0.9 m 4 km/h row is a touch retry's optimum
    (bent-contact+touch, another NLP layout): the chain seeded there died with a TypeError."""
    with pytest.raises(SeedUnusable, match="stores no optimum of the plain bent-contact NLP"):
        seed_optimum("bent-contact", (4.0, 0.9, -4.3))
    with pytest.raises(SeedUnusable, match="no point"):
        seed_optimum("strike-release", (4.25, 0.9, -4.3))
    slope, step_m, speed, sequence, _ = CHAINS["-4.3_0.9"]      # the chain starts at the next slowest plain row
    nodes, w = seed_optimum(sequence, (speed, step_m, slope))
    assert nodes == 54 and w.ndim == 1


def test_a_chain_whose_seed_is_unusable_is_recorded_and_skipped(monkeypatch):
    monkeypatch.setitem(CHAINS, "touched", (-4.3, 0.9, 4.0, "bent-contact", 3.0))
    saved = []
    part = run_chain("touched", deadline=0.0, save=saved.append)
    assert part["finished"] and part["steps"] == [] and "bent-contact+touch" in part["seed_error"]
    assert saved == [part]
    assert "Not run: the table's point (4.0, 0.9, -4.3)" in markdown({"parts": {"touched": part}})


def test_a_chain_down_in_speed_uphill_reports_its_slowest_speeds():
    part = dict(key="4.3_1", slope_deg=4.3, step_length_m=1.0, seed_kmh=5.0, last_kmh=4.0, knee_sequence="strike-release",
                finished=True, loadavg=[7.0, 0, 0], steps=[_step(5.0, True, "solved", seed=True),
                                                          _step(4.5, True, "failed"), _step(4.0, True, "solved")])
    s = summary(part)
    assert s["highest_converged_kmh"] == 4.0 and s["highest_exact_kmh"] == 4.0 and CHAINS["4.3_1"][2:] == (
        5.0, "strike-release", 4.0)
