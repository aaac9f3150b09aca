"""bench.gaits_chain_why.reason on made-up diagnoses: an early heel strike (a scuff ends the
step) and an exact flow that leaves the transcription at a phase end."""

from bench.gaits_chain_why import reason

LOCKED = [[True, False], [True, True], [False, True]]


def _row(events, errors=None):
    diagnosis = dict(phase_locked=LOCKED, phase_ends=[0.3, 0.5, 0.7], flow_events=events,
                     least_between_points={"clearance": [-2e-7, 0.35]}, growth_per_phase=[3.0, 2.9, 22.0])
    if errors is not None:
        diagnosis["error_at_phase_ends"] = errors
    constraints = {"swing-foot clearance": dict(active=4, max_multiplier=700.0),
                   "periodicity": dict(active=1, max_multiplier=0.01)}
    return dict(diagnosis=diagnosis, constraints=constraints)


def test_an_early_heel_strike_ends_the_step():
    text = reason(_row([[0.3, "limit:swing_knee"], [0.43, "heel_strike"]]))
    assert "swing-foot clearance pressed hardest (multiplier magnitude 700)" in text
    assert "strikes the ground at 0.4300 s, in phase 1 (both knees locked)" in text and "|" not in text


def test_the_flow_leaves_the_transcription_in_a_slow_phase():
    text = reason(_row([[0.3, "limit:swing_knee"], [0.5, "release:stance_knee"], [0.72, "heel_strike"]],
                       errors=[1e-9, 2.5, 1.8]))
    assert "leaves the transcription in phase 1 (both knees locked: state error 1e-09 at its start, 2.5" in text
    assert "fastest in phase 2 (stance knee free, swing knee locked, 22.0/s)" in text
    assert "heel strike at 0.7200 s instead of 0.7000 s" in text
