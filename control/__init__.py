"""Reactive and learned controllers for obstacle fields (pure numpy; imports ``planner`` only).

``apf`` (Khatib's potential fields), ``consensus`` (the followers' consensus + APF law),
``fixed_wing`` and ``point_mass`` (the two vehicle models the controllers drive). The learning
stack, which needs the optional ``[learn]`` extra (Gymnasium, PyTorch, Stable-Baselines3), lives
in ``control.learn`` and is imported only on demand. docs/control.md gives every formula.
"""
