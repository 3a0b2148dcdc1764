"""Tracking: people across a stream's frames, each with a smoothed θ (``tracking``, over the
constant-velocity filter in ``kalman``). May import ``facing.core`` only."""
