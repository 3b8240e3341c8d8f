"""LED effects: the colour a drone *shows* at a time, given what it was told to show.

One definition for everything that turns LED commands into colours (the simulator's recorder,
sampled plans), so a planned show and a flown show light up identically:

* ``solid``: the colour.
* ``blink``: the colour for the first half of each period, off for the second half.
* ``pulse``: the colour scaled by ``0.5 + 0.5 cos(2 pi phase)`` (bright at the start).
* ``rainbow``: the hue cycles once per period at the colour's brightness (its largest channel).

``phase`` is the fraction of the current period elapsed, in [0, 1), counted from the moment
the effect started.
"""

from __future__ import annotations

import numpy as np

#: Effect names; an effect's code is its index here.
EFFECTS = ("solid", "blink", "pulse", "rainbow")
SOLID, BLINK, PULSE, RAINBOW = range(len(EFFECTS))
EFFECT_CODE = {name: code for code, name in enumerate(EFFECTS)}


def effect_phase(elapsed_s: np.ndarray, period_s: np.ndarray | float) -> np.ndarray:
    """Fraction of the period elapsed, in [0, 1), after ``elapsed_s`` seconds of the effect."""
    return np.mod(np.asarray(elapsed_s, dtype=np.float64) / period_s, 1.0)


def hue_to_rgb(hue: np.ndarray) -> np.ndarray:
    """(..., 3) float in [0, 1]: fully saturated colours of ``hue`` (...) in [0, 1) (0 = red)."""
    k = np.mod(np.array([5.0, 3.0, 1.0]) + np.asarray(hue)[..., None] * 6.0, 6.0)
    return 1.0 - np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def shown_colors(rgb: np.ndarray, effect: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 colour shown, for commanded ``rgb`` (..., 3) 0-255 with effect codes
    ``effect`` and phases ``phase``, both broadcastable to ``rgb.shape[:-1]``."""
    out = np.asarray(rgb, dtype=np.float64).copy()
    shape = out.shape[:-1]
    effect = np.broadcast_to(effect, shape)
    phase = np.broadcast_to(phase, shape)
    scale = np.ones(shape)
    blink = effect == BLINK
    scale[blink] = phase[blink] < 0.5
    pulse = effect == PULSE
    scale[pulse] = 0.5 + 0.5 * np.cos(2.0 * np.pi * phase[pulse])
    out *= scale[..., None]
    rainbow = effect == RAINBOW
    if rainbow.any():
        out[rainbow] = hue_to_rgb(phase[rainbow]) * out[rainbow].max(axis=-1, keepdims=True)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
