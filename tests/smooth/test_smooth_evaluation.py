"""The evaluation command, the item-5 judging, and the plots and video of a run.

The smoother itself is not run here (it has its own tests); a stand-in SmoothResult made
from the clean clip checks that plots, video and scoring take what the contract gives."""

from __future__ import annotations

import csv
import hashlib
import json
import sys

import cv2
import numpy as np
import pytest

from problems.mocap.motion import JOINT_NAMES
from problems.smooth import evaluation
from problems.smooth.corpus import build_corpus
from problems.smooth.metrics import output_of_result, sample, score
from problems.smooth.result import SmoothResult
from problems.smooth.tables import TEX_COLUMNS
from problems.smooth.targets import evaluate_targets


def _stand_in(motion, rate=120.0) -> SmoothResult:
    """The clean clip at ``rate`` on the true plane, with a made-up GRF and torques."""
    T = int(round((motion.n_frames - 1) / motion.fps * rate)) + 1
    t = np.arange(T) / rate
    clean = sample(np.asarray(motion.reference_positions), motion.fps, t)
    joints = np.stack([clean[:, motion.names.index(n if n in motion.names else "pelvis")] for n in JOINT_NAMES], 1)
    w = motion.subject.mass_kg * 9.81
    z = np.zeros(T)
    grf = {"left": np.c_[z, z, 0.5 * w * (1 + np.sin(2 * np.pi * t))],
           "right": np.c_[z, z + 0.02 * w, 0.5 * w * (1 - np.sin(2 * np.pi * t))]}
    n, d = motion.reference_ground
    return SmoothResult(fps=rate, t=t, joint_names=JOINT_NAMES, joints=joints, q=np.zeros((T, 35)),
                        q_names=tuple(f"q{i}" for i in range(35)), ground_normal=np.asarray(n), ground_offset=d,
                        gravity_direction=-np.asarray(n), contact={"kn": 1.0}, grf=grf,
                        cop={k: np.zeros((T, 3)) for k in grf}, joint_torques=np.sin(t)[:, None] * np.ones((T, 23)),
                        torque_names=tuple(f"tau{i}" for i in range(23)), root_force=np.zeros((T, 3)),
                        root_torque=np.zeros((T, 3)), energy={"data": 1.0}, status="solved", reason="",
                        iterations=1, mass_kg=motion.subject.mass_kg)


@pytest.fixture(scope="module", autouse=True)
def shared_fits():
    """Each kinematic fit the evaluation asks for is computed once in this module: its runs
    below fit the same tracks of the OpenSim clips (clean, start, a baseline's output) again
    (the evaluation's only cost here). ``fit_motion`` is deterministic in the track (positions,
    confidence, names, rate, up, subject, pelvis-relative flag) and its options, the key."""
    from problems.smooth import metrics

    real, cache = metrics.fit_motion, {}

    def fit(motion, **options):
        arrays = b"".join(np.ascontiguousarray(a).tobytes() for a in (motion.positions, motion.confidence)
                          if a is not None)
        key = (hashlib.sha256(arrays).hexdigest(), motion.confidence is None, tuple(motion.names), motion.fps,
               tuple(np.asarray(motion.up, float)), repr(motion.subject), motion.root_relative,
               repr(sorted(options.items())))
        if key not in cache:
            cache[key] = real(motion, **options)
        return cache[key]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(metrics, "fit_motion", fit)
        yield cache


@pytest.fixture(scope="module")
def opensim_clips():
    return build_corpus(0, clips=["opensim_gait2354_walk"])


def test_a_perfect_result_scores_zero_error_on_its_frames(opensim_clips):
    clip = opensim_clips[0]
    s = score(output_of_result(_stand_in(clip.motion)), clip.motion, clip.root_relative)
    assert s["mpjpe_mm"] == pytest.approx(0.0, abs=1e-9) and s["accel_mm"] == pytest.approx(0.0, abs=1e-9)
    assert s["ground_angle_deg"] == 0.0 and s["ground_offset_mm"] == pytest.approx(0.0, abs=1e-9)
    assert s["gravity_angle_deg"] == 0.0 and s["plane"] == "estimated"
    assert -1.0 <= s["grf_corr_left"] <= 1.0 and s["grf_peak_err_left_pct"] >= 0


