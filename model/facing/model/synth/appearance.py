"""Dressing a body: per-vertex colours for skin, hair, tops, trousers or skirts, and shoes.

Regions come from the skinning (which bone moves a vertex) and the rest shape (where hair
grows); colours from palettes of real skin tones and common clothing, with a texture pattern.
"""

from __future__ import annotations

import colorsys

import numpy as np
from numpy.typing import NDArray

from facing.model.synth.body import REGIONS, BodyModel
from facing.model.synth.style import PeopleStyle

SKIN_TONES = (
    np.array(
        [[255, 224, 196], [241, 194, 125], [224, 172, 105], [198, 134, 66], [141, 85, 36], [92, 56, 30], [234, 192, 160], [160, 110, 80]],
        dtype=np.float64,
    )
    / 255.0
)
HAIR_COLOURS = (
    np.array([[20, 15, 10], [60, 40, 25], [110, 75, 40], [180, 140, 80], [200, 200, 200], [35, 25, 20]], dtype=np.float64) / 255.0
)
R = {name: i for i, name in enumerate(REGIONS)}


def clothing_colour(rng: np.random.Generator, dark_share: float = 0.35) -> NDArray[np.float64]:
    """Mostly dark and muted, sometimes bright, as street and indoor clothing is."""
    if rng.random() < dark_share:
        value = rng.uniform(0.05, 0.3)  # black, navy, charcoal
        return np.array(colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(0, 0.5), value))
    return np.array(colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(0.1, 0.9), rng.uniform(0.3, 0.95)))


def vertex_colours(body: BodyModel, rng: np.random.Generator, style: PeopleStyle) -> NDArray[np.float32]:
    """V × 3 RGB in [0, 1] for one randomly dressed person."""
    rest = body.model.template_vertices.numpy()
    region = body.vertex_region
    count = len(region)
    skin = SKIN_TONES[rng.integers(len(SKIN_TONES))] * rng.uniform(0.9, 1.05)
    colours = np.tile(skin, (count, 1))

    top = clothing_colour(rng, style.dark_clothing)
    bottom = clothing_colour(rng, style.dark_clothing)
    shoes = clothing_colour(rng, style.dark_clothing) * rng.uniform(0.3, 0.8)
    sleeves = rng.choice(["none", "short", "long"], p=[0.1, 0.35, 0.55])
    legs = rng.choice(["shorts", "skirt", "trousers"], p=[0.15, 0.15, 0.7])

    torso = np.isin(region, [R["torso"]]) | ((region == R["neck"]) & (rest[:, 2] < np.percentile(rest[region == R["neck"], 2], 30)))
    colours[torso] = top
    if sleeves != "none":
        colours[region == R["upper_arm"]] = top
    if sleeves == "long":
        colours[region == R["lower_arm"]] = top
    colours[region == R["hips"]] = bottom
    colours[region == R["upper_leg"]] = bottom
    if legs == "trousers":
        colours[region == R["lower_leg"]] = bottom
    elif legs == "skirt":
        # A skirt reaches a little below the knee and hides the thigh gap in shadow.
        knee_z = np.percentile(rest[region == R["lower_leg"], 2], 70)
        colours[(region == R["lower_leg"]) & (rest[:, 2] > knee_z)] = bottom
    colours[region == R["foot"]] = shoes
    if style.coats and sleeves == "long" and rng.random() < style.coats:
        # A coat or jacket over the hips, sometimes to mid-thigh.
        thigh = rest[region == R["upper_leg"], 2]
        hem = np.percentile(thigh, rng.choice([100, 60, 20]))
        colours[(region == R["hips"]) | ((region == R["upper_leg"]) & (rest[:, 2] > hem))] = top

    # Pattern: stripes or checks on the top, by height and across.
    pattern = rng.choice(["plain", "stripes", "checks"], p=[0.6, 0.25, 0.15])
    if pattern != "plain":
        frequency = rng.uniform(15, 40)
        wave = np.sin(rest[:, 2] * frequency)
        if pattern == "checks":
            wave = wave * np.sin(rest[:, 0] * frequency)
        shade = 1.0 + 0.25 * np.sign(wave)
        colours[torso] *= shade[torso, None]

    # Hair: the top and back of the head; long hair falls to the shoulders.
    head = region == R["head"]
    eyes = region == R["eyes"]
    eye_z = rest[eyes, 2].mean()
    eye_y = rest[eyes, 1].mean()
    length = rng.choice(["bald", "short", "medium", "long"], p=[0.08, 0.45, 0.27, 0.2])
    if length != "bald":
        hairline = eye_z + {"short": 0.04, "medium": 0.03, "long": 0.03}[str(length)]
        back = rest[:, 1] > eye_y + 0.07
        hair = head & ((rest[:, 2] > hairline) | (back & (rest[:, 2] > eye_z - 0.08)))
        if length in ("medium", "long"):
            reach = 0.12 if length == "medium" else 0.25
            hair |= (np.isin(region, [R["head"], R["neck"], R["torso"]])) & back & (rest[:, 2] > eye_z - reach)
        colours[hair] = HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))]
    colours[eyes] = np.array([0.1, 0.08, 0.06])

    # Cloth and skin are never flat.
    colours *= rng.uniform(0.92, 1.08, size=(count, 1))
    return np.asarray(np.clip(colours, 0, 1), dtype=np.float32)
