"""The generic Gait2354 legs scaled to the example's static trial (problems.mocap.formats.scaling):
the scale factors against OpenSim's own, the placed markers against the example's scaled
model, and the joint centres of the walk against the shared OpenSim IK.

The shared IK was solved with the example's scaled model, whose femur and tibia factors the
example set by hand (1.14724, 0.988523; the measurements give 1.0706 and 1.1140), so it is
that model's answer, not an anatomical truth: the generic route (measurements only, what a
user with a new subject has) matches it at the hips (0.61 / 0.73 cm RMS, right / left) but
its knees (3.49 / 3.78 cm) and ankles (2.35 / 2.18 cm) are off by the femur and tibia length
differences; with the example's two hand-set factors the same route gives knees 1.22 / 1.69
cm and ankles 0.52 / 0.67 cm, and the example's own model (the default gait2354 set) 1.06 /
1.15 and 0.53 / 0.63 cm (tests/mocap/test_formats_trc.py).

No OpenSim-documented marker rule gives those two factors: OpenSim's documentation of this
very ScaleSet (OpenSim 2.4 "Manual Scaling File", gait2354_Scale_ScaleSet.xml) says they
"were computed using a utility that computed experimental segment lengths using a functional
joint center approach", not part of OpenSim, and every knee and ankle marker pair of the
static trial gives femur 1.060-1.098 and tibia 1.086-1.162 (test_no_marker_pair_gives_the_
examples_factors), never 1.147 and 0.989. So the knees and ankles of the generic route stay
strict expected failures; the left knee misses even with the example's factors (1.69 cm),
as our marker placement is 8.1 mm RMS from OpenSim's.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats import leg_ik, scaling
from problems.mocap.formats.common import up_rotation
from problems.mocap.formats.markersets import MarkerSetError, joint_centres, load_markerset
from problems.mocap.formats.trc import read_trc
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).parents[1] / "data"
WALK, STATIC = DATA / "formats" / "subject01_walk1.trc", DATA / "formats" / "subject01_static.trc"
H5 = DATA / "opensim_gait2354_walk.h5"


@pytest.fixture(scope="module")
def trials():
    R = up_rotation("y")
    return read_trc(WALK).rotated(R), read_trc(STATIC).rotated(R)


def test_scale_factors_are_opensims(trials):
    """The measurement factors where the example used them equal OpenSim's applied ones
    (std_subject01_scaleSet_applied.xml, opensim-core Applications/Scale/test: pelvis
    1.02458, talus 1.11398, calcn 1.02708, printed to 6 digits); the femur and tibia
    measurements (which the example overrode by hand) give 1.07063 and 1.11397."""
    f = scaling.scale_factors(trials[1])
    for body, opensim in (("pelvis", 1.02458), ("talus_r", 1.11398), ("talus_l", 1.11398), ("calcn_r", 1.02708),
                          ("calcn_l", 1.02708)):
        assert f[body] == pytest.approx(opensim, abs=1e-5), body
    assert (f["femur_r"], f["tibia_r"]) == pytest.approx((1.07063, 1.11397), abs=1e-5)


@pytest.mark.parametrize("manual, rms, worst", [(None, 0.01997, 0.03419), (scaling.EXAMPLE_MANUAL, 0.00807, 0.01692)])
def test_placed_markers_against_the_examples_model(trials, manual, rms, worst):
    """Markers placed on the scaled generic model vs subject01_simbody.osim's (OpenSim's
    placement of the same static trial), m: 8.1 mm RMS (max 17 mm) with the example's
    factors, 20 mm (max 34 mm) with the measurements alone."""
    model = scaling.subject_model(trials[1], manual)
    d = [np.linalg.norm(np.subtract(model.markers[b][n], p)) for b, m in leg_ik.MARKERS.items() for n, p in m.items()]
    assert np.sqrt(np.mean(np.square(d))) == pytest.approx(rms, abs=5e-5)
    assert max(d) == pytest.approx(worst, abs=5e-5)


def _rms_against_ik(trials, manual=None):
    """RMS (m) of each leg joint from the shared IK (h5 frame k = TRC row 24 + k, belt shift)."""
    walk, static = trials
    ik = read_motion(H5)
    shared = replace(walk, positions=walk.positions[24:24 + ik.n_frames])
    if manual is None:
        names, P = joint_centres(shared, load_markerset("gait2354_generic"), static)
        J = {n: P[:, j] for j, n in enumerate(names)}
    else:
        model = scaling.subject_model(static, manual)
        J, _ = leg_ik.joint_centres(shared.marker, model)
    shift = float(ik.reference_attrs["belt_speed_mps"]) * np.arange(ik.n_frames) / 60
    out = {}
    for n in leg_ik.JOINTS:
        P = J[n].copy()
        P[:, 0] += shift
        out[n] = float(np.sqrt(np.mean(np.sum((P - ik.joint(n)) ** 2, axis=1))))
    return out


@pytest.fixture(scope="module")
def generic(trials):
    return _rms_against_ik(trials)


GENERIC = [("r_hip", 0.0061, 0.025), ("l_hip", 0.0073, 0.025), ("r_knee", 0.0349, 0.015), ("l_knee", 0.0378, 0.015),
           ("r_ankle", 0.0235, 0.015), ("l_ankle", 0.0218, 0.015)]


@pytest.mark.parametrize("joint, measured, tolerance", GENERIC)
def test_generic_route_against_the_shared_ik(generic, joint, measured, tolerance, request):
    """The issue's Gait2354 checks (hips 2.5 cm, knees and ankles 1.5 cm) by the generic
    route, python -m problems.convert WALK OUT --static STATIC --markerset gait2354_generic."""
    if measured > tolerance:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"{joint}: {measured * 100:.2f} cm RMS from the shared "
                                                                  "IK by the generic model scaled from the static trial; "
                                                                  "the reference's femur/tibia factors (1.147/0.989) came "
                                                                  "from a functional-centre utility OpenSim does not ship, "
                                                                  "no marker pair gives them (femur 1.06-1.10, tibia "
                                                                  "1.09-1.16; module docstring)"))
    assert generic[joint] <= tolerance


def test_generic_route_numbers(generic):
    """The values quoted in the module docstring and GENERIC."""
    for joint, measured, _ in GENERIC:
        assert generic[joint] == pytest.approx(measured, abs=5e-5), (joint, generic[joint])


def test_example_factors_route_against_the_shared_ik(trials):
    """The same route with the example's hand-set femur and tibia factors (module docstring)."""
    rms = _rms_against_ik(trials, scaling.EXAMPLE_MANUAL)
    expect = {"r_hip": 0.0066, "l_hip": 0.0077, "r_knee": 0.0122, "l_knee": 0.0169, "r_ankle": 0.0052, "l_ankle": 0.0067}
    for joint, value in expect.items():
        assert rms[joint] == pytest.approx(value, abs=5e-5), (joint, rms[joint])


