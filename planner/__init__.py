"""Pure computation for drone light shows: formations, assignment, trajectories and scoring.

numpy/scipy only; imports nothing of ``client_api`` or ``server``.
"""
