"""bench.gaits_graze's counts of optima grazing the ground at the legs' passing (stand-in rows)."""

from bench.gaits_graze import counts, markdown


def _row(height, lead, slope=4.3):
    return dict(point=[5.0, 0.5, slope], knee_sequence="strike-release", height_m=height, lead_m=lead, step_fraction=0.6)


def test_counts_and_report():
    rows = [_row(-1e-10, 1e-7), _row(-1e-10, -3e-8), _row(-1e-10, 5e-3, 0.0), _row(2e-3, 1e-9, 0.0)]
    c = counts(rows)
    assert c == {"rows": 4, "on_ground": 3, "within_1e-06": 2, "within_1e-06_ahead": 1, "within_0.0001": 2,
                 "within_0.0001_ahead": 1, "within_0.01": 3, "within_0.01_ahead": 2}
    text = markdown(rows, "T")
    assert "| all | 4 | 3 | 2 | 1 | 2 | 1 | 3 | 2 |" in text and "| +4.3 deg | 2 | 2 | 2 | 1 | 2 | 1 | 2 | 1 |" in text
    assert "|lead| median 6.5e-08 m (max 1e-07)" in text
