"""bench.gaits_failures_report.without_sequence / cold_seconds / skip_lines: a traced
point's time split into what a knee sequence (and its cold fallback) costs there, builds
excluded (issue 16 item 3's lever)."""

from bench.gaits_failures_report import cold_seconds, skip_lines, without_sequence


def _row(kind, status, events, wall, cpu=None):
    row = dict(kind=kind, target=[5.0, 0.7, 0.0], complete=True, status=status, wall_s=wall, events=events)
    if cpu is not None:
        row["cpu_s"] = cpu
    return row


EVENTS = [dict(kind="build", sequence="strike-release", wall_s=30.0),
          dict(kind="search", sequence="strike-release", wall_s=34.0),   # its build included
          dict(kind="judge", sequence="strike-release", wall_s=1.0),
          dict(kind="build", sequence="bent-contact", wall_s=10.0),
          dict(kind="search", sequence="bent-contact", wall_s=25.0),                  # its build included
          dict(kind="solve", sequence="bent-contact", path="search_point>_warm_solve", wall_s=6.0),
          dict(kind="solve", sequence="bent-contact", path="search_point>_cold_solve>_cold_solve", wall_s=8.0),
          dict(kind="judge", sequence="bent-contact", wall_s=2.0)]


def test_builds_are_excluded_and_the_sequence_share_is_its_search_and_judge():
    total, saved = without_sequence(_row("as-table", "failed", EVENTS, 63.0), "bent-contact")
    assert total == 63.0 - 40.0
    assert saved == 25.0 + 2.0 - 10.0
    assert without_sequence(_row("as-table", "failed", EVENTS, 63.0), "free") == (23.0, 0.0)
    assert cold_seconds(_row("as-table", "failed", EVENTS, 63.0), "bent-contact") == 8.0


def test_skip_projection_uses_the_failure_share_of_neighbour_starts():
    failed = _row("as-table", "failed", EVENTS, 63.0, cpu=31.5)
    neighbours = [_row("from-neighbour", "solved", [], 10.0), _row("from-neighbour", "failed", EVENTS, 63.0)]
    lines = skip_lines([failed], neighbours)
    # half fail: 270 * (0.5 * 10 + 0.5 * 23) s = 74 min as now, without the cold fallback's 8 s
    # 270 * (0.5 * 10 + 0.5 * 15) s = 56 min, without the sequence 270 * (0.5 * 10 + 0.5 * 6) s = 36 min
    assert "= 74 min of compute" in lines[0] and "= 56 min of compute" in lines[1]
    assert "= 36 min of compute" in lines[2]
    assert "CPU/wall 0.50" in lines[3]
