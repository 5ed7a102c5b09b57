"""The pictures: frames with the ROI enlarged, and the Fig. 13 agreement plot."""

import json

import numpy as np
import pytest

from slsim.scoring.figures import agreement_rows, frames_figure, plot_agreement, proportion_interval


def test_clopper_pearson_against_its_closed_forms():
    # k = 0: the upper end solves (1 - p)^n = alpha / 2; k = n mirrors it.
    assert proportion_interval(0, 10) == (0.0, pytest.approx(1 - 0.025 ** (1 / 10)))
    assert proportion_interval(10, 10) == (pytest.approx(0.025 ** (1 / 10)), 1.0)
    lo, hi = proportion_interval(5, 10)  # the textbook interval
    assert (lo, hi) == (pytest.approx(0.187, abs=1e-3), pytest.approx(0.813, abs=1e-3))


def _document():
    def rate(k, n):
        return {"count": k, "of": n, "rate": k / n}

    return {"conditions": {
        "bumper_night_1p2m": {"fitted": True,
                              "obstacle_accuracy": {"slsim": rate(436, 451), "paper": rate(431, 444), "agrees": True},
                              "false_alarm_rate": {"slsim": rate(3, 1093), "paper": rate(19, 1100), "agrees": False},
                              "f1": {"slsim": {"value": 0.98, "interval": [0.97, 0.99]}, "paper": {"value": 0.964},
                                     "agrees": True}},
        "extra_set": {"f1": 0.5}}}  # a set the paper does not report: no row


def test_agreement_rows_carry_both_sides_and_their_intervals(tmp_path):
    rows = agreement_rows(_document())
    assert [(r["condition"], r["figure"]) for r in rows] == [
        ("bumper_night_1p2m", "obstacle_accuracy"), ("bumper_night_1p2m", "false_alarm_rate"),
        ("bumper_night_1p2m", "f1")]
    fa = rows[1]
    assert fa["slsim"] == pytest.approx(3 / 1093) and fa["paper"] == pytest.approx(19 / 1100)
    assert fa["slsim_interval"][0] < 3 / 1093 < fa["slsim_interval"][1]
    assert fa["slsim_interval"][1] < fa["paper_interval"][0]  # the disagreement shows: the intervals part
    assert rows[2]["slsim_interval"] == (0.97, 0.99) and rows[2]["paper_interval"] is None
    assert all(r["exact_label"] is None for r in rows)
    path = plot_agreement(_document(), tmp_path / "agreement.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Scored on the modelled hand labels: the exact label's figure rides along.
    doc = _document()
    night = doc["conditions"]["bumper_night_1p2m"]
    night["exact_label"] = {"obstacle_accuracy": {"slsim": rate_of(440, 451)},
                            "false_alarm_rate": {"slsim": rate_of(2, 1093)}, "f1": {"slsim": {"value": 0.99}}}
    rows = agreement_rows(doc)
    assert [r["exact_label"] for r in rows] == [pytest.approx(440 / 451), pytest.approx(2 / 1093), 0.99]
    assert plot_agreement(doc, tmp_path / "labelled.png").is_file()


def rate_of(k, n):
    return {"count": k, "of": n, "rate": k / n}


def test_a_frame_panel_marks_truth_and_detections(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from slsim.scoring.figures import frame_panel

    frame = np.zeros((120, 160), np.uint8)
    truth = np.array([[40.5, 60.5], [80.5, 60.5], [120.5, 60.5], [300.0, 60.0]])
    detected = np.array([[40.6, 60.4], [80.4, 60.6]])
    panel = {"frame_dn": frame, "truth_uv": truth, "visibility": ["seen", "seen", "hidden", "off_image"],
             "detected_uv": detected, "roi": (30, 55, 130, 66), "title": "test"}
    fig = plt.figure()
    top, zoom = frame_panel(fig, fig.add_gridspec(1, 1)[0], **panel)
    lines = {ln.get_label(): np.column_stack(ln.get_data()) for ln in zoom.get_lines()}
    # Image coordinates: pixel centres at +0.5 are drawn at matplotlib's integer centres.
    np.testing.assert_allclose(lines["truth: seen"], truth[:2] - 0.5)
    np.testing.assert_allclose(lines["truth: hidden"], truth[2:3] - 0.5)
    np.testing.assert_allclose(lines["detected"], detected - 0.5)
    assert "1 beam off the image" in top.get_title()
    legend = [t.get_text() for t in zoom.get_legend().get_texts()]
    assert legend == ["truth: seen (2)", "truth: hidden (1)", "truth: off the image (1)", "detected (2)"]
    # The detection marker leaves the dot under it uncovered: no stroke nears the centre.
    marker = next(ln for ln in zoom.get_lines() if ln.get_label() == "detected").get_marker()
    a, b = marker.vertices[0::2], marker.vertices[1::2]  # the strokes (MOVETO, LINETO pairs)
    t = np.clip(np.einsum("ij,ij->i", -a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
    assert np.hypot(*(a + t[:, None] * (b - a)).T).min() >= 0.3  # nearest point of any stroke to the centre
    assert zoom.get_xlim() == (30 - 6 - 0.5, 130 + 6 + 0.5) and zoom.get_ylim() == (66 + 6 + 0.5, 55 - 6 - 0.5)
    plt.close(fig)
    path = frames_figure([panel, panel], tmp_path / "frames.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