@pytest.mark.slow
def test_baselines_only_run_writes_every_output_and_resumes(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["--out", str(out), "--methods", "butterworth,moving_average", "--clips", "opensim_gait2354_walk"]
    assert evaluation.main(args) == 0
    table = list(csv.DictReader((out / "metrics.csv").open()))
    rows = [r for r in table if r["status"] != "not run"]
    missing = {(r["clip"], r["method"]) for r in table if r["status"] == "not run"}
    assert missing == {(c.name, m) for c in build_corpus(0) for m in evaluation.METHODS
                       if not (c.clean_name == "opensim_gait2354_walk" and m in ("butterworth", "moving_average"))}
    assert all(r["mpjpe_mm"] == "" for r in table if r["status"] == "not run")
    assert [(r["clip"], r["method"]) for r in rows] == [
        (f"opensim_gait2354_walk-{v}", m) for v in ("global", "relative")
        for m in ("input", "clean", "start", "butterworth", "moving_average")]
    assert float(rows[1]["mpjpe_mm"]) == 0.0 and 30 < float(rows[3]["mpjpe_mm"]) < 100
    # the smoother's start (3 Hz kinematic fit of the input), scored with its own sole points
    assert 20 < float(rows[2]["mpjpe_mm"]) < 100 and float(rows[2]["float_sole_mm"]) >= 0.0
    # the clean clip's sole points (kinematic fit) are on the floor in stance; its markers are not
    assert float(rows[1]["float_sole_mm"]) < 5.0 < 30.0 < float(rows[1]["float_mm"])
    # a baseline's sole points (kinematic fit of its output) on the world-frame clip only, on the true plane
    assert rows[3]["plane"] == "reference" and float(rows[3]["skate_sole_mm"]) > 0.0
    assert float(rows[3]["penetration_sole_mm"]) >= 0.0 and float(rows[3]["float_sole_mm"]) >= 0.0
    assert rows[8]["method"] == "butterworth" and rows[8]["plane"] == "none" and rows[8]["skate_sole_mm"] == ""
    tex = (out / "metrics.tex").read_text()
    assert tex.count(r"\begin{tabular}") == 1 and tex.count(r"\end{tabular}") == 1
    body = [ln for ln in tex.splitlines() if ln.endswith(r"\\")]
    assert len(body) == 1 + len(table)
    assert all(ln.count("&") == (2 if "not run" in ln else 1 + len(TEX_COLUMNS)) for ln in body)
    for line in body[1:]:                                   # clip and method names: underscores escaped
        assert "_" not in " ".join(line.split("&")[:2]).replace(r"\_", "")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["targets"].startswith("not evaluated")
    assert summary["clips_done"] == ["opensim_gait2354_walk-global", "opensim_gait2354_walk-relative"]
    assert len(summary["clips_missing"]) == 6 and not summary["complete"]
    assert (out / "mpjpe_by_clip.pdf").exists() and (out / "accel_by_clip.png").exists()
    assert "butterworth" in capsys.readouterr().out
    # a second run skips both clips; one more method is computed alone, the rest kept
    before = (out / "metrics.csv").read_text()
    assert evaluation.main(args + ["--no-plots"]) == 0
    assert capsys.readouterr().err.count("skipped") == 2
    assert (out / "metrics.csv").read_text() == before
    assert evaluation.main(args[:3] + ["gcv_spline"] + args[4:] + ["--variants", "global", "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "gcv_spline" in err and "opensim_gait2354_walk-relative" not in err
    rows2 = [r for r in csv.DictReader((out / "metrics.csv").open()) if r["status"] != "not run"]
    assert len(rows2) == len(rows) + 1 and rows2[:5] == rows[:5]
    (out / "mpjpe_by_clip.png").unlink()
    assert evaluation.main(["--out", str(out), "--replot"]) == 0          # figures again from the clip files
    assert (out / "mpjpe_by_clip.png").exists()


def test_tables_are_rebuilt_from_every_clip_file(tmp_path):
    corpus = build_corpus(0, clips=["opensim_gait2354_walk", "deepmimic_jump"])
    base = {"status": "solved", "mpjpe_mm": 50.0, "accel_mm": float("nan")}
    for clip, mpjpe in ((corpus[3], 40.0), (corpus[0], 45.0)):            # written out of order
        rows = [{"clip": clip.name, "method": m, **base} for m in ("butterworth", "input")]
        rows.append({"clip": clip.name, "method": "smoother", **base, "mpjpe_mm": mpjpe})
        evaluation.write_record(evaluation.clip_path(tmp_path, clip.name),
                                {"clip": clip.name, "seed": 0, "rows": rows, "code": "abc123", "stages": []})
    evaluation.write_record(evaluation.clip_path(tmp_path, corpus[1].name),          # another seed: not ours
                            {"clip": corpus[1].name, "seed": 7, "rows": [], "code": "x"})
    summary = evaluation.write_tables(tmp_path, corpus, 0, ["smoother", "butterworth"], "cmd")
    assert summary["clips_done"] == [corpus[0].name, corpus[3].name]
    assert summary["smoother_code"] == {corpus[0].name: "abc123", corpus[3].name: "abc123"}
    table = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    rows = [r for r in table if r["status"] != "not run"]
    assert [(r["clip"], r["method"]) for r in rows] == [(c.name, m) for c in (corpus[0], corpus[3])
                                                        for m in ("input", "smoother", "butterworth")]
    assert [(r["clip"], r["method"]) for r in table if r["status"] == "not run"] == [
        (c.name, m) for c in corpus for m in evaluation.METHODS
        if c.name not in (corpus[0].name, corpus[3].name) or m in ("moving_average", "gcv_spline")]
    assert rows[1]["accel_mm"] == "" and float(rows[1]["mpjpe_mm"]) == 45.0
    assert summary["smoother_missing"] == [corpus[1].name, corpus[2].name]
    targets = {t["id"]: t for t in summary["targets"]["targets"]}
    gain = targets["mpjpe_gain_15pct"]
    assert gain["value"] == pytest.approx(100 * (1 - (45 / 50 + 40 / 50) / 2))
    assert not gain["pass"] and "not computed on" in gain["value_text"]      # 15 %, but 2 of 4 clips
    assert not targets["mpjpe_below_every_baseline"]["pass"]
    assert targets["mpjpe_below_every_baseline"]["value"] == pytest.approx(5.0)
    assert summary["targets"]["not_run"] == [corpus[1].name, corpus[2].name]
    md = (tmp_path / "metrics.md").read_text()
    assert md.count("| opensim_gait2354_walk-global |") == 3 + 2 and "of 12 pass" in md     # + 2 not run


def test_missing_smoother_is_an_explicit_error_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "problems.smooth.smoother", None)    # import raises ImportError
    assert evaluation.main(["--out", str(tmp_path / "r"), "--clips", "opensim_gait2354_walk"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "smoother is not available" in err[0]
    assert not (tmp_path / "r").exists()


def test_bad_arguments_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        evaluation.main(["--out", str(tmp_path), "--methods", "kalman"])
    assert e.value.code == 2 and capsys.readouterr().err.startswith("error:")


def _rows(smoother: dict, base: dict) -> list[dict]:
    common = {"status": "solved", "grf_corr_left": 0.9, "grf_corr_right": 0.85, "grf_peak_err_left_pct": 5.0,
              "grf_peak_err_right_pct": 10.0}
    out = []
    for clip in ("a", "b"):
        out.append({"clip": clip, "method": "smoother", **common, **smoother})
        out.append({"clip": clip, "method": "butterworth", **base})
        out.append({"clip": clip, "method": "moving_average", **base, "mpjpe_mm": base["mpjpe_mm"] + 1})
    return out


def test_targets_pass_and_fail_on_the_stated_thresholds():
    good = {"mpjpe_mm": 40.0, "accel_mm": 4.0, "skate_sole_mm": 2.9, "penetration_sole_mm": 1.0,
            "float_sole_mm": 3.0, "skate_mm": 9.0, "penetration_mm": 9.0, "float_mm": 40.0,
            "ground_angle_deg": 0.5, "ground_offset_mm": 19.0, "gravity_angle_deg": 0.9, "root_force_pct": 4.0}
    base = {"mpjpe_mm": 50.0, "accel_mm": 8.0}
    result = evaluate_targets(_rows(good, base), ["butterworth", "moving_average"])
    by_id = {t["id"]: t for t in result["targets"]}
    assert all(t["pass"] for t in result["targets"]), [t["id"] for t in result["targets"] if not t["pass"]]
    assert by_id["mpjpe_gain_15pct"]["value"] == pytest.approx(20.0)
    assert by_id["accel_half_butterworth"]["value"] == pytest.approx(0.5)
    bad = dict(good, mpjpe_mm=45.0, skate_sole_mm=3.5, root_force_pct=float("nan"))
    by_id = {t["id"]: t for t in evaluate_targets(_rows(bad, base), ["butterworth", "moving_average"])["targets"]}
    assert by_id["mpjpe_below_every_baseline"]["pass"] and not by_id["mpjpe_gain_15pct"]["pass"]
    assert not by_id["skate_3mm"]["pass"] and by_id["skate_3mm"]["value"] == 3.5
    assert not by_id["root_force_5pct"]["pass"] and by_id["root_force_5pct"]["value"] is None
    assert by_id["float_3mm"]["markers"] == {"a": 40.0, "b": 40.0}         # markers: information only


def test_video_of_a_run(tmp_path, opensim_clips):
    for clip in opensim_clips:
        path = tmp_path / f"{clip.name}.mp4"
        evaluation_result = _stand_in(clip.motion)
        from problems.smooth.video import write_video
        write_video(evaluation_result, clip.motion, path)
        video = cv2.VideoCapture(str(path))
        assert video.get(cv2.CAP_PROP_FPS) == pytest.approx(60.0)
        assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == (len(evaluation_result.t) + 1) // 2
        ok, frame = video.read()
        assert ok and frame.shape == (540, 1280, 3) and frame.min() < 200     # something is drawn
        video.release()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{c.name}.mp4" for c in opensim_clips)


@pytest.mark.slow
def test_plots_of_a_run(tmp_path, opensim_clips):
    from problems.smooth.plots import write_plots
    clip = opensim_clips[0]
    paths = write_plots(_stand_in(clip.motion), clip.motion, tmp_path / "p")
    names = sorted(p.name for p in paths)
    assert names == sorted(f"{n}.{e}" for n in ("joint_tracks", "foot_contact", "ground_projection",
                                                 "joint_torques", "grf") for e in ("pdf", "png"))
    assert all(p.stat().st_size > 1000 for p in paths)


@pytest.mark.slow
def test_smoother_path_scores_judges_and_records_a_crash(tmp_path, monkeypatch):
    calls = []

    def fake_smoother(motion):
        calls.append(motion.root_relative)
        if motion.root_relative:
            raise RuntimeError("stand-in failure\nsecond line")
        return _stand_in(motion)

    monkeypatch.setattr(evaluation, "load_smoother", lambda rate=None, threads=None: fake_smoother)
    out = tmp_path / "r"
    assert evaluation.main(["--out", str(out), "--methods", "smoother,moving_average",
                            "--clips", "opensim_gait2354_walk", "--no-plots", "--video", ""]) == 0
    assert calls == [False, True]
    # the smoother's per-frame arrays of the clip it smoothed, for accel_where / grf_check --load
    assert sorted(p.name for p in (out / "arrays").iterdir()) == [
        "opensim_gait2354_walk-global-accel_where.npz", "opensim_gait2354_walk-global-grf_check.npz"]
    with np.load(out / "arrays" / "opensim_gait2354_walk-global-accel_where.npz") as f:
        assert float(np.nanmax(np.abs(f["result"] - f["clean"]))) < 1e-9          # the stand-in is the clean clip
    rows = {(r["clip"], r["method"]): r for r in csv.DictReader((out / "metrics.csv").open())}
    good = rows[("opensim_gait2354_walk-global", "smoother")]
    assert good["status"] == "solved" and float(good["mpjpe_mm"]) == 0.0
    bad = rows[("opensim_gait2354_walk-relative", "smoother")]
    assert bad["status"] == "crashed: RuntimeError: stand-in failure" and bad["mpjpe_mm"] == ""
    targets = {t["id"]: t for t in json.loads((out / "summary.json").read_text())["targets"]["targets"]}
    assert not targets["mpjpe_below_every_baseline"]["pass"]            # the crashed clip has no number
    assert targets["mpjpe_below_every_baseline"]["per_clip"]["opensim_gait2354_walk-global"] > 0


def test_a_clip_made_at_another_rate_gets_its_smoother_row_again(tmp_path, monkeypatch, capsys):
    from problems.smooth.smoother import SmoothOptions

    assert evaluation.DEFAULT_RATE_HZ == SmoothOptions().rate_hz
    rates = []

    def load(rate=None, threads=None):
        rates.append(rate)
        return lambda motion: _stand_in(motion, rate or 120.0)

    monkeypatch.setattr(evaluation, "load_smoother", load)
    monkeypatch.setattr(evaluation, "reference_rows", lambda clip: [])        # no clean-clip fit here
    out = tmp_path / "r"
    args = ["--out", str(out), "--methods", "smoother", "--clips", "opensim_gait2354_walk", "--variants", "global",
            "--no-plots", "--video", ""]
    assert evaluation.main(args + ["--rate", "60"]) == 0
    record = evaluation.read_record(evaluation.clip_path(out, "opensim_gait2354_walk-global"))
    assert record["rate_hz"] == 60.0 and [r["method"] for r in record["rows"]] == ["smoother"]
    capsys.readouterr()
    assert evaluation.main(args + ["--rate", "60"]) == 0                    # same rate: the smoother row is kept
    assert "smoother" not in capsys.readouterr().err.split("elapsed")[1].split("\n")[0].replace("skipped", "")
    assert evaluation.main(args) == 0                                        # default rate: recomputed
    record = evaluation.read_record(evaluation.clip_path(out, "opensim_gait2354_walk-global"))
    assert record["rate_hz"] == 120.0 and rates == [60.0, 60.0, None]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["smoother_rate_hz"] == {"opensim_gait2354_walk-global": 120.0}
    with pytest.raises(SystemExit):
        evaluation.main(args + ["--rate", "-1"])


def test_a_short_corpus_smoke_run_is_kept_apart_from_the_2_s_one(tmp_path, monkeypatch, capsys):
    """--seconds builds the corpus from the first seconds of each clip (a smoke test of a
    run's scripts); its clip files say so and a run of another length does not count them;
    a clip that cannot be cut (force plates), --seconds <= 0 and --threads < 1 are bad input."""
    monkeypatch.setattr(evaluation, "load_smoother", lambda rate=None, threads=None: lambda m: _stand_in(m, rate))
    out = tmp_path / "short"
    args = ["--out", str(out), "--clips", "deepmimic_jump", "--variants", "global", "--no-plots", "--video", "",
            "--rate", "30", "--methods", "smoother"]
    assert evaluation.main(args + ["--seconds", "0.2"]) == 0
    record = json.loads((out / "clips" / "deepmimic_jump-global.json").read_text())
    assert record["seconds"] == 0.2 and [r["method"] for r in record["rows"]] == ["input", "clean", "start", "smoother"]
    assert record["rows"][0]["coverage"] > 0 and record["rate_hz"] == 30.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["clip_seconds"] == 0.2 and summary["clips_done"] == ["deepmimic_jump-global"]
    assert evaluation.collect(out, build_corpus(0, clips=["deepmimic_jump"]), 0)[1] == {}   # not the 2-s corpus
    capsys.readouterr()
    for bad in (["--seconds", "0.2", "--clips", "opensim_gait2354_walk"], ["--seconds", "0"], ["--threads", "0"]):
        with pytest.raises(SystemExit) as exit_info:
            evaluation.main(args[:2] + ["--no-plots"] + bad)
        assert exit_info.value.code == 2
        assert capsys.readouterr().err.strip().count("\n") <= 1
