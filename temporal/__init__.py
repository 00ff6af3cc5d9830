"""Pure array code on frame sequences: temporal smoothing and flicker."""
