"""The built-in marker sets of :mod:`problems.mocap.formats.markersets`, as TOML text in
that module's layout (``python -m problems.convert --markerset NAME``). Each set's
``description`` says where its markers and numbers come from."""

from types import MappingProxyType

GAIT2354_LANDMARKS = '''
name = "gait2354_landmarks"
description = """OpenSim Gait2354 example markers by landmark rules: Harrington hips, epicondyle
and malleolus midpoints (R/L.Knee.Lat/Med and R/L.Ankle.Lat/Med come from the static trial,
carried by the thigh and shank clusters). Shoulders are
the acromion markers and elbows the (lateral) elbow markers, not joint centres: expect
them 3-6 cm from a glenohumeral or elbow centre. No neck (no C7 marker), no lumbar."""

[hips]
r_asis = "R.ASIS"
l_asis = "L.ASIS"
sacrum = "V.Sacral"

[joints]
r_knee = { rule = "midpoint", markers = ["R.Knee.Lat", "R.Knee.Med"] }
l_knee = { rule = "midpoint", markers = ["L.Knee.Lat", "L.Knee.Med"] }
r_ankle = { rule = "midpoint", markers = ["R.Ankle.Lat", "R.Ankle.Med"] }
l_ankle = { rule = "midpoint", markers = ["L.Ankle.Lat", "L.Ankle.Med"] }
r_heel = { rule = "marker", markers = ["R.Heel"] }
l_heel = { rule = "marker", markers = ["L.Heel"] }
r_toe = { rule = "marker", markers = ["R.Toe.Tip"] }
l_toe = { rule = "marker", markers = ["L.Toe.Tip"] }
r_mtp = { rule = "midpoint", markers = ["R.Toe.Lat", "R.Toe.Med"] }
l_mtp = { rule = "midpoint", markers = ["L.Toe.Lat", "L.Toe.Med"] }
head = { rule = "marker", markers = ["Top.Head"] }
r_shoulder = { rule = "marker", markers = ["R.Acromium"] }
l_shoulder = { rule = "marker", markers = ["L.Acromium"] }
r_elbow = { rule = "marker", markers = ["R.Elbow"] }
l_elbow = { rule = "marker", markers = ["L.Elbow"] }
r_wrist = { rule = "midpoint", markers = ["R.Wrist.Med", "R.Wrist.Lat"] }
l_wrist = { rule = "midpoint", markers = ["L.Wrist.Med", "L.Wrist.Lat"] }

[clusters]
"R.Knee.Lat" = ["R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear"]
"R.Knee.Med" = ["R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear"]
"L.Knee.Lat" = ["L.Thigh.Upper", "L.Thigh.Front", "L.Thigh.Rear"]
"L.Knee.Med" = ["L.Thigh.Upper", "L.Thigh.Front", "L.Thigh.Rear"]
"R.Ankle.Lat" = ["R.Shank.Upper", "R.Shank.Front", "R.Shank.Rear"]
"R.Ankle.Med" = ["R.Shank.Upper", "R.Shank.Front", "R.Shank.Rear"]
"L.Ankle.Lat" = ["L.Shank.Upper", "L.Shank.Front", "L.Shank.Rear"]
"L.Ankle.Med" = ["L.Shank.Upper", "L.Shank.Front", "L.Shank.Rear"]
'''

GAIT2354 = '''
name = "gait2354"
extends = "gait2354_landmarks"
model = "gait2354_legs"
description = """OpenSim Gait2354 example markers; hips, knees, ankles and mtp by inverse
kinematics of the example's scaled OpenSim model's legs (problems.mocap.formats.leg_ik:
pelvis free, ball hips, the model's 1-DOF knees with their coupled translation, ankle and
subtalar joints; pelvis, thigh, shank and foot markers alike weighted). The model's numbers
belong to the example's subject. Other joints as gait2354_landmarks; no static trial needed."""
'''

GAIT2354_GENERIC = '''
name = "gait2354_generic"
extends = "gait2354_landmarks"
model = "gait2354_generic"
description = """OpenSim Gait2354 example markers; hips, knees, ankles and mtp by inverse
kinematics of the generic Gait2354 legs scaled to the static trial (--static) as OpenSim's
Scale tool does: marker-pair measurements, then marker placement on the static pose
(problems.mocap.formats.scaling). For a subject without a scaled model. Other joints as
gait2354_landmarks."""
'''

