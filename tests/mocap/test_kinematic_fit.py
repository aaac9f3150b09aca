"""Kinematic fitting (problems.kinematic_fit): synthetic round trips with known poses and
lengths (clean, missing data, outliers), length estimation, and the shared real data files.

The synthetic motion is a smooth random pose sequence of a body with non-default lengths;
its landmarks come from ``Body3D.landmarks``, so the body can reproduce them exactly and
every error below is the fitting method's own.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dynamics.body3d import Body3D, BodyParams
from problems.mocap.initial_guess import initial_guess
from problems.mocap.kinematic_fit import PoseFit, fit_motion
from problems.mocap.lengths import ANKLE_HEIGHT_PER_FOOT, body_for, estimate_lengths
from problems.mocap.outliers import inconsistent_points, rigid_links
from problems.mocap.motion import JOINT_NAMES, Motion, Subject
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).resolve().parents[1] / "data"  # copies of the shared motion files (see its README)

FPS, T = 30.0, 45
SUBJECT = Subject(mass_kg=68.0, height_m=1.74, sex="female")
TRUE_LENGTHS = {
    "thigh": 0.431, "shank": 0.402, "upper_arm": 0.297, "forearm": 0.263, "hip_width": 0.176,
    "shoulder_width": 0.352, "shoulder_drop": 0.052, "ankle_height": 0.071, "foot": 0.251,
    "lower_trunk": 0.121, "mid_trunk": 0.189, "upper_trunk": 0.207, "head_neck": 0.238,
}  # fmt: skip


def _quaternions(rotvec: np.ndarray) -> np.ndarray:
    xyzw = Rotation.from_rotvec(rotvec).as_quat()
    return np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)


def smooth_random_poses(body: Body3D, rng: np.random.Generator, n: int = T) -> np.ndarray:
    """(n, 35) poses: every joint a sum of random sinusoids (0.3-2 Hz) about a random
    offset; walking-like root translation (1.1 m/s forward, bobbing, swaying) and a
    turning, rocking root rotation. Elbow and knee flexion stay within 17-80 degrees."""
    t = np.arange(n) / FPS
    c = body.coordinates

    def wave(amplitude, size):
        out = np.zeros((n, size))
        for _ in range(3):
            f = rng.uniform(0.3, 2.0, size)
            phase = rng.uniform(0, 2 * np.pi, size)
            out += amplitude / 3 * np.sin(2 * np.pi * f * t[:, None] + phase)
        return out

    q = np.tile(body.reference_q(), (n, 1))
    q[:, 0] = 0.3 + 1.1 * t
    q[:, 1] = -0.2 + 0.03 * np.sin(2 * np.pi * 0.9 * t)
    q[:, 2] = 0.92 + 0.02 * np.sin(2 * np.pi * 1.8 * t)
    yaw = 0.4 + 0.5 * t
    root = np.stack([0.05 * np.sin(2 * np.pi * 0.9 * t), 0.08 * np.sin(2 * np.pi * 1.8 * t), yaw], axis=1)
    q[:, 3:7] = _quaternions(np.array([(Rotation.from_euler("z", y) * Rotation.from_rotvec([r, p, 0])).as_rotvec()
                                       for r, p, y in root]))  # fmt: skip
    for joint, amp in (("lumbar", 0.25), ("l_shoulder", 0.5), ("r_shoulder", 0.5), ("l_hip", 0.4), ("r_hip", 0.4)):
        offset = rng.normal(0, 0.2, 3)
        q[:, c.q_index(joint)] = _quaternions(offset + wave(amp, 3))
    for joint, centre, amp in (("l_elbow", 0.85, 0.55), ("r_elbow", 0.85, 0.55), ("l_knee", 0.75, 0.45),
                               ("r_knee", 0.75, 0.45), ("l_ankle_flex", 0.0, 0.3), ("r_ankle_flex", 0.0, 0.3),
                               ("l_ankle_pron", 0.0, 0.2), ("r_ankle_pron", 0.0, 0.2)):  # fmt: skip
        q[:, c.q_index(joint)] = centre + np.clip(wave(amp, 1), -amp, amp)
    return q


def landmarks_of(body: Body3D, q: np.ndarray) -> np.ndarray:
    """(T, 22, 3) landmarks in ``body.landmark_names`` (= JOINT_NAMES) order."""
    P = np.asarray(body.landmarks.map(len(q))(q.T))
    return P.reshape(3, -1, len(q), order="F").transpose(2, 1, 0)


def motion_of(positions: np.ndarray) -> Motion:
    return Motion(FPS, (0.0, 0.0, 1.0), "synthetic", JOINT_NAMES, positions, subject=SUBJECT)


@pytest.fixture(scope="module")
def synthetic():
    body = Body3D(BodyParams(SUBJECT.height_m, SUBJECT.mass_kg, SUBJECT.sex, lengths=TRUE_LENGTHS))
    assert body.landmark_names == JOINT_NAMES
    q = smooth_random_poses(body, np.random.default_rng(7))
    return body, q, landmarks_of(body, q)


def rotation_errors_deg(body: Body3D, q_fit: np.ndarray, q_true: np.ndarray) -> dict[str, float]:
    """Largest error over frames per joint: the angle of the relative rotation for the root
    and ball joints, the angle difference for hinges (degrees)."""
    c = body.coordinates
    errors = {}
    for joint in ("root",) + c.ball_joints:
        sl = c.q_index(joint)
        dots = np.abs(np.sum(q_fit[:, sl] * q_true[:, sl], axis=1))
        errors[joint] = float(np.degrees(np.max(2 * np.arccos(np.clip(dots, 0, 1)))))
    for joint in c.hinges:
        sl = c.q_index(joint)
        errors[joint] = float(np.degrees(np.max(np.abs(q_fit[:, sl] - q_true[:, sl]))))
    return errors


def check_quaternions(fit: PoseFit) -> None:
    assert np.all(np.isfinite(fit.q))
    for o in fit.body.quaternion_offsets:
        block = fit.q[:, o : o + 4]
        np.testing.assert_allclose(np.linalg.norm(block, axis=1), 1.0, atol=1e-12)
        assert np.all(np.sum(block[1:] * block[:-1], axis=1) >= 0), "not hemisphere-continuous"


def test_synthetic_round_trip(synthetic):
    body, q_true, P = synthetic
    fit = fit_motion(motion_of(P), TRUE_LENGTHS)
    check_quaternions(fit)
    assert fit.q.shape == (T, body.n_q) and fit.observed.all()
    np.testing.assert_allclose(fit.t, np.arange(T) / FPS)
    print(f"\nsynthetic round trip: landmark RMS {1e3 * fit.rms:.4f} mm, "
          f"worst joint {1e3 * max(fit.joint_rms.values()):.4f} mm")
    assert fit.rms < 1e-3
    assert set(fit.joint_rms) == set(JOINT_NAMES) and max(fit.joint_rms.values()) < 1e-3
    assert np.max(np.abs(fit.q[:, 0:3] - q_true[:, 0:3])) < 1e-3
    # Every rotation is observable here, so all are compared. That needs care: a segment
    # with only two landmarks does not show its twist about its long axis. The thigh's and
    # upper arm's twist are fixed by the plane of the bent knee / elbow (flexion >= 17 degrees
    # here); with a straight elbow the upper-arm twist would be unobservable (no hand
    # landmark), while a straight leg's twist is still fixed by the heel-toe direction. The
    # pelvis is fixed by the hip line and the lumbar point, the thorax by the shoulder line
    # and lumbar-neck-head, the foot (2 DOF) by heel, ball and toe below the ankle.
    errors = rotation_errors_deg(body, fit.q, q_true)
    print("max rotation error (deg): " + ", ".join(f"{k} {v:.4f}" for k, v in errors.items()))
    assert max(errors.values()) < 1.0


@pytest.mark.slow
def test_missing_points_and_frames(synthetic):
    body, q_true, P = synthetic
    rng = np.random.default_rng(11)
    dropped = rng.random(P.shape[:2]) < 0.2
    dropped[[9, 30]] = True  # two whole frames
    observed = np.where(dropped[:, :, None], np.nan, P)
    fit = fit_motion(motion_of(observed), TRUE_LENGTHS)
    check_quaternions(fit)
    assert not fit.observed[9] and not fit.observed[30] and fit.observed.sum() == T - 2
    error = np.linalg.norm(fit.landmarks() - P, axis=2)
    rms_dropped = np.sqrt(np.mean(error[dropped] ** 2))
    print(f"\nmissing data: RMS at the {dropped.sum()} dropped points {1e3 * rms_dropped:.3f} mm, "
          f"max {1e3 * error[dropped].max():.3f} mm; at the whole frames max {1e3 * error[[9, 30]].max():.3f} mm; "
          f"observed points RMS {1e3 * fit.rms:.4f} mm")
    assert rms_dropped < 0.01
    assert error[dropped].max() < 0.01
    assert fit.rms < 1e-3


@pytest.mark.slow
def test_outliers(synthetic):
    body, q_true, P = synthetic
    rng = np.random.default_rng(5)
    corrupt = rng.random(P.shape[:2]) < 0.02
    direction = rng.normal(size=P.shape)
    direction /= np.linalg.norm(direction, axis=2, keepdims=True)
    noisy = np.where(corrupt[:, :, None], P + 0.3 * direction, P)
    motion = motion_of(noisy)
    # the median-based lengths ignore the outliers
    lengths = estimate_lengths(motion)
    for key in ("thigh", "shank", "upper_arm", "forearm", "foot"):
        assert abs(lengths[key] - TRUE_LENGTHS[key]) < 1e-3, key

    def clean_error(fit):
        error = np.linalg.norm(fit.landmarks() - P, axis=2)
        return float(np.sqrt(np.mean(error[~corrupt] ** 2)))

    fit = fit_motion(motion, TRUE_LENGTHS)  # gate + Student-t loss
    check_quaternions(fit)
    loss_only = fit_motion(motion, TRUE_LENGTHS, gate=None)
    least_squares = fit_motion(motion, TRUE_LENGTHS, gate=None, robust_scale=np.inf)
    caught, false = (fit.rejected & corrupt).sum(), (fit.rejected & ~corrupt).sum()
    print(f"\noutliers ({corrupt.sum()} points by 0.3 m; the gate caught {caught}, {false} false alarms): "
          f"RMS vs truth at the clean points: gate + robust loss {1e3 * clean_error(fit):.2f} mm, robust loss "
          f"alone {1e3 * clean_error(loss_only):.2f} mm, least squares {1e3 * clean_error(least_squares):.2f} mm")
    assert caught >= 0.9 * corrupt.sum() and false <= 1
    assert clean_error(fit) < 0.002
    assert clean_error(loss_only) < 0.01
    assert clean_error(least_squares) > 3 * clean_error(loss_only)
    gated = rotation_errors_deg(body, fit.q, q_true)
    alone = rotation_errors_deg(body, loss_only.q, q_true)
    print("max rotation error (deg), gate + loss / loss alone: "
          + ", ".join(f"{k} {gated[k]:.2f}/{alone[k]:.1f}" for k in gated))
    assert max(gated.values()) < 1.0
    # The loss alone bounds an outlier's pull but does not remove it (a 0.3 m residual pulls
    # like a 1.2 cm one at the default scale), and nothing resists where only one joint
    # moves the point: a wrist outlier bends the arm towards it (50-70 degrees here; the
    # default smoothing is too weak to overrule one frame), a pelvis outlier tilts the root.
    assert max(alone.values()) > 10 * max(gated.values())


def test_gate_blames_the_displaced_point(synthetic):
    body, q_true, P = synthetic
    e, s, w = (JOINT_NAMES.index(n) for n in ("l_elbow", "l_shoulder", "l_wrist"))
    moved = P.copy()
    # the elbow swung 40 degrees about the shoulder keeps shoulder-elbow and breaks only
    # elbow-wrist; the wrist is fine, and the elbow's jump against its neighbours says so
    t = 20
    arm = P[t, e] - P[t, s]
    axis = np.cross(arm, P[t, w] - P[t, e])
    R = Rotation.from_rotvec(np.radians(-40) * axis / np.linalg.norm(axis)).as_matrix()
    moved[t, e] = P[t, s] + R @ arm
    assert np.linalg.norm(moved[t, e] - moved[t, s]) == pytest.approx(np.linalg.norm(arm))
    assert abs(np.linalg.norm(moved[t, w] - moved[t, e]) - np.linalg.norm(P[t, w] - P[t, e])) > 0.08
    moved[31, JOINT_NAMES.index("r_ankle")] += [0.0, 0.0, 0.2]  # breaks 4 links: decisive
    # a wrist moved 0.25 m on the sphere around its elbow breaks no link; it jumps
    r_elbow, r_wrist = JOINT_NAMES.index("r_elbow"), JOINT_NAMES.index("r_wrist")
    fore = P[10, r_wrist] - P[10, r_elbow]
    axis = np.cross(fore, [0.0, 0.0, 1.0])
    angle = 2 * np.arcsin(0.25 / (2 * np.linalg.norm(fore)))
    moved[10, r_wrist] = P[10, r_elbow] + Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).apply(fore)
    rejected = inconsistent_points(motion_of(moved), rigid_links(body))
    assert np.argwhere(rejected).tolist() == [[10, r_wrist], [t, e], [31, JOINT_NAMES.index("r_ankle")]]
    assert not inconsistent_points(motion_of(P), rigid_links(body)).any()
    assert ("l_hip", "r_hip") in rigid_links(body) and ("neck", "l_shoulder") in rigid_links(body)


def test_estimate_lengths_recovers_the_synthetic_body(synthetic):
    body, q_true, P = synthetic
    lengths = estimate_lengths(motion_of(P))
    for key in ("thigh", "shank", "upper_arm", "forearm", "hip_width", "shoulder_width", "shoulder_drop",
                "foot", "ankle_height", "lower_trunk", "head_neck"):  # fmt: skip
        assert lengths[key] == pytest.approx(TRUE_LENGTHS[key], abs=1e-3), key
    # the landmarks see only the lumbar-neck sum; it is split in de Leva's proportion
    assert lengths["mid_trunk"] + lengths["upper_trunk"] == pytest.approx(
        TRUE_LENGTHS["mid_trunk"] + TRUE_LENGTHS["upper_trunk"], abs=1e-3)
    assert "hand" not in lengths and "foot_width" not in lengths
    # body_for builds the subject's body with these lengths
    rebuilt = body_for(motion_of(P))
    assert rebuilt.params.mass_kg == SUBJECT.mass_kg and rebuilt.params.sex == "female"
    assert dict(rebuilt.params.lengths) == lengths


def test_ankle_height_from_the_stature_when_foot_points_sit_above_the_sole():
    """Heel, toe and mtp 4-5 cm above the sole (shoe markers, as in the OpenSim file): the
    foot points alone put the sole too high, but the subject's stature fixes it, since
    standing upright the sole is ``height_m`` below the head. Without a height in the file
    the foot rule is all there is."""
    shod = {**TRUE_LENGTHS, "heel_height": 0.045, "toe_height": 0.04, "mtp_height": 0.05}
    body = Body3D(BodyParams(SUBJECT.height_m, SUBJECT.mass_kg, SUBJECT.sex, lengths=shod))
    P = landmarks_of(body, smooth_random_poses(body, np.random.default_rng(11)))
    reference = np.asarray(body.landmarks(body.reference_q())).reshape(3, -1, order="F").T
    stature = float(reference[JOINT_NAMES.index("head"), 2])  # the soles are on z = 0 there
    subject = Subject(mass_kg=SUBJECT.mass_kg, height_m=stature, sex=SUBJECT.sex)
    lengths = estimate_lengths(Motion(FPS, (0.0, 0.0, 1.0), "shod", JOINT_NAMES, P, subject=subject))
    assert lengths["ankle_height"] == pytest.approx(TRUE_LENGTHS["ankle_height"], abs=1e-3)
    no_height = Subject(mass_kg=SUBJECT.mass_kg, height_m=stature, sex=SUBJECT.sex, defaulted=("height_m",))
    by_foot = estimate_lengths(Motion(FPS, (0.0, 0.0, 1.0), "shod", JOINT_NAMES, P, subject=no_height))
    assert by_foot["ankle_height"] == pytest.approx(ANKLE_HEIGHT_PER_FOOT * by_foot["foot"], rel=1e-9)
    assert abs(by_foot["ankle_height"] - TRUE_LENGTHS["ankle_height"]) > 5e-3


def test_estimate_lengths_of_a_legs_only_file(synthetic):
    body, q_true, P = synthetic
    legs = [JOINT_NAMES.index(n) for n in ("l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle")]
    motion = Motion(FPS, (0, 0, 1), "legs", tuple(JOINT_NAMES[i] for i in legs), P[:, legs], subject=SUBJECT)
    lengths = estimate_lengths(motion)
    assert set(lengths) == {"thigh", "shank", "hip_width"}
    assert lengths["thigh"] == pytest.approx(TRUE_LENGTHS["thigh"], abs=1e-6)


# Real data. The bounds are the measured RMS plus about 20 %. The residuals are convention
# differences between the files' joints and the body (see the module docstring of
# problems.kinematic_fit and shared/data/README.md), not fitting error (the synthetic tests
# show that is < 1 mm):
# * DeepMimic: the shoulders sit 2.4 cm behind the spine axis and 2 cm above the neck joint
#   (the body needs them below it), the head hangs on its own neck joint, mtp is at mid
#   height of the foot box rather than on the sole, the ankle is a ball joint (the body's
#   has 2 DOF) and lies 25 % rather than 20 % of the foot length in front of the heel.
# * OpenSim: the acromion markers sit 6 cm behind the lumbar-head line, so the rigid
#   thorax cannot match head and shoulders at once (4-5 and 3 cm); heel and toe are shoe
#   markers; the knee centre slides; the ankle axis is oblique.
REAL = {
    # file: (frames, overall RMS bound, bound for hip/knee joint centres), m
    "deepmimic_walk.h5": (60, 0.013, 0.010),
    "opensim_gait2354_walk.h5": (None, 0.021, 0.013),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REAL))
def test_real_data(name):
    frames, bound, centre_bound = REAL[name]
    motion = read_motion(DATA / name)
    if frames is not None:
        motion = Motion(motion.fps, motion.up, motion.source, motion.names, motion.positions[:frames],
                        motion.confidence[:frames], motion.subject)
    fit = fit_motion(motion)
    check_quaternions(fit)
    assert fit.observed.all()
    wall = sum(s.wall_time for s in fit.solutions)
    print(f"\n{name}: {len(fit.t)} frames, RMS {1e3 * fit.rms:.1f} mm, IPOPT {wall:.1f} s "
          f"({', '.join(f'{s.iterations} it' for s in fit.solutions)}); per joint (mm): "
          + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in fit.joint_rms.items()))
    assert all(s.success for s in fit.solutions)
    assert set(fit.joint_rms) == set(motion.names)
    assert fit.rms < bound
    for joint in ("l_hip", "r_hip", "l_knee", "r_knee"):
        assert fit.joint_rms[joint] < centre_bound, joint
    assert max(fit.joint_rms.values()) < 0.06
    if "l_elbow" not in motion.names:
        # no arm joints in the file: the arms stay at the reference pose (the tiny prior)
        c = fit.body.coordinates
        for joint in ("l_shoulder", "r_shoulder"):
            np.testing.assert_allclose(fit.q[:, c.q_index(joint)], [[1.0, 0, 0, 0]] * len(fit.t), atol=1e-6)
        assert np.max(np.abs(fit.q[:, [c.q_index("l_elbow").start, c.q_index("r_elbow").start]])) < 1e-4


@pytest.mark.slow
def test_real_data_converges_from_the_reference_pose():
    """Only the root from the data (pelvis position, hip line, lumbar direction), every
    joint at the reference pose: the same fit as from the full initial guess."""
    motion = read_motion(DATA / "deepmimic_walk.h5")
    motion = Motion(motion.fps, motion.up, motion.source, motion.names, motion.positions[:30],
                    motion.confidence[:30], motion.subject)
    fit = fit_motion(motion)
    start = initial_guess(fit.body, motion)
    start[:, 7:] = fit.body.reference_q()[7:]
    from_reference = fit_motion(motion, guess=start)
    print(f"\nfrom the reference pose: RMS {1e3 * from_reference.rms:.2f} mm in "
          f"{[s.iterations for s in from_reference.solutions]} iterations (full guess: "
          f"{1e3 * fit.rms:.2f} mm, {[s.iterations for s in fit.solutions]})")
    assert abs(from_reference.rms - fit.rms) < 1e-4
    assert np.max(np.abs(from_reference.landmarks() - fit.landmarks())) < 2e-3
