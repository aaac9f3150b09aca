"""Motion data: the motion and keypoint files, readers and writers of other formats, the kinematic fit."""
