"""Motion controllers: gaze, reaching and posture, realised by IK and PD torques."""
