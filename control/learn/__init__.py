"""The leader's learning stack: scenarios, the vectorized leader fleet (numpy), its Gymnasium
envs, and Greedy-DDPG on Stable-Baselines3.

Only ``scenarios``, ``fleet`` and ``mission`` are pure numpy; ``env`` needs Gymnasium and
``greedy``/``train``/``evaluate`` need the optional ``[learn]`` extra (PyTorch,
Stable-Baselines3). Import those modules directly; nothing here imports them eagerly.
"""
