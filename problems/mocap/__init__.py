"""Motion data: the motion file (``motion``, ``motion_file``) and the keypoint file
(``keypoints``), readers and writers of other formats (``formats``), pose jumps
(``glitches``), and the kinematic fit of the 12-part body split by idea: segment lengths
(``lengths``), the outlier gate (``outliers``), the initial guess (``initial_guess``) and the
whole-sequence NLP (``kinematic_fit``)."""
