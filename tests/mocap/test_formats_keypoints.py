"""OpenPose and COCO keypoint JSON -> keypoint file: the name mapping, person choice,
missing points and the CLI (needs --fps; --image-size unless COCO gives it)."""

import json

import numpy as np
import pytest

from problems.convert import main
from problems.mocap.formats.coco import COCO_17
from problems.mocap.formats.openpose import BODY_25
from problems.mocap.keypoints import read_keypoints


def _person(n, offset, score):
    k = np.zeros((n, 3))
    k[:, 0] = np.arange(n) * 10 + offset
    k[:, 1] = np.arange(n) * 5 + 100
    k[:, 2] = score
    return k


def test_openpose_body25_directory(tmp_path, capsys):
    frames = tmp_path / "json"
    frames.mkdir()
    for t in range(3):
        people = [_person(25, t, 0.9), _person(25, 500, 0.3)]  # the stronger person is taken
        people[0][21] = 0  # frame t: left heel not found
        if t == 2:
            people = []
        (frames / f"clip_{t:012d}_keypoints.json").write_text(json.dumps(
            {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": p.ravel().tolist()} for p in people]}))
    out = tmp_path / "kp.h5"
    assert main([str(frames), str(out), "--fps", "30", "--image-size", "640", "480"]) == 0
    kp = read_keypoints(out)
    assert kp.fps == 30 and tuple(kp.image_size) == (640, 480) and kp.positions.shape[0] == 3
    assert set(kp.names) == set(BODY_25.values()) - {"l_heel"}  # never seen: not written
    for index, name in BODY_25.items():
        if name in kp.names:
            j = kp.names.index(name)
            np.testing.assert_allclose(kp.positions[0, j], [index * 10, index * 5 + 100])
            np.testing.assert_allclose(kp.positions[1, j], [index * 10 + 1, index * 5 + 100])
            assert kp.confidence[0, j] == pytest.approx(0.9)
    assert np.isnan(kp.positions[2]).all()  # nobody in the last frame


def test_coco_dataset_layout(tmp_path):
    images = [{"id": 7, "file_name": "b.jpg", "width": 320, "height": 240},
              {"id": 3, "file_name": "a.jpg", "width": 320, "height": 240}]
    k = _person(17, 0, 2)
    k[13, 2] = 0  # left knee not labelled
    k2 = k + [1, 0, 0]
    k2[13, 2] = 1  # labelled, occluded: still a keypoint
    annotations = [{"image_id": 3, "keypoints": k.ravel().tolist()}, {"image_id": 7, "keypoints": k2.ravel().tolist()}]
    src = tmp_path / "coco.json"
    src.write_text(json.dumps({"images": images, "annotations": annotations}))
    out = tmp_path / "kp.h5"
    assert main([str(src), str(out), "--fps", "25"]) == 0
    kp = read_keypoints(out)
    assert tuple(kp.image_size) == (320, 240)
    assert set(kp.names) == set(COCO_17.values()) | {"pelvis"}
    first = kp.positions[0]  # a.jpg (image 3) comes first, by file name
    for index, name in COCO_17.items():
        if index != 13:
            np.testing.assert_allclose(first[kp.names.index(name)], [index * 10, index * 5 + 100])
    assert np.isnan(first[kp.names.index("l_knee")]).all()
    np.testing.assert_allclose(first[kp.names.index("pelvis")], [115, 157.5])  # midpoint of hips 11, 12
    np.testing.assert_allclose(kp.positions[1, kp.names.index("l_hip")], [111, 155])
    assert kp.confidence[1, kp.names.index("l_knee")] == 1.0


def test_json_needs_fps_and_image_size(tmp_path, capsys):
    src = tmp_path / "frame_keypoints.json"
    src.write_text(json.dumps({"people": [{"pose_keypoints_2d": _person(25, 0, 1).ravel().tolist()}]}))
    for argv, word in (([], "--fps"), (["--fps", "30"], "--image-size")):
        with pytest.raises(SystemExit) as exc:
            main([str(src), str(tmp_path / "kp.h5"), *argv])
        assert exc.value.code == 2 and word in capsys.readouterr().err
    assert not (tmp_path / "kp.h5").exists()


def test_coco_results_layout_takes_the_best_scored_person(tmp_path):
    weak, strong = _person(17, 300, 0.4), _person(17, 0, 0.8)
    strong[16, 2] = 0  # right ankle not found
    results = [{"image_id": 1, "category_id": 1, "keypoints": weak.ravel().tolist(), "score": 0.3},
               {"image_id": 1, "category_id": 1, "keypoints": strong.ravel().tolist(), "score": 0.9},
               {"image_id": 2, "category_id": 1, "keypoints": weak.ravel().tolist(), "score": 0.5}]
    src = tmp_path / "results.json"
    src.write_text(json.dumps(results))
    out = tmp_path / "kp.h5"
    assert main([str(src), str(out), "--fps", "10", "--image-size", "640", "480"]) == 0
    kp = read_keypoints(out)
    j = kp.names.index("r_knee")
    np.testing.assert_allclose(kp.positions[:, j], [[140, 170], [440, 170]])  # image 1: the 0.9 person
    np.testing.assert_allclose(kp.confidence[:, j], [0.8, 0.4])
    assert np.isnan(kp.positions[0, kp.names.index("r_ankle")]).all()