GAIT2354_SEGMENTS = '''
name = "gait2354_segments"
extends = "gait2354_landmarks"
description = """OpenSim Gait2354 example markers, hips, knees and ankles placed as the scaled
OpenSim model of the example places them, segment by segment: segment coordinates from
Pipelines/Gait2354_Simbody/OutputReference/subject01_simbody.osim (opensim-org/opensim-models,
the model the example's IK was solved with, i.e. the generic Gait2354 scaled to
subject01_static.trc by OpenSim's Scale tool, markers placed on that static trial): hips =
the pelvis's hip_r/hip_l joint offsets, knee = the tibia origin, ankle = the tibia's
ankle_r/ankle_l offset, each carried by the rigid fit of its segment's marker coordinates
(pelvis: R/L.ASIS, V.Sacral; tibia: R/L.Shank.Upper/Front/Rear). The numbers belong to
that subject: for another subject, take them from their own scaled .osim (a TOML set with
[segments]). Other joints as gait2354_landmarks; no static trial needed."""

[segments.pelvis]
markers = { "R.ASIS" = [0.0228989, 0.0358624, 0.130116], "L.ASIS" = [0.0291329, 0.0276591, -0.131894], "V.Sacral" = [-0.172091, 0.0400029, 0.00619843] }
points = { r_hip = [-0.0724376, -0.0677245, 0.0855522], l_hip = [-0.0724376, -0.0677245, -0.0855522] }

[segments.tibia_r]
markers = { "R.Shank.Upper" = [-0.0233139, -0.0603613, 0.070733], "R.Shank.Front" = [0.0516752, -0.0954298, 0.0163046], "R.Shank.Rear" = [-0.00738164, -0.145526, 0.0800029] }
points = { r_knee = [0.0, 0.0, 0.0], r_ankle = [0.0, -0.425065, 0.0] }

[segments.tibia_l]
markers = { "L.Shank.Upper" = [0.00398588, -0.071611, -0.0777086], "L.Shank.Front" = [0.0481427, -0.121536, -0.0223037], "L.Shank.Rear" = [-0.0132436, -0.114739, -0.0885072] }
points = { l_knee = [0.0, 0.0, 0.0], l_ankle = [0.0, -0.425065, 0.0] }
'''

PLUGIN_GAIT_LOWER = '''
name = "plugin_gait_lower"
description = """Vicon Plug-in Gait lower body (LASI RASI LPSI RPSI, LTHI LKNE LTIB LANK
LHEE LTOE and the right side). Knee and ankle by Plug-in Gait's chord function with the
subject's knee and ankle widths and the hips by Plug-in Gait's Davis et al. (1991)
regression with the leg length (--param knee_width_mm=... ankle_width_mm=...
leg_length_mm=...). PiG's TOE marker sits on the second metatarsal head, so it gives mtp,
not toe."""

[hips]
rule = "davis"
r_asis = "RASI"
l_asis = "LASI"
psis = ["RPSI", "LPSI"]

[joints]
r_knee = { rule = "chord", proximal = "r_hip", markers = ["RTHI", "RKNE"], width = "knee_width_mm" }
l_knee = { rule = "chord", proximal = "l_hip", markers = ["LTHI", "LKNE"], width = "knee_width_mm" }
r_ankle = { rule = "chord", proximal = "r_knee", markers = ["RTIB", "RANK"], width = "ankle_width_mm" }
l_ankle = { rule = "chord", proximal = "l_knee", markers = ["LTIB", "LANK"], width = "ankle_width_mm" }
r_heel = { rule = "marker", markers = ["RHEE"] }
l_heel = { rule = "marker", markers = ["LHEE"] }
r_mtp = { rule = "marker", markers = ["RTOE"] }
l_mtp = { rule = "marker", markers = ["LTOE"] }

[parameters]
marker_diameter_mm = 14.0
'''

BUILTIN = MappingProxyType({"gait2354": GAIT2354, "gait2354_generic": GAIT2354_GENERIC,
                            "gait2354_segments": GAIT2354_SEGMENTS, "gait2354_landmarks": GAIT2354_LANDMARKS,
                            "plugin_gait_lower": PLUGIN_GAIT_LOWER})
