"""How the synthetic people stand and dress, as named presets.

A data set is a versioned artefact: the bundled model was trained on people made one way, and
its recipe has to make them again exactly, even after the generator learns to make them better.
Each preset draws its own random numbers only where it needs them, so a preset's data sets stay
the same for a seed whatever presets are added later.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PeopleStyle:
    name: str
    # Degrees each leg is brought in from the rest pose's splay (feet 34 cm apart under hips
    # 20 cm apart; 5° puts them 20 cm apart), drawn uniformly; None keeps the rest pose's legs.
    leg_inward_deg: tuple[float, float] | None
    dark_clothing: float  # share of clothing colours that are black, navy or charcoal
    coats: float  # share of long-sleeved people whose top also covers the hips, sometimes to mid-thigh
    props: bool  # chairs under sitting people, bags in some hands, now and then a desk hiding the legs


STYLES = {
    # The first generator's people, which the bundled model was trained on: standing and
    # walking in the rest pose's inverted V, a third of clothes dark, no props.
    "first": PeopleStyle("first", None, 0.35, 0.0, props=False),
    # People as they stand and walk, feet about hip width apart; half the clothes dark and a
    # third of long sleeves a coat or jacket, as PETS's walkers wear. HOG, trained on real
    # people, finds them far more often (docs/home.md).
    "natural": PeopleStyle("natural", (3.5, 7.0), 0.5, 0.35, props=True),
}
DEFAULT_STYLE = "natural"
