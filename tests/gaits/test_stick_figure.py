"""Stick figures: the slope-to-world transform puts the stance contact on the drawn ground."""

import numpy as np

from dynamics.walkers import KneedParams, KneedWalker
from problems.common.figures import subplots
from problems.gaits.stick_figure import draw_walker, slope_to_world


def test_stance_contact_lies_on_the_sloped_ground():
    slope = np.radians(4.3)
    model = KneedWalker(KneedParams(slope=slope))
    x = np.array([0.0, 0.2, 0.15, -0.2, -0.3] + [0.0] * 5)
    pts = np.asarray(model.points(x)) + np.array([[1.7], [0.0]])
    contact = slope_to_world(pts, slope)[:, model.point_names.index("stance_contact")]
    assert abs(contact[1] - np.tan(slope) * contact[0]) < 1e-12
    # and "up" in the slope frame is tilted back by the slope in the world frame
    normal = slope_to_world(np.array([[0.0], [1.0]]), slope).ravel()
    assert np.allclose(normal, [-np.sin(slope), np.cos(slope)])
    fig, ax = subplots()
    draw_walker(ax, model, x, origin=1.7, slope=slope)
    # the leg polyline starts at the stance-foot centre, one foot radius along the normal
    start = ax.lines[0].get_xydata()[0]
    assert np.allclose(start, contact + model.foot_radius * normal, atol=1e-12)
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_save_figure_writes_pdf_and_300_dpi_png(tmp_path):
    """The shared figure helper: both files, atomically (no temporaries left), PNG at 300 dpi."""
    from problems.common.figures import save_figure

    fig, ax = subplots(figsize=(2, 1))
    ax.plot([0, 1], [0, 1])
    pdf, png = save_figure(fig, tmp_path / "line.png")
    assert pdf.read_bytes()[:5] == b"%PDF-" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import struct
    width, height = struct.unpack(">II", png.read_bytes()[16:24])
    assert (width, height) == (600, 300)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["line.pdf", "line.png"]
