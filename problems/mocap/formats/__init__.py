"""Readers and writers of other motion-capture formats (BVH, TRC, C3D, OpenSim .mot, OpenPose/COCO JSON)."""