def test_generic_set_needs_a_static_trial_with_its_markers(trials):
    walk, static = trials
    mset = load_markerset("gait2354_generic")
    with pytest.raises(MarkerSetError, match="give --static"):
        joint_centres(walk, mset)
    keep = [i for i, n in enumerate(static.labels) if n != "R.Knee.Lat"]
    lacking = replace(static, labels=tuple(static.labels[i] for i in keep), positions=static.positions[:, keep])
    with pytest.raises(MarkerSetError, match="lacks R.Knee.Lat"):
        joint_centres(walk, mset, lacking)


PAIRS = {("ASIS", "Knee.Lat"): (1.0599, 1.0814), ("ASIS", "Knee.Med"): (1.0975, 1.0750),
         ("Knee.Lat", "Ankle.Lat"): (1.1411, 1.0868), ("Knee.Med", "Ankle.Med"): (1.1238, 1.0890),
         ("Knee.Lat", "Ankle.Med"): (1.1624, 1.0888), ("Knee.Med", "Ankle.Lat"): (1.1003, 1.0864)}


def test_no_marker_pair_gives_the_examples_factors(trials):
    """Every thigh and shank marker pair of the static trial (and the knee-to-ankle midpoint
    distance) as a scale measurement, right / left: femur 1.060-1.098, tibia 1.086-1.162,
    far from the example's hand-set 1.14724 and 0.988523 (module docstring)."""
    static = trials[1]
    generic, _ = leg_ik.pose(np.zeros((1, leg_ik.N_Q)), scaling.GENERIC)
    where = {n: generic[b][0, i] for b, m in scaling.GENERIC.markers.items() for i, n in enumerate(m)}
    for (a, b), expect in PAIRS.items():
        for s, e in zip("RL", expect):
            P = scaling._still(static, (f"{s}.{a}", f"{s}.{b}"))
            ratio = np.mean(np.linalg.norm(P[:, 0] - P[:, 1], axis=1)) / np.linalg.norm(where[f"{s}.{a}"] - where[f"{s}.{b}"])
            assert ratio == pytest.approx(e, abs=5e-4), (a, b, s, ratio)
            target = scaling.EXAMPLE_MANUAL["femur_r" if a == "ASIS" else "tibia_r"]
            assert abs(ratio - target) > 0.04
    for s, e in zip("RL", (1.1321, 1.0876)):
        P = scaling._still(static, tuple(f"{s}.{n}" for n in ("Knee.Lat", "Knee.Med", "Ankle.Lat", "Ankle.Med")))
        mid = lambda p, q: 0.5 * (p + q)
        shank = np.linalg.norm(mid(P[:, 0], P[:, 1]) - mid(P[:, 2], P[:, 3]), axis=1).mean()
        model = np.linalg.norm(mid(where[f"{s}.Knee.Lat"], where[f"{s}.Knee.Med"]) - mid(where[f"{s}.Ankle.Lat"], where[f"{s}.Ankle.Med"]))
        assert shank / model == pytest.approx(e, abs=5e-4)
