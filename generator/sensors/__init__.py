"""Sensors of the stationary robot: LiDAR scan, person detection and tracking, odometry, skeleton camera.

Everything here is vectorized over episodes and frames and reads an
:class:`generator.episodes.EpisodeBatch`. :func:`generator.sensors.pipeline.observe` runs the
whole chain for one batch at the noise levels asked for (paired: the same trajectories, the same
scan and the same gait at every level).
"""
